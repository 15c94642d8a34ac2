// bench_can_roundtrip: the SocketCAN HAL against wmr-sim-drives (lock-step)
// on a vcan interface. Prints the SYNC-to-both-drives'-TPDOs round trip
// (median, p99, max: from before read() sends SYNC until read() has TPDO1 and
// TPDO2 of both drives), frames per cycle, the bus load those frames would put
// on a 1 Mbit/s and a 500 kbit/s bus at the configured rate (worst-case bit
// stuffing), and the lock-step speed relative to real time. Not a timed test.
//
//   bench_can_roundtrip [--iface vcan0] [--config FILE] [--cycles N] [--sim PATH]
//
// Run where vcan is up, e.g.  tools/vcan-vm -- build/release/tests/hal/bench_can_roundtrip
// (in the emulated guest give it a configuration with a relaxed heartbeat
// consumer, heartbeat_timeout_ms = 2000: the guest stalls for > 150 ms at times).
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

extern "C" {
#include "wmr/config.h"
#include "wmr/hal_socketcan.h"
extern char **environ;
}

namespace {

int64_t mono_ns()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// Classical CAN, 11-bit id, n data bytes, incl. 3-bit interframe space.
double frame_bits_worst(int n)
{
    return 47.0 + 8.0 * n + static_cast<double>((33 + 8 * n) / 4);
}
double frame_bits_nostuff(int n)
{
    return 47.0 + 8.0 * n;
}

double percentile(std::vector<double> v, double q)
{
    if (v.empty()) {
        return 0.0;
    }
    std::sort(v.begin(), v.end());
    const size_t i = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
}

} // namespace

int main(int argc, char **argv)
{
    std::string iface = "vcan0";
    std::string config = std::string(WMR_CONFIG_DIR) + "/default.ini";
    std::string sim = WMR_SIM_DRIVES;
    long cycles = 5000;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--iface") {
            iface = argv[i + 1];
        } else if (a == "--config") {
            config = argv[i + 1];
        } else if (a == "--cycles") {
            cycles = std::atol(argv[i + 1]);
        } else if (a == "--sim") {
            sim = argv[i + 1];
        } else {
            std::fprintf(stderr, "bench_can_roundtrip: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    wmr_params p{};
    char err[WMR_ERR_LEN];
    if (wmr_config_load(config.c_str(), &p, err, sizeof err) != 0) {
        std::fprintf(stderr, "bench_can_roundtrip: %s\n", err);
        return 2;
    }
    std::vector<std::string> sargs = {sim,          "--iface",        iface,        "--config", config,
                                      "--lockstep", "--exit-on-stop", "--duration", "300"};
    std::vector<char *> sv;
    for (auto &s : sargs) {
        sv.push_back(s.data());
    }
    sv.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawn(&pid, sim.c_str(), nullptr, nullptr, sv.data(), environ) != 0) {
        std::fprintf(stderr, "bench_can_roundtrip: cannot start %s\n", sim.c_str());
        return 1;
    }
    usleep(300000);
    wmr_hal hal{};
    if (wmr_hal_socketcan_create(&hal, iface.c_str(), err, sizeof err) != 0) {
        std::fprintf(stderr, "bench_can_roundtrip: %s\n", err);
        kill(pid, SIGTERM);
        waitpid(pid, nullptr, 0);
        return 1;
    }
    const int64_t b0 = mono_ns();
    if (hal.ops->start(hal.ctx, &p) != 0) {
        std::fprintf(stderr, "bench_can_roundtrip: start failed: %s\n", hal.ops->error_text(hal.ctx));
        wmr_hal_socketcan_destroy(&hal);
        kill(pid, SIGTERM);
        waitpid(pid, nullptr, 0);
        return 1;
    }
    const double boot_ms = static_cast<double>(mono_ns() - b0) * 1e-6;
    wmr_hal_stats s0{};
    hal.ops->get_stats(hal.ctx, &s0);
    std::vector<double> rt_us;
    rt_us.reserve(static_cast<size_t>(cycles));
    long incomplete = 0;
    long faults = 0;
    const int64_t w0 = mono_ns();
    for (long n = 0; n < cycles; ++n) {
        wmr_hal_feedback fb{};
        const int64_t t0 = mono_ns();
        const int r = hal.ops->read(hal.ctx, &fb, t0 + 200000000);
        const int64_t t1 = mono_ns();
        if (r < 0) {
            ++faults;
            std::printf("fault after %ld cycles: %s\n", n, hal.ops->error_text(hal.ctx));
            break;
        }
        if (fb.fresh_mask == 3u && fb.velocity_valid) {
            rt_us.push_back(static_cast<double>(t1 - t0) * 1e-3);
        } else {
            ++incomplete;
        }
        wmr_hal_command cmd{{0.2, 0.2}, 0};
        (void)hal.ops->write(hal.ctx, &cmd);
    }
    const double wall_s = static_cast<double>(mono_ns() - w0) * 1e-9;
    wmr_hal_stats s1{};
    hal.ops->get_stats(hal.ctx, &s1);
    hal.ops->stop(hal.ctx);
    wmr_hal_socketcan_destroy(&hal);
    int status = 0;
    for (int i = 0; i < 100 && waitpid(pid, &status, WNOHANG) == 0; ++i) {
        usleep(50000);
    }
    if (waitpid(pid, &status, WNOHANG) == 0) {
        kill(pid, SIGTERM);
        waitpid(pid, &status, 0);
    }
    const long done = static_cast<long>(rt_us.size()) + incomplete;
    const double frames_per_cycle =
        done > 0 ? static_cast<double>((s1.tx_frames - s0.tx_frames) + (s1.rx_frames - s0.rx_frames)) /
                       static_cast<double>(done)
                 : 0.0;
    // the cycle's frames: SYNC (0 bytes), 2 x RPDO1 (4), 2 x TPDO1 (6), 2 x TPDO2 (4); heartbeats 2 x 1 byte per
    // heartbeat_ms (the drives') and 1 byte per master_heartbeat_ms (the controller's, 0x77F)
    const double hb_per_cycle =
        (p.drive.heartbeat_ms > 0 ? 2.0 / (p.loop.rate_hz * p.drive.heartbeat_ms * 1e-3) : 0.0) +
        (p.drive.master_heartbeat_ms > 0 ? 1.0 / (p.loop.rate_hz * p.drive.master_heartbeat_ms * 1e-3) : 0.0);
    const double bits_worst = frame_bits_worst(0) + 2 * frame_bits_worst(4) + 2 * frame_bits_worst(6) +
                              2 * frame_bits_worst(4) + hb_per_cycle * frame_bits_worst(1);
    const double bits_min = frame_bits_nostuff(0) + 2 * frame_bits_nostuff(4) + 2 * frame_bits_nostuff(6) +
                            2 * frame_bits_nostuff(4) + hb_per_cycle * frame_bits_nostuff(1);
    const double bps = bits_worst * p.loop.rate_hz;
    const double speed = wall_s > 0.0 ? static_cast<double>(done) / p.loop.rate_hz / wall_s : 0.0;
    std::printf("bench_can_roundtrip: %s, %ld cycles lock-step against wmr-sim-drives, rate %.0f Hz\n", iface.c_str(),
                done, p.loop.rate_hz);
    std::printf("boot + enable: %.1f ms\n", boot_ms);
    std::printf("cycles without both drives' TPDOs by the 200 ms deadline: %ld, faults: %ld\n", incomplete, faults);
    std::printf("frames per cycle (measured, heartbeats included): %.3f\n", frames_per_cycle);
    std::printf("bits per cycle: %.1f worst-case stuffing, %.1f unstuffed\n", bits_worst, bits_min);
    std::printf("bus load at %.0f Hz: 1 Mbit/s %.1f %% (unstuffed %.1f %%), 500 kbit/s %.1f %% (unstuffed %.1f %%)\n",
                p.loop.rate_hz, 100.0 * bps / 1e6, 100.0 * bits_min * p.loop.rate_hz / 1e6, 100.0 * bps / 5e5,
                100.0 * bits_min * p.loop.rate_hz / 5e5);
    std::printf("lock-step speed: %.2f x real time (%.0f cycles/s)\n", speed, static_cast<double>(done) / wall_s);
    std::printf("SYNC -> both TPDOs round trip: p99 %.1f us, max %.1f us\n", percentile(rt_us, 0.99),
                rt_us.empty() ? 0.0 : *std::max_element(rt_us.begin(), rt_us.end()));
    std::printf("SYNC -> both TPDOs round trip median: %.1f us\n", percentile(rt_us, 0.5));
    return faults == 0 && !rt_us.empty() ? 0 : 1;
}
