// The real controller (wmr-controller, ideal HAL, real time) stopped by a
// terminating signal (docs/control.md, "Signals and exit status"): exit 3, the
// summary names the signal, and the log's last records are the stop cycle
// (zero torque command, quick stop) that came within a period of the signal.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "log_reader.h"
#include "wmr_run_cmd.h"

namespace {

const std::string kExe = WMR_CONTROLLER_EXE;
constexpr int kExitSignal = 3;       /* docs/control.md */
constexpr double kPeriodUs = 1000.0; /* config/default.ini [loop] rate_hz = 1000 */
/* a wake-up can be late by this much on a loaded machine (or under qemu-user);
 * the stop cycle is then late too, but still the first cycle after the signal */
constexpr double kSlackUs = 100000.0;

inline std::string tmp(const std::string &name)
{
    return std::string(::testing::TempDir()) + "wmr_ctl_stop_" + std::to_string(getpid()) + "_" + name;
}

/* config/default.ini with the lateness tolerance as wide as [loop] allows (and
 * the drives' RPDO deadline above it, as the configuration requires): a
 * loaded machine's late wake-ups (this test runs beside others on shared
 * cores) are not the fault that ends the run before the signal. The stop
 * cycle does not depend on these settings. */
inline std::string relaxed_config()
{
    std::ifstream in(std::string(WMR_CONFIG_DIR) + "/default.ini");
    const std::string path = tmp("relaxed.ini");
    std::ofstream out(path);
    std::string l;
    while (std::getline(in, l)) {
        if (l.rfind("max_cycle_gap_s ", 0) == 0) {
            l = "max_cycle_gap_s = 1.0";
        } else if (l.rfind("max_late_stalls ", 0) == 0) {
            l = "max_late_stalls = 100000";
        } else if (l.rfind("rpdo_timeout_ms ", 0) == 0) {
            l = "rpdo_timeout_ms = 1500"; /* must exceed max_cycle_gap_s */
        }
        out << l << "\n";
    }
    return path;
}

inline bool has(const std::string &s, const std::string &what)
{
    return s.find(what) != std::string::npos;
}

inline long long json_int(const std::string &j, const std::string &key)
{
    const size_t at = j.find("\"" + key + "\": ");
    return at == std::string::npos ? -2 : std::atoll(j.c_str() + at + key.size() + 4);
}

inline int64_t realtime_us()
{
    struct timeval tv;
    gettimeofday(&tv, nullptr);
    return static_cast<int64_t>(tv.tv_sec) * 1000000 + tv.tv_usec;
}

struct StopRun {
    int status = -1;
    std::string out, json;
    DecodedLog log;
    int64_t kill_us = 0;
};

/* The paper plan in real time with a file log; sig after 1 s (past the
 * start-up, also under qemu-user), preceded by SIGPIPE when asked. */
StopRun run_and_signal(int sig, const std::string &name, bool pipe_first)
{
    StopRun r;
    const std::string log = tmp(name + ".lcm"), json = tmp(name + ".json"), out = tmp(name + ".out");
    std::remove(log.c_str());
    std::remove(json.c_str());
    const std::string cfg = relaxed_config();
    const pid_t pid = wmr_spawn_cmd(kExe + " --config " + cfg + " --plan builtin:paper --hal ideal --lcm 'file://" +
                                        log + "?mode=w' --summary-json " + json,
                                    out);
    EXPECT_GT(pid, 0);
    if (pid <= 0) {
        return r;
    }
    usleep(1000000);
    if (pipe_first) {
        EXPECT_EQ(kill(pid, SIGPIPE), 0);
        usleep(200000);
    }
    r.kill_us = realtime_us();
    EXPECT_EQ(kill(pid, sig), 0);
    r.status = wmr_wait_cmd(pid);
    r.out = wmr_read_text(out);
    r.json = wmr_read_text(json);
    r.log = read_wmr_log(log);
    std::printf("$ wmr-controller ... (%s after 1 s)\n%s[exit %d]\n", strsignal(sig), r.out.c_str(), r.status);
    std::remove(log.c_str());
    std::remove(json.c_str());
    std::remove(out.c_str());
    std::remove(cfg.c_str());
    return r;
}

/* A fault before the signal (exit 1; a DT_RANGE on a very loaded machine,
 * which the configuration cannot widen): another try, at most three. */
StopRun run_until_signalled(int sig, const std::string &name, bool pipe_first = false)
{
    StopRun r;
    for (int attempt = 0; attempt < 3; ++attempt) {
        r = run_and_signal(sig, name, pipe_first);
        if (!(r.status == 1 && !has(r.json, "\"fault\": \"QUICK_STOP\""))) {
            break;
        }
        std::printf("a fault before the signal (a loaded machine): again\n");
    }
    return r;
}

void expect_stopped_by(const StopRun &r, const std::string &name)
{
    EXPECT_EQ(r.status, kExitSignal) << r.out;
    EXPECT_TRUE(has(r.out, "stopped by " + name + ": zero torque and quick stop")) << r.out;
    EXPECT_TRUE(has(r.json, "\"stop_signal\": \"" + name + "\"")) << r.json;
    EXPECT_TRUE(has(r.json, "\"fault\": \"QUICK_STOP\"")) << r.json;
    const long long stop_cycle = json_int(r.json, "stop_log_cycle");
    EXPECT_GT(stop_cycle, 2) << "the stop came mid-run, after START: " << r.json;
    ASSERT_TRUE(r.log.opened);
    EXPECT_EQ(r.log.undecodable, 0);
    ASSERT_GE(r.log.state.size(), 2u);
    ASSERT_FALSE(r.log.torques.empty());
    /* the last records (the logger publishes the final record on every
     * channel) are the stop cycle: quick stop, zero torque command */
    const wmr_loop_state_t &last = r.log.state.back();
    EXPECT_EQ(last.cycle, stop_cycle);
    EXPECT_EQ(last.run_state, 4);
    EXPECT_EQ(r.log.state_run_names.back(), "FAULT");
    EXPECT_EQ(last.fault_code, 11) << "WMR_FAULT_QUICK_STOP";
    const wmr_loop_state_t &before = r.log.state[r.log.state.size() - 2u];
    EXPECT_EQ(before.run_state, 1) << "RUNNING until the stop cycle (cycle " << before.cycle << ")";
    const wmr_torques_t &tq = r.log.torques.back();
    EXPECT_EQ(tq.cycle, stop_cycle);
    EXPECT_TRUE(tq.quick_stop);
    EXPECT_EQ(tq.command_nm[0], 0.0);
    EXPECT_EQ(tq.command_nm[1], 0.0);
    /* within a period of the signal: sampled after it, by the next deadline */
    const double delay_us = static_cast<double>(last.sample_utime - r.kill_us);
    std::printf("%s: stop cycle %lld sampled %.0f us after the signal was sent (period %.0f us)\n", name.c_str(),
                stop_cycle, delay_us, kPeriodUs);
    EXPECT_GE(delay_us, 0.0);
    EXPECT_LE(delay_us, kPeriodUs + kSlackUs);
}

} // namespace

// SIGHUP, SIGINT, SIGQUIT and SIGTERM each end the run as SIGTERM does.
TEST(ControllerStop, EachTerminatingSignalStopsWithALoggedQuickStopCycle)
{
    const struct {
        int sig;
        const char *name;
    } sigs[] = {{SIGHUP, "SIGHUP"}, {SIGINT, "SIGINT"}, {SIGQUIT, "SIGQUIT"}, {SIGTERM, "SIGTERM"}};
    for (const auto &s : sigs) {
        SCOPED_TRACE(s.name);
        expect_stopped_by(run_until_signalled(s.sig, s.name, false), s.name);
    }
}

// SIGPIPE (a socket's peer gone) does not end the run: the SIGTERM after it does.
TEST(ControllerStop, SigpipeDoesNotKillIt)
{
    const StopRun r = run_until_signalled(SIGTERM, "pipe", true);
    expect_stopped_by(r, "SIGTERM");
}
