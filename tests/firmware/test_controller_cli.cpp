// The wmr-controller program run as a user runs it (docs/control.md): the
// operator mistakes it refuses at start-up (exit 2, naming the option, the
// file and the value) and the end-of-run checks that set its exit status.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
#include "wmr/plan_synth.h"
#include "wmr_run_cmd.h"

namespace {

const std::string kExe = WMR_CONTROLLER_EXE;
const std::string kDefault = std::string(WMR_CONFIG_DIR) + "/default.ini";

inline std::string tmp(const char *name)
{
    return std::string(::testing::TempDir()) + "wmr_ctl_cli_" + std::to_string(getpid()) + "_" + name;
}

inline WmrCmdResult controller(const std::string &args)
{
    const WmrCmdResult r = wmr_run_cmd(kExe + " " + args);
    std::printf("$ wmr-controller %s\n%s[exit %d]\n", args.c_str(), r.out.c_str(), r.status);
    return r;
}

/* The default configuration with one line replaced (key = value). */
inline std::string config_with(const char *name, const std::string &key, const std::string &line)
{
    std::ifstream in(kDefault);
    const std::string path = tmp(name);
    std::ofstream out(path);
    std::string l;
    while (std::getline(in, l)) {
        out << (l.rfind(key + " ", 0) == 0 ? line : l) << "\n";
    }
    return path;
}

/* The paper's plan for the default configuration, written as a plan file. */
inline std::string write_paper_plan(const char *name)
{
    wmr_params p;
    char err[WMR_ERR_LEN];
    EXPECT_EQ(wmr_config_load(kDefault.c_str(), &p, err, sizeof err), 0) << err;
    wmr_synth_spec spec;
    wmr_synth_paper_spec(&spec, 1001u);
    std::vector<wmr_plan_sample> s(spec.sample_count);
    wmr_plan plan;
    EXPECT_EQ(wmr_synth_plan(&p, &spec, s.data(), s.size(), &plan, err, sizeof err), 0) << err;
    std::vector<uint8_t> buf(wmr_plan_file_size(spec.sample_count));
    const long n = wmr_plan_serialize(&plan.header, s.data(), buf.data(), buf.size());
    EXPECT_GT(n, 0);
    const std::string path = tmp(name);
    EXPECT_EQ(wmr_write_file_atomic(path.c_str(), buf.data(), static_cast<size_t>(n), err, sizeof err), 0) << err;
    return path;
}

inline bool has(const std::string &s, const std::string &what)
{
    return s.find(what) != std::string::npos;
}

const std::string kQuick = "--plan builtin:paper --hal ideal --free-run --no-log";

} // namespace

// --duration: seconds in (0, one year]; inf, nan and values whose nanoseconds
// do not fit are refused naming the range, not run as 0 cycles.
TEST(ControllerCli, DurationBeyondTheMaximumIsRefusedNamingTheRange)
{
    for (const char *v : {"inf", "1e10", "9.3e9", "31536001", "nan"}) {
        const WmrCmdResult r = controller(kQuick + " --duration " + v);
        EXPECT_EQ(r.status, 2) << v;
        EXPECT_TRUE(has(r.out, std::string("--duration = ") + v)) << r.out;
        EXPECT_TRUE(has(r.out, "31536000")) << "the message names the maximum: " << r.out;
        EXPECT_FALSE(has(r.out, "after 0 cycles")) << r.out;
    }
    const WmrCmdResult ok = controller(kQuick + " --duration 0.05");
    EXPECT_EQ(ok.status, 0) << ok.out;
    EXPECT_FALSE(has(ok.out, "after 0 cycles")) << ok.out;
}

// An output naming an input (the same path, another spelling of it, or a
// link to it) is refused before anything is written, naming both options.
TEST(ControllerCli, OutputNamingAnInputIsRefusedBeforeAnythingIsWritten)
{
    const std::string plan = write_paper_plan("plan.bin");
    const std::string cfg = config_with("cfg.ini", "kp_1_s2", "kp_1_s2 = 100");
    const std::string plan_before = wmr_read_text(plan), cfg_before = wmr_read_text(cfg);
    ASSERT_FALSE(plan_before.empty());
    const std::string link = tmp("cfg_link.ini");
    (void)unlink(link.c_str());
    ASSERT_EQ(symlink(cfg.c_str(), link.c_str()), 0);
    const std::string base = "--config " + cfg + " --hal ideal --free-run ";
    const struct {
        std::string args, out_opt, in_opt;
    } cases[] = {
        {base + "--plan " + plan + " --no-log --summary-json " + plan, "--summary-json", "--plan"},
        {base + "--plan builtin:paper --no-log --summary-json " + cfg, "--summary-json", "--config"},
        {base + "--plan builtin:paper --no-log --summary-json " + link, "--summary-json", "--config"},
        {base + "--plan " + plan + " --lcm file://" + plan, "--lcm", "--plan"},
        {base + "--plan " + plan + " --lcm file://" + plan + "?mode=a", "--lcm", "--plan"},
    };
    for (const auto &c : cases) {
        const WmrCmdResult r = controller(c.args);
        EXPECT_EQ(r.status, 2);
        EXPECT_TRUE(has(r.out, "same file")) << r.out;
        EXPECT_TRUE(has(r.out, c.out_opt) && has(r.out, c.in_opt)) << r.out;
        EXPECT_FALSE(has(r.out, "run:")) << "refused before the run: " << r.out;
        EXPECT_EQ(wmr_read_text(plan), plan_before) << c.args;
        EXPECT_EQ(wmr_read_text(cfg), cfg_before) << c.args;
    }
    std::remove(plan.c_str());
    std::remove(cfg.c_str());
    std::remove(link.c_str());
}

// With the tracking check disabled (max_tracking_error_m = 0) a run that
// ends far from the goal is still a failure: the goal tolerance.
TEST(ControllerCli, RunEndingFarFromTheGoalFailsWithTheTrackingCheckDisabled)
{
    const std::string cfg = config_with("notrack.ini", "max_tracking_error_m", "max_tracking_error_m = 0");
    const WmrCmdResult r =
        controller("--config " + cfg + " --plan builtin:paper --hal ideal:1000000 --free-run --no-log");
    EXPECT_EQ(r.status, 1);
    EXPECT_TRUE(has(r.out, "goal_tolerance_m")) << r.out;
    EXPECT_TRUE(has(r.out, "far from the goal")) << r.out;
    const WmrCmdResult ok = controller("--config " + cfg + " --plan builtin:paper --hal ideal --free-run --no-log");
    EXPECT_EQ(ok.status, 0) << ok.out;
    EXPECT_FALSE(has(ok.out, "far from the goal")) << ok.out;
    std::remove(cfg.c_str());
}

// --plan must be a regular file: /dev/null and a FIFO are refused at once
// (a FIFO is not opened for a blocking read), saying so.
TEST(ControllerCli, PlanThatIsNotARegularFileIsRefusedSayingSo)
{
    const std::string fifo = tmp("plan.fifo");
    (void)unlink(fifo.c_str());
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    for (const std::string &p : {std::string("/dev/null"), fifo}) {
        const WmrCmdResult r = wmr_run_cmd("timeout 10 " + kExe + " --plan " + p + " --no-log --free-run");
        std::printf("$ wmr-controller --plan %s\n%s[exit %d]\n", p.c_str(), r.out.c_str(), r.status);
        EXPECT_EQ(r.status, 2) << "124: blocked until timeout killed it";
        EXPECT_TRUE(has(r.out, "not a regular file")) << r.out;
        EXPECT_FALSE(has(r.out, "Is a directory")) << r.out;
        EXPECT_TRUE(has(r.out, p)) << r.out;
    }
    std::remove(fifo.c_str());
}

// A stop signal that lands in the loop's sleep is not a negative wake-up
// latency in the summary.
TEST(ControllerCli, EarlyWakeUpBySignalIsNotANegativeLatency)
{
    const std::string json = tmp("sig.json");
    for (int k = 0; k < 3; ++k) {
        std::remove(json.c_str());
        const pid_t pid =
            wmr_spawn_cmd(kExe + " " + "--plan builtin:paper --hal ideal --duration 30 --no-log --summary-json " + json,
                          tmp("sig.out"));
        ASSERT_GT(pid, 0);
        usleep(1000000); /* past the start-up (plan synthesis), also under qemu-user: in the loop */
        ASSERT_EQ(kill(pid, SIGINT), 0);
        /* 3: stopped by the signal (docs/control.md); 1: a late cycle on a
         * loaded machine is a DT_RANGE fault; with --duration the loop then
         * sleeps in the safe state, so the signal still lands in a sleep */
        const int st = wmr_wait_cmd(pid);
        EXPECT_TRUE(st == 3 || st == 1) << st;
        const std::string s = wmr_read_text(json);
        std::printf("%s\n", s.substr(s.find("\"wake_latency_ns\""), 60).c_str());
        const size_t at = s.find("\"wake_latency_ns\": {\"min\": ");
        ASSERT_NE(at, std::string::npos) << s;
        const long long min_ns = std::stoll(s.substr(at + std::strlen("\"wake_latency_ns\": {\"min\": ")));
        EXPECT_GE(min_ns, 0);
    }
    std::remove(json.c_str());
}

// A process holding the lock of a CAN interface: a controller on the same
// interface is refused before it opens a socket, naming that process.
TEST(ControllerCli, SecondControllerOnTheSameCanInterfaceIsRefusedNamingThePid)
{
    const std::string dir = tmp("lockdir");
    (void)mkdir(dir.c_str(), 0700);
    const std::string lock = dir + "/wmr-can-vcan0.lock", ready = tmp("ready");
    std::remove(ready.c_str());
    const std::string py = "python3 -c \"import fcntl,os,sys,time; f=open('" + lock +
                           "','a'); fcntl.lockf(f, fcntl.LOCK_EX|fcntl.LOCK_NB); open('" + ready +
                           "','w').close(); time.sleep(20)\"";
    const pid_t holder = wmr_spawn_cmd(py, tmp("holder.out"));
    ASSERT_GT(holder, 0);
    for (int i = 0; i < 200 && access(ready.c_str(), F_OK) != 0; ++i) {
        usleep(20000);
    }
    ASSERT_EQ(access(ready.c_str(), F_OK), 0) << "the helper did not take the lock";
    const WmrCmdResult r2 = wmr_run_cmd("WMR_LOCK_DIR=" + dir + " " + kExe +
                                        " --plan builtin:paper --hal socketcan:vcan0 --no-log --state-dir " + dir);
    std::printf("$ WMR_LOCK_DIR=%s wmr-controller --plan builtin:paper --hal socketcan:vcan0 --no-log\n%s[exit %d]\n",
                dir.c_str(), r2.out.c_str(), r2.status);
    EXPECT_EQ(r2.status, 2);
    EXPECT_TRUE(has(r2.out, "pid " + std::to_string(holder))) << r2.out;
    EXPECT_TRUE(has(r2.out, lock)) << r2.out;
    kill(holder, SIGTERM);
    wmr_wait_cmd(holder);
    std::remove(ready.c_str());
    std::remove(lock.c_str());
    rmdir(dir.c_str());
}

// The unclean-exit marker (docs/control.md, "Restart safety"): a run killed
// with SIGKILL leaves it; the next start refuses (exit 2) naming the marker,
// what it says and the command that acknowledges it; after that command the
// run goes and completes; a clean run leaves no marker.
TEST(ControllerCli, RunThatDidNotEndCleanlyBlocksTheNextStartUntilAcknowledged)
{
    const std::string dir = tmp("state");
    (void)mkdir(dir.c_str(), 0700);
    const std::string marker = dir + "/controller.running";
    std::remove(marker.c_str());
    const std::string with_dir = kQuick + " --state-dir " + dir;

    const WmrCmdResult clean = controller(with_dir);
    EXPECT_EQ(clean.status, 0) << clean.out;
    EXPECT_NE(access(marker.c_str(), F_OK), 0) << "a clean run leaves no marker";

    const pid_t pid = wmr_spawn_cmd(
        kExe + " --plan builtin:paper --hal ideal --duration 30 --no-log --state-dir " + dir, tmp("killed.out"));
    ASSERT_GT(pid, 0);
    /* the marker is there from just before the HAL starts (the start-up takes longer under qemu-user) */
    for (int i = 0; i < 1000 && access(marker.c_str(), F_OK) != 0; ++i) {
        usleep(10000);
    }
    ASSERT_EQ(access(marker.c_str(), F_OK), 0) << "the marker while the run is on";
    usleep(300000); /* in the loop */
    ASSERT_EQ(kill(pid, SIGKILL), 0);
    (void)wmr_wait_cmd(pid);
    ASSERT_EQ(access(marker.c_str(), F_OK), 0) << "SIGKILL leaves the marker";
    const std::string text = wmr_read_text(marker);
    EXPECT_TRUE(has(text, "pid " + std::to_string(pid))) << text;
    EXPECT_TRUE(has(text, "plan builtin:paper")) << text;
    EXPECT_TRUE(has(text, "start_time ")) << text;

    const WmrCmdResult refused = controller(with_dir);
    EXPECT_EQ(refused.status, 2) << refused.out;
    EXPECT_TRUE(has(refused.out, marker)) << refused.out;
    EXPECT_TRUE(has(refused.out, "pid " + std::to_string(pid))) << refused.out;
    EXPECT_TRUE(has(refused.out, "wmr-controller --ack-unclean-exit --state-dir " + dir)) << refused.out;
    EXPECT_FALSE(has(refused.out, "run:")) << "refused before the run: " << refused.out;
    EXPECT_EQ(access(marker.c_str(), F_OK), 0) << "a refusal keeps the marker";

    const WmrCmdResult ack = controller("--ack-unclean-exit --state-dir " + dir);
    EXPECT_EQ(ack.status, 0) << ack.out;
    EXPECT_TRUE(has(ack.out, marker) && has(ack.out, "pid " + std::to_string(pid))) << ack.out;
    EXPECT_NE(access(marker.c_str(), F_OK), 0) << "acknowledged: removed";
    const WmrCmdResult again = controller("--ack-unclean-exit --state-dir " + dir);
    EXPECT_EQ(again.status, 0) << again.out;
    EXPECT_TRUE(has(again.out, "nothing to acknowledge")) << again.out;

    const WmrCmdResult after = controller(with_dir);
    EXPECT_EQ(after.status, 0) << after.out;
    EXPECT_TRUE(has(after.out, "run: DONE")) << after.out;
    EXPECT_NE(access(marker.c_str(), F_OK), 0);
    std::remove(tmp("killed.out").c_str());
    rmdir(dir.c_str());
}

// The simulated robot without --state-dir neither needs nor leaves a marker
// (every run is a new simulated robot); with SocketCAN a state directory that
// cannot take the marker refuses the start, naming the directory.
TEST(ControllerCli, MarkerIsKeptForTheRealRobotAndOnlyOnRequestForTheSimulatedOne)
{
    const WmrCmdResult ideal = wmr_run_cmd("STATE_DIRECTORY=/nonexistent-wmr-state " + kExe + " " + kQuick);
    EXPECT_EQ(ideal.status, 0) << ideal.out;
    const std::string dir = tmp("lockdir2");
    (void)mkdir(dir.c_str(), 0700);
    const WmrCmdResult can = wmr_run_cmd("WMR_LOCK_DIR=" + dir + " STATE_DIRECTORY=/nonexistent-wmr-state " + kExe +
                                         " --plan builtin:paper --hal socketcan:wmrnosuch0 --no-log");
    std::printf("$ STATE_DIRECTORY=/nonexistent-wmr-state wmr-controller ... --hal socketcan:wmrnosuch0\n%s[exit %d]\n",
                can.out.c_str(), can.status);
    EXPECT_EQ(can.status, 2);
    EXPECT_TRUE(has(can.out, "state directory /nonexistent-wmr-state")) << can.out;
    std::remove((dir + "/wmr-can-wmrnosuch0.lock").c_str());
    rmdir(dir.c_str());
}
