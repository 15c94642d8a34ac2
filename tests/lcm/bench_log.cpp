// bench_log: cost of the logging hand-off per control cycle, and the 1 kHz
// loop's wake-up latency with and without the logger. Prints figures, the
// key figure (ns per hand-off) last. Not a timed test.
//
//   bench_log                 the full benchmark (about 8 s)
//   bench_log --pushes N      only N hand-offs into a ring (for callgrind):
//     valgrind --tool=callgrind --callgrind-out-file=cg.out --toggle-collect=wmr_logger_push
//       build/release/tests/lcm/bench_log --pushes 100000      (one command line)
//     callgrind_annotate cg.out | head -20     # Ir / 100000 = instructions per hand-off
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <unistd.h>
#include <vector>

#include "wmr/config.h"
#include "wmr/logger.h"

namespace {

int64_t mono_ns()
{
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

wmr_log_record make(uint64_t cycle)
{
    wmr_log_record r;
    std::memset(&r, 0, sizeof r);
    r.out.cycle = cycle;
    r.out.est_pose_f[0] = static_cast<double>(cycle) * 1e-3;
    r.sample_utime = static_cast<int64_t>(cycle);
    return r;
}

struct LoopFigures {
    int64_t lat_min, lat_p50, lat_p99, lat_max;
    double lat_mean;
    uint64_t overruns;
    int64_t push_p50, push_p99, push_max;
};

int64_t pct(std::vector<int64_t> v, double q)
{
    if (v.empty()) {
        return 0;
    }
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1u, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

// A 1 kHz loop of `cycles` cycles with absolute sleeps; lg may be null.
LoopFigures run_loop(wmr_logger *lg, uint64_t cycles)
{
    const int64_t period = 1000000;
    std::vector<int64_t> lat, push;
    lat.reserve(cycles);
    push.reserve(cycles);
    uint64_t overruns = 0;
    int64_t next = mono_ns() + period;
    for (uint64_t i = 0; i < cycles; ++i) {
        const timespec ts{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
        lat.push_back(mono_ns() - next);
        const wmr_log_record r = make(i);
        if (lg != nullptr) {
            const int64_t t0 = mono_ns();
            (void)wmr_logger_push(lg, &r);
            push.push_back(mono_ns() - t0);
        }
        next += period;
        if (mono_ns() > next) {
            ++overruns;
        }
    }
    double sum = 0.0;
    for (int64_t v : lat) {
        sum += static_cast<double>(v);
    }
    return LoopFigures{*std::min_element(lat.begin(), lat.end()),
                       pct(lat, 0.5),
                       pct(lat, 0.99),
                       *std::max_element(lat.begin(), lat.end()),
                       sum / static_cast<double>(lat.size()),
                       overruns,
                       pct(push, 0.5),
                       pct(push, 0.99),
                       push.empty() ? 0 : *std::max_element(push.begin(), push.end())};
}

void print_loop(const char *what, const LoopFigures &f)
{
    std::printf("1 kHz loop %-22s wake-up latency min %6lld  p50 %6lld  mean %8.0f  p99 %7lld  max %8lld ns, "
                "overruns %llu\n",
                what, static_cast<long long>(f.lat_min), static_cast<long long>(f.lat_p50), f.lat_mean,
                static_cast<long long>(f.lat_p99), static_cast<long long>(f.lat_max),
                static_cast<unsigned long long>(f.overruns));
}

} // namespace

int main(int argc, char **argv)
{
    wmr_params p;
    wmr_config_defaults(&p);
    char err[WMR_ERR_LEN];
    if (argc == 3 && std::strcmp(argv[1], "--pushes") == 0) {
        const long n = std::strtol(argv[2], nullptr, 10);
        if (n <= 0 || n > 1000000) {
            std::fprintf(stderr, "bench_log: --pushes %s: expected 1..1000000\n", argv[2]);
            return 2;
        }
        wmr_logger_options o;
        wmr_logger_default_options(&o, &p);
        o.url = "file:///dev/null";
        o.ring_capacity = 1u << 17; // holds every push: the measured path is a real hand-off, never a drop
        wmr_logger *lg = nullptr;
        if (wmr_logger_open_options(&lg, &o, err, sizeof err) != 0) {
            std::fprintf(stderr, "bench_log: %s\n", err);
            return 1;
        }
        wmr_logger_pause(lg, 1);
        const wmr_log_record r = make(1);
        uint64_t refused = 0;
        for (long i = 0; i < n; ++i) {
            refused += (wmr_logger_push(lg, &r) != 0) ? 1u : 0u;
        }
        wmr_logger_close(lg);
        std::printf("%ld hand-offs, %llu refused\n", n, static_cast<unsigned long long>(refused));
        return 0;
    }

    std::printf("cycle record: %zu bytes\n", sizeof(wmr_log_record));
    // 1. bulk hand-offs into a ring the consumer is not touching (pure producer cost)
    {
        wmr_logger_options o;
        wmr_logger_default_options(&o, &p);
        o.url = "file:///dev/null";
        o.ring_capacity = 1u << 14;
        wmr_logger *lg = nullptr;
        if (wmr_logger_open_options(&lg, &o, err, sizeof err) != 0) {
            std::fprintf(stderr, "bench_log: %s\n", err);
            return 1;
        }
        std::vector<double> per;
        const wmr_log_record r = make(7);
        for (int round = 0; round < 20; ++round) {
            wmr_logger_pause(lg, 1);
            wmr_logger_stats st;
            wmr_logger_get_stats(lg, &st);
            const uint64_t room = o.ring_capacity - (st.pushed - st.consumed);
            const uint64_t n = room - 16u;
            const int64_t t0 = mono_ns();
            for (uint64_t i = 0; i < n; ++i) {
                (void)wmr_logger_push(lg, &r);
            }
            per.push_back(static_cast<double>(mono_ns() - t0) / static_cast<double>(n));
            wmr_logger_pause(lg, 0);
            for (;;) { // let the logger drain (untimed)
                wmr_logger_get_stats(lg, &st);
                if (st.consumed == st.pushed) {
                    break;
                }
                usleep(2000);
            }
        }
        wmr_logger_stats st;
        wmr_logger_get_stats(lg, &st);
        wmr_logger_close(lg);
        std::sort(per.begin(), per.end());
        std::printf("bulk hand-off (ring not full, consumer idle): median %.1f ns, best %.1f ns per record; "
                    "%llu drops\n",
                    per[per.size() / 2], per.front(), static_cast<unsigned long long>(st.dropped));
    }
    // 2. drop path: a full ring
    {
        wmr_logger_options o;
        wmr_logger_default_options(&o, &p);
        o.url = "file:///dev/null";
        o.ring_capacity = 2u;
        wmr_logger *lg = nullptr;
        if (wmr_logger_open_options(&lg, &o, err, sizeof err) != 0) {
            std::fprintf(stderr, "bench_log: %s\n", err);
            return 1;
        }
        wmr_logger_pause(lg, 1);
        const wmr_log_record r = make(7);
        const uint64_t n = 1000000;
        const int64_t t0 = mono_ns();
        for (uint64_t i = 0; i < n; ++i) {
            (void)wmr_logger_push(lg, &r);
        }
        const double ns = static_cast<double>(mono_ns() - t0) / static_cast<double>(n);
        wmr_logger_stats st;
        wmr_logger_get_stats(lg, &st);
        wmr_logger_close(lg);
        std::printf("drop (ring full): %.1f ns per record, %llu drops counted\n", ns,
                    static_cast<unsigned long long>(st.dropped));
    }
    // 3. the loop at 1 kHz with and without logging (file:// log, default rates)
    const uint64_t cycles = 3000;
    const LoopFigures without = run_loop(nullptr, cycles);
    const std::string path = "/tmp/bench_log_" + std::to_string(getpid()) + ".lcmlog";
    const std::string url = "file://" + path;
    wmr_logger *lg = nullptr;
    if (wmr_logger_open(&lg, url.c_str(), &p, err, sizeof err) != 0) {
        std::fprintf(stderr, "bench_log: %s\n", err);
        return 1;
    }
    const LoopFigures with = run_loop(lg, cycles);
    wmr_logger_stats st;
    wmr_logger_get_stats(lg, &st);
    wmr_logger_close(lg);
    std::remove(path.c_str());
    print_loop("without logging:", without);
    print_loop("with logging:", with);
    std::printf("logger during the loop: %llu records, %llu published, %llu drops, ring high water %llu\n",
                static_cast<unsigned long long>(st.pushed), static_cast<unsigned long long>(st.published),
                static_cast<unsigned long long>(st.dropped), static_cast<unsigned long long>(st.high_water));
    std::printf("hand-off in the 1 kHz loop (logger thread live, includes ~20 ns of clock reads): "
                "p50 %lld ns, p99 %lld ns, max %lld ns\n",
                static_cast<long long>(with.push_p50), static_cast<long long>(with.push_p99),
                static_cast<long long>(with.push_max));
    std::printf("logging hand-off per cycle: %lld ns\n", static_cast<long long>(with.push_p50));
    return 0;
}
