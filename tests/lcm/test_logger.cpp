// The LCM logger (firmware/src/log/include/wmr/logger.h) through its public
// API, writing file:// logs that are read back with LCM's own reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "log_reader.h"
#include "wmr/config.h"
#include "wmr/logger.h"

namespace {

std::string tmp_path(const char *name)
{
    const char *dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr ? dir : "/tmp") + "/wmr_test_logger_" + std::to_string(getpid()) + "_" + name;
}

wmr_params defaults()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p;
}

// A record whose fields are functions of the cycle number, so that each
// decoded message can be checked against the record it came from.
wmr_log_record make(uint64_t cycle)
{
    wmr_log_record r;
    std::memset(&r, 0, sizeof r);
    const double c = static_cast<double>(cycle);
    r.sample_utime = 1700000000000000 + static_cast<int64_t>(cycle) * 1000;
    r.dt_s = 0.001;
    r.in.position_counts[0] = static_cast<int32_t>(cycle * 3u);
    r.in.position_counts[1] = -static_cast<int32_t>(cycle);
    r.in.statusword[0] = 0x0627; // operation enabled
    r.in.statusword[1] = 0x0608; // fault
    r.in.fresh_mask = 3;
    r.emcy_code[1] = 0x2310;
    r.out.cycle = cycle;
    r.out.time_s = c * 0.001;
    r.out.est_pose_f[0] = 0.25 * c;
    r.out.est_pose_f[1] = -0.5 * c;
    r.out.est_pose_f[2] = 0.001 * c;
    r.out.ref_pose_f[0] = 0.25 * c + 0.125;
    r.out.ref_v_m_s = 1.0;
    r.out.ref_w_rad_s = 0.5;
    r.out.torque_ff_nm[0] = 10.0;
    r.out.torque_fb_nm[0] = 25.0;
    r.out.torque_nm[0] = 30.0;
    r.out.saturated_mask = 1;
    r.out.saturation_count = static_cast<uint32_t>(cycle);
    r.out.scaling_mode = WMR_SCALING_ONLINE;
    r.out.progress_rate = 0.75;
    r.out.run_state = WMR_RUN_RUNNING;
    r.loop.wake_latency_ns = 1000 + static_cast<int64_t>(cycle);
    r.loop.wake_latency_max_ns = 5000;
    r.loop.wake_latency_mean_ns = 1234.5;
    r.loop.overruns = 2;
    r.hal.tx_frames = cycle * 3u;
    return r;
}

int64_t mono_ns()
{
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

int64_t percentile(std::vector<int64_t> v, double q)
{
    if (v.empty()) {
        return 0;
    }
    std::sort(v.begin(), v.end());
    const size_t k = std::min(v.size() - 1u, static_cast<size_t>(q * static_cast<double>(v.size())));
    return v[k];
}

} // namespace

TEST(Logger, BadOptionsNameTheFieldAndOpenNothing)
{
    const wmr_params p = defaults();
    char err[WMR_ERR_LEN];
    wmr_logger *const sentinel = reinterpret_cast<wmr_logger *>(0x1);
    struct Case {
        const char *what;
        void (*edit)(wmr_logger_options *);
        const char *needle;
    };
    const Case cases[] = {
        {"log rate 0", [](wmr_logger_options *o) { o->log_rate_hz = 0.0; }, "loop.log_rate_hz = 0"},
        {"log rate above loop", [](wmr_logger_options *o) { o->log_rate_hz = 2000.0; }, "loop.log_rate_hz = 2000"},
        {"status rate NaN", [](wmr_logger_options *o) { o->status_rate_hz = std::nan(""); }, "loop.status_rate_hz"},
        {"ring not 2^k", [](wmr_logger_options *o) { o->ring_capacity = 1000u; }, "ring_capacity = 1000"},
        {"negative flush", [](wmr_logger_options *o) { o->flush_interval_s = -1.0; }, "flush_interval_s = -1"},
        {"empty file path", [](wmr_logger_options *o) { o->url = "file://?mode=w"; }, "path: empty"},
        {"bad file mode", [](wmr_logger_options *o) { o->url = "file:///tmp/x.lcmlog?mode=r"; }, "mode = 'r'"},
        {"unknown option", [](wmr_logger_options *o) { o->url = "file:///tmp/x.lcmlog?speed=2"; },
         "unknown option 'speed'"},
        {"bad flush_s", [](wmr_logger_options *o) { o->url = "file:///tmp/x.lcmlog?flush_s=abc"; }, "flush_s = 'abc'"},
        {"bad lcm url", [](wmr_logger_options *o) { o->url = "nosuchprovider://x"; }, "lcm_create failed"},
    };
    for (const Case &c : cases) {
        wmr_logger_options o;
        wmr_logger_default_options(&o, &p);
        c.edit(&o);
        wmr_logger *lg = sentinel;
        err[0] = '\0';
        EXPECT_EQ(wmr_logger_open_options(&lg, &o, err, sizeof err), -EINVAL) << c.what;
        EXPECT_EQ(lg, sentinel) << c.what;
        EXPECT_NE(std::string(err).find(c.needle), std::string::npos) << c.what << ": " << err;
    }
    wmr_logger *lg = sentinel;
    EXPECT_EQ(wmr_logger_open(&lg, "file:///nonexistent-dir/x.lcmlog", &p, err, sizeof err), -ENOENT);
    EXPECT_EQ(lg, sentinel);
    EXPECT_NE(std::string(err).find("/nonexistent-dir/x.lcmlog"), std::string::npos) << err;
}

// Decimation by cycle number at the configured rates, the final state on every
// channel at close, every field of a message from the record of its cycle.
TEST(Logger, FileLogHasConfiguredRatesAndFinalState)
{
    const wmr_params p = defaults(); // 1000 Hz loop, 100 Hz fast, 10 Hz slow
    const std::string path = tmp_path("rates.lcmlog");
    const std::string url = "file://" + path + "?mode=w";
    char err[WMR_ERR_LEN];
    wmr_logger *lg = nullptr;
    ASSERT_EQ(wmr_logger_open(&lg, url.c_str(), &p, err, sizeof err), 0) << err;
    const uint64_t n = 1995;
    for (uint64_t i = 0; i < n; ++i) {
        const wmr_log_record r = make(i);
        ASSERT_EQ(wmr_logger_push(lg, &r), 0) << "the default ring holds 4 s: no drop expected";
    }
    wmr_logger_stats st;
    wmr_logger_get_stats(lg, &st);
    EXPECT_EQ(st.pushed, n);
    ASSERT_EQ(wmr_logger_close(lg), 0);

    const DecodedLog log = read_wmr_log(path);
    ASSERT_TRUE(log.opened) << path;
    EXPECT_EQ(log.undecodable, 0);
    // fast: one per 10 cycles (200) + the final record 1994; slow: 20 + final
    for (const char *ch : {"WMR_STATE", "WMR_REFERENCE", "WMR_TORQUES", "WMR_SCALER"}) {
        EXPECT_EQ(log.count.at(ch), 201) << ch;
    }
    EXPECT_EQ(log.count.at("WMR_DRIVES"), 21);
    EXPECT_EQ(log.count.at("WMR_STATS"), 21);
    ASSERT_EQ(log.state.size(), 201u);
    for (size_t k = 0; k < 200; ++k) {
        const wmr_loop_state_t &m = log.state[k];
        ASSERT_EQ(m.cycle, static_cast<int64_t>(k * 10u));
        const wmr_log_record r = make(k * 10u);
        EXPECT_EQ(m.sample_utime, r.sample_utime);
        EXPECT_DOUBLE_EQ(m.pose_f_x_m, r.out.est_pose_f[0]);
        EXPECT_DOUBLE_EQ(m.pose_f_y_m, r.out.est_pose_f[1]);
        EXPECT_EQ(m.encoder_counts[0], r.in.position_counts[0]);
        EXPECT_EQ(m.encoder_counts[1], r.in.position_counts[1]);
        EXPECT_GE(m.publish_utime, m.sample_utime);
    }
    EXPECT_EQ(log.state.back().cycle, 1994);
    EXPECT_EQ(log.state_run_names.back(), "RUNNING");
    EXPECT_EQ(log.stats.back().cycle, 1994);
    EXPECT_EQ(log.stats.back().ring_pushed, static_cast<int64_t>(n));
    EXPECT_EQ(log.stats.back().ring_drops, 0);
    EXPECT_EQ(log.stats.back().loop_overruns, 2);
    EXPECT_DOUBLE_EQ(log.stats.back().wake_latency_mean_ns, 1234.5);
    EXPECT_EQ(log.stats.back().bus_tx_frames, 1994 * 3);
    const wmr_torques_t &tq = log.torques.back();
    EXPECT_DOUBLE_EQ(tq.demand_nm[0], 35.0);
    EXPECT_DOUBLE_EQ(tq.command_nm[0], 30.0);
    EXPECT_EQ(tq.saturated[0], 1);
    EXPECT_EQ(tq.saturated[1], 0);
    EXPECT_DOUBLE_EQ(tq.tau_max_nm, p.robot.tau_max_nm);
    EXPECT_DOUBLE_EQ(log.reference.back().error_point_f_x_m, 0.0);
    // (2-7): right wheel (v + l_a w) / R
    EXPECT_DOUBLE_EQ(log.reference.back().wheel_speed_rad_s[0],
                     (1.0 + p.robot.half_width_m * 0.5) / p.robot.wheel_radius_m);
    EXPECT_EQ(log.scaler_mode_names.back(), "online");
    EXPECT_DOUBLE_EQ(log.scaler.back().eta, 0.75);
    EXPECT_EQ(log.drives.back().cia402_state[0], 4);
    EXPECT_EQ(log.drives.back().cia402_state[1], 7);
    EXPECT_EQ(log.drive_state_names.back(), "Operation enabled"); // hal/canopen.h's names
    EXPECT_EQ(log.drives.back().emcy_code[1], 0x2310);
    std::remove(path.c_str());
}

// A stalled logger: the ring fills, the loop goes on at its rate, pushes stay
// O(1) and the drops are counted and published.
TEST(Logger, StalledLoggerDropsAndCountsWithoutSlowingTheLoop)
{
    const wmr_params p = defaults();
    const std::string path = tmp_path("stall.lcmlog");
    wmr_logger_options o;
    wmr_logger_default_options(&o, &p);
    const std::string url = "file://" + path;
    o.url = url.c_str();
    o.ring_capacity = 256u;
    char err[WMR_ERR_LEN];
    wmr_logger *lg = nullptr;
    ASSERT_EQ(wmr_logger_open_options(&lg, &o, err, sizeof err), 0) << err;
    wmr_logger_pause(lg, 1);

    // 1 kHz loop with absolute sleeps, 1000 cycles: 256 fill the ring, 744 drop.
    const uint64_t n = 1000;
    const int64_t period_ns = 1000000;
    std::vector<int64_t> push_ns_filling, push_ns_full, latency_ns;
    uint64_t refused = 0, overruns = 0;
    const int64_t start = mono_ns();
    int64_t next = start + period_ns;
    for (uint64_t i = 0; i < n; ++i) {
        timespec ts{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
        const int64_t woke = mono_ns();
        latency_ns.push_back(woke - next);
        const wmr_log_record r = make(i);
        const int64_t t0 = mono_ns();
        const int rc = wmr_logger_push(lg, &r);
        const int64_t t1 = mono_ns();
        (i < o.ring_capacity ? push_ns_filling : push_ns_full).push_back(t1 - t0);
        if (rc == -ENOBUFS) {
            ++refused;
        } else {
            EXPECT_EQ(rc, 0);
        }
        next += period_ns;
        if (mono_ns() > next) {
            ++overruns;
        }
    }
    const int64_t loop_ns = mono_ns() - start;
    wmr_logger_stats st;
    wmr_logger_get_stats(lg, &st);
    EXPECT_EQ(st.consumed, 0u) << "paused: nothing drained";
    EXPECT_EQ(st.dropped, n - o.ring_capacity);
    EXPECT_EQ(refused, n - o.ring_capacity);
    EXPECT_EQ(st.high_water, o.ring_capacity);
    std::printf(
        "stalled logger, 1 kHz loop, %llu cycles: push p50 %lld ns / max %lld ns while filling, "
        "p50 %lld ns / p99 %lld ns / max %lld ns while full; wake-up latency p50 %lld ns max %lld ns; "
        "overruns %llu; loop took %.3f s; drops %llu\n",
        static_cast<unsigned long long>(n), static_cast<long long>(percentile(push_ns_filling, 0.5)),
        static_cast<long long>(percentile(push_ns_filling, 1.0)), static_cast<long long>(percentile(push_ns_full, 0.5)),
        static_cast<long long>(percentile(push_ns_full, 0.99)), static_cast<long long>(percentile(push_ns_full, 1.0)),
        static_cast<long long>(percentile(latency_ns, 0.5)), static_cast<long long>(percentile(latency_ns, 1.0)),
        static_cast<unsigned long long>(overruns), static_cast<double>(loop_ns) * 1e-9,
        static_cast<unsigned long long>(st.dropped));
    // A drop costs no more than a push (no wait, no retry): the full ring's
    // median is of the same order as the filling one's and far below a period.
    EXPECT_LT(percentile(push_ns_full, 0.5), 20000) << "a push onto a full ring must not wait";
    EXPECT_LE(percentile(push_ns_full, 0.5), 4 * percentile(push_ns_filling, 0.5) + 2000);
    // The loop kept its schedule: 1000 periods on absolute wake-up times took
    // 1 s (late wake-ups on a loaded machine are the OS's and are caught up;
    // a producer that waited for the logger would stretch the run).
    EXPECT_LT(loop_ns, static_cast<int64_t>(n) * period_ns + 200000000);

    ASSERT_EQ(wmr_logger_close(lg), 0);
    const DecodedLog log = read_wmr_log(path);
    ASSERT_TRUE(log.opened);
    EXPECT_EQ(log.undecodable, 0);
    ASSERT_FALSE(log.stats.empty());
    EXPECT_EQ(log.stats.back().ring_drops, static_cast<int64_t>(n - o.ring_capacity));
    EXPECT_EQ(log.stats.back().ring_high_water, 256);
    EXPECT_EQ(log.stats.back().ring_pushed, 256);
    EXPECT_EQ(log.state.back().cycle, 255) << "the last record that made it into the ring";
    std::remove(path.c_str());
}

// A controller killed with SIGKILL leaves a log readable up to the last flush:
// every event complete, the file ending on an event boundary.
TEST(Logger, SigkilledWriterLeavesReadableLog)
{
    const std::string path = tmp_path("killed.lcmlog");
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const wmr_params p = defaults();
        const std::string url = "file://" + path + "?mode=w&flush_s=0.05";
        char err[WMR_ERR_LEN];
        wmr_logger *lg = nullptr;
        if (wmr_logger_open(&lg, url.c_str(), &p, err, sizeof err) != 0) {
            _exit(3);
        }
        for (uint64_t i = 0;; ++i) {
            const wmr_log_record r = make(i);
            (void)wmr_logger_push(lg, &r);
            const timespec ts{0, 1000000};
            nanosleep(&ts, nullptr);
        }
    }
    const timespec wait{0, 700000000};
    nanosleep(&wait, nullptr);
    ASSERT_EQ(kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);

    // walk the event headers: the file must end exactly after the last event
    std::ifstream f(path, std::ios::binary);
    ASSERT_TRUE(f.good()) << path;
    std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    size_t off = 0;
    int events = 0;
    auto be32 = [&](size_t at) {
        return (static_cast<uint32_t>(bytes[at]) << 24) | (static_cast<uint32_t>(bytes[at + 1]) << 16) |
               (static_cast<uint32_t>(bytes[at + 2]) << 8) | static_cast<uint32_t>(bytes[at + 3]);
    };
    while (off + 28u <= bytes.size()) {
        ASSERT_EQ(be32(off), 0xEDA1DA01u) << "sync word at byte " << off;
        const size_t ch = be32(off + 20u), data = be32(off + 24u);
        off += 28u + ch + data;
        ++events;
    }
    EXPECT_EQ(off, bytes.size()) << "the log ends in the middle of an event";
    const DecodedLog log = read_wmr_log(path);
    EXPECT_EQ(log.undecodable, 0);
    const int fast = log.count.count("WMR_STATE") ? log.count.at("WMR_STATE") : 0;
    std::printf("killed after 0.7 s: %d events on disk, %d on WMR_STATE, file %zu bytes\n", events, fast, bytes.size());
    // 0.7 s at ~1 kHz (nanosleep-paced) and 100 Hz: at least 0.3 s of messages flushed
    EXPECT_GE(fast, 30);
    std::remove(path.c_str());
}

// Bus counters are cumulative: a loop that samples them only every Nth record
// (zeros in between) still gets the latest values published on WMR_STATS.
TEST(Logger, BusCountersSampledEveryNthRecordArePublishedAsTheLatest)
{
    const wmr_params p = defaults();
    const std::string path = tmp_path("bus.lcmlog");
    const std::string url = "file://" + path;
    char err[WMR_ERR_LEN];
    wmr_logger *lg = nullptr;
    ASSERT_EQ(wmr_logger_open(&lg, url.c_str(), &p, err, sizeof err), 0) << err;
    for (uint64_t i = 1; i <= 1000; ++i) {
        wmr_log_record r = make(i);
        std::memset(&r.hal, 0, sizeof r.hal);
        if (i % 100u == 1u) { // sampled on cycles 1, 101, ...: the slow channel publishes on 100, 200, ...
            r.hal.tx_frames = 3u * i;
            r.hal.rx_frames = 2u * i;
            r.hal.error_frames = i / 100u;
        }
        ASSERT_EQ(wmr_logger_push(lg, &r), 0);
    }
    ASSERT_EQ(wmr_logger_close(lg), 0);
    const DecodedLog log = read_wmr_log(path);
    ASSERT_GE(log.stats.size(), 10u);
    for (const wmr_stats_t &s : log.stats) {
        if (s.cycle >= 100) {
            const int64_t sampled = (s.cycle - 1) / 100 * 100 + 1; // the last sampled cycle before it
            EXPECT_EQ(s.bus_tx_frames, 3 * sampled) << "cycle " << s.cycle;
            EXPECT_EQ(s.bus_rx_frames, 2 * sampled) << "cycle " << s.cycle;
        }
    }
    EXPECT_EQ(log.stats.back().bus_error_frames, 9);
    std::remove(path.c_str());
}
