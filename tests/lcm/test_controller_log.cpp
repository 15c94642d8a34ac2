// The real controller (wmr-controller, ideal HAL) and its LCM log: what the
// log file holds when operators make mistakes (docs/logging.md, docs/control.md).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "log_reader.h"
#include "wmr_run_cmd.h"

namespace {

const std::string kExe = WMR_CONTROLLER_EXE;

inline std::string tmp(const char *name)
{
    return std::string(::testing::TempDir()) + "wmr_ctl_log_" + std::to_string(getpid()) + "_" + name;
}

inline WmrCmdResult controller(const std::string &args)
{
    const WmrCmdResult r = wmr_run_cmd(kExe + " " + args);
    std::printf("$ wmr-controller %s\n%s[exit %d]\n", args.c_str(), r.out.c_str(), r.status);
    return r;
}

inline bool has(const std::string &s, const std::string &what)
{
    return s.find(what) != std::string::npos;
}

} // namespace

// Two controllers on one file:// log: the second is refused (exit 2) naming
// the first one's pid, and the first one's log reads back whole.
TEST(ControllerLog, SecondControllerOnTheSameLogFileIsRefusedNamingThePid)
{
    const std::string log = tmp("shared.lcm"), out1 = tmp("first.out");
    std::remove(log.c_str());
    const pid_t first =
        wmr_spawn_cmd(kExe + " --plan builtin:paper --hal ideal --duration 1.5 --lcm file://" + log, out1);
    ASSERT_GT(first, 0);
    struct stat st;
    for (int i = 0; i < 200 && !(stat(log.c_str(), &st) == 0 && st.st_size > 0); ++i) {
        usleep(10000);
    }
    usleep(200000);
    const WmrCmdResult r = controller("--plan builtin:paper --hal ideal --free-run --lcm file://" + log);
    EXPECT_EQ(r.status, 2);
    EXPECT_TRUE(has(r.out, "pid " + std::to_string(first))) << r.out;
    EXPECT_TRUE(has(r.out, log)) << r.out;
    const int first_status = wmr_wait_cmd(first); /* 1: DT_RANGE on a loaded machine (a late cycle) */
    EXPECT_TRUE(first_status == 0 || first_status == 1) << wmr_read_text(out1);
    std::printf("first controller:\n%s", wmr_read_text(out1).c_str());
    const DecodedLog d = read_wmr_log(log);
    ASSERT_TRUE(d.opened);
    EXPECT_EQ(d.undecodable, 0);
    ASSERT_FALSE(d.state.empty());
    for (size_t i = 1; i < d.state.size(); ++i) {
        ASSERT_GT(d.state[i].cycle, d.state[i - 1].cycle) << "one run's cycles, in order (message " << i << ")";
    }
    EXPECT_GE(d.state.back().cycle, 500) << "the first run's log to its end";
    std::remove(log.c_str());
    std::remove(out1.c_str());
}

// A log URL that cannot be opened is a start-up error naming the URL, not a
// run without a log.
TEST(ControllerLog, BadLogUrlIsAStartUpError)
{
    for (const std::string &url : {std::string("nosuch://x"), std::string("file:///nonexistent-dir/x.lcm"),
                                   std::string("file://") + tmp("x.lcm") + "?mode=q"}) {
        const WmrCmdResult r = controller("--plan builtin:paper --hal ideal --free-run --lcm '" + url + "'");
        EXPECT_EQ(r.status, 2);
        EXPECT_TRUE(has(r.out, url)) << r.out;
        EXPECT_FALSE(has(r.out, "run:")) << "refused before the run: " << r.out;
    }
}

// The cycle the fault message names is the cycle of the log's first FAULT
// record.
TEST(ControllerLog, FaultMessageNamesTheLogCycle)
{
    const std::string log = tmp("fault.lcm"), json = tmp("fault.json");
    const WmrCmdResult r = controller("--plan builtin:paper --hal ideal:1000000 --free-run --lcm file://" + log +
                                      " --summary-json " + json);
    EXPECT_EQ(r.status, 1);
    const size_t at = r.out.find("FAULT TRACKING at cycle ");
    ASSERT_NE(at, std::string::npos) << r.out;
    const long long said = std::atoll(r.out.c_str() + at + std::string("FAULT TRACKING at cycle ").size());
    const DecodedLog d = read_wmr_log(log);
    long long logged = -1;
    for (const auto &s : d.state) {
        if (s.run_state == 4) {
            logged = s.cycle;
            break;
        }
    }
    EXPECT_EQ(said, logged);
    const size_t sum = r.out.find("fault: TRACKING at cycle ");
    ASSERT_NE(sum, std::string::npos) << r.out;
    EXPECT_EQ(std::atoll(r.out.c_str() + sum + std::string("fault: TRACKING at cycle ").size()), logged);
    const std::string j = wmr_read_text(json);
    EXPECT_TRUE(has(j, "\"fault_log_cycle\": " + std::to_string(logged))) << j;
    std::remove(log.c_str());
    std::remove(json.c_str());
}

// The wake-up latency the log records is the cycle's own (wake minus its
// deadline, >= 0), not measured against the next cycle's deadline.
TEST(ControllerLog, LoggedWakeLatencyIsNotNegative)
{
    const std::string log = tmp("lat.lcm");
    const WmrCmdResult r = controller("--plan builtin:paper --hal ideal --duration 0.5 --lcm file://" + log);
    EXPECT_TRUE(r.status == 0 || r.status == 1) << "1: DT_RANGE on a loaded machine (a late cycle)";
    const DecodedLog d = read_wmr_log(log);
    ASSERT_FALSE(d.stats.empty());
    int negative = 0;
    for (const auto &s : d.stats) {
        negative += s.wake_latency_last_ns < 0 ? 1 : 0;
    }
    std::printf("%zu stats messages, %d with a negative wake_latency_last_ns (first %lld ns)\n", d.stats.size(),
                negative, static_cast<long long>(d.stats.front().wake_latency_last_ns));
    EXPECT_EQ(negative, 0);
    std::remove(log.c_str());
}
