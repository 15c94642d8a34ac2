// The wmr-plan command: a good run, --help, bad arguments (exit 2) and a bad
// configuration (exit 1), each with its message; outputs that would overwrite
// an input or each other, outputs written all or none (also when killed), and
// plans absurd for the robot refused (docs/planner.md).
#include <gtest/gtest.h>

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
#include "wmr/planner/cli.hpp"
#include "wmr_run_cmd.h"

namespace {

using CmdResult = WmrCmdResult;

CmdResult run(const std::string &args)
{
    return wmr_run_cmd(std::string(WMR_PLAN_EXE) + " " + args);
}

std::string tmp(const char *name)
{
    return std::string(::testing::TempDir()) + "wmr_plan_cli_" + std::to_string(getpid()) + "_" + name;
}

const std::string kDefault = std::string(WMR_CONFIG_DIR) + "/default.ini";

std::string slurp(const std::string &path)
{
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

void spit(const std::string &path, const std::string &text)
{
    std::ofstream f(path, std::ios::binary);
    f << text;
}

bool exists(const std::string &path)
{
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

/* A fresh empty directory under the test's temporary directory. */
std::string fresh_dir(const char *name)
{
    const std::string d = tmp(name);
    (void)std::system(("rm -rf '" + d + "'").c_str());
    EXPECT_EQ(::mkdir(d.c_str(), 0755), 0) << d;
    return d;
}

/* Names in dir that are temporary files of an atomic write (".NAME.tmp.PID"). */
std::vector<std::string> temporaries(const std::string &dir)
{
    std::vector<std::string> names;
    DIR *d = ::opendir(dir.c_str());
    if (d == nullptr) {
        return names;
    }
    while (const dirent *e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n.size() > 1u && n[0] == '.' && n.find(".tmp.") != std::string::npos) {
            names.push_back(n);
        }
    }
    ::closedir(d);
    return names;
}

TEST(PlannerCli, PaperScenarioWritesAPlanThatLoadsAndASummary)
{
    const std::string out = tmp("plan.bin"), json = tmp("summary.json"), hdr = tmp("plan.h");
    const CmdResult r =
        run("--config " + kDefault + " --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 17 --samples 3001 --out " +
            out + " --json " + json + " --c-header " + hdr + " --no-optimal");
    std::printf("%s", r.out.c_str());
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("path length"), std::string::npos);
    EXPECT_NE(r.out.find("eta (paper rule)"), std::string::npos);
    EXPECT_NE(r.out.find("eta (exact)"), std::string::npos);
    wmr_params p;
    char err[512];
    ASSERT_EQ(wmr_config_load(kDefault.c_str(), &p, err, sizeof err), 0) << err;
    std::vector<wmr_plan_sample> storage(3001);
    wmr_plan plan;
    ASSERT_EQ(wmr_plan_load_file(out.c_str(), &p, storage.data(), storage.size(), &plan, err, sizeof err), 0) << err;
    EXPECT_EQ(plan.header.sample_count, 3001u);
    std::ifstream j(json);
    std::stringstream ss;
    ss << j.rdbuf();
    EXPECT_NE(ss.str().find("\"eta_exact\""), std::string::npos);
    EXPECT_NE(ss.str().find("\"duration_exact_s\""), std::string::npos);
    std::ifstream h(hdr);
    std::stringstream hs;
    hs << h.rdbuf();
    EXPECT_NE(hs.str().find("wmr_plan_data"), std::string::npos);
    /* the same text as wmr_plan_write_c_header makes of the plan file */
    const std::string bytes = slurp(out), hdr2 = tmp("plan2.h");
    ASSERT_EQ(wmr_plan_write_c_header(hdr2.c_str(), "wmr_plan_data", reinterpret_cast<const uint8_t *>(bytes.data()),
                                      bytes.size(), err, sizeof err),
              0)
        << err;
    EXPECT_TRUE(slurp(hdr2) == hs.str());
    std::remove(hdr2.c_str());
    std::remove(out.c_str());
    std::remove(json.c_str());
    std::remove(hdr.c_str());
}

TEST(PlannerCli, HelpExplainsTheCommand)
{
    const CmdResult r = run("--help");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("--config FILE"), std::string::npos);
    EXPECT_NE(r.out.find("--dt-sampling"), std::string::npos);
}

TEST(PlannerCli, BadArgumentsExitTwoNamingTheArgumentAndValue)
{
    const std::string out = " --out " + tmp("never.bin");
    const struct {
        std::string args, expect;
    } cases[] = {
        {"--config " + kDefault + out + " --goal 1.5,seven,90", "--goal '1.5,seven,90'"},
        {"--config " + kDefault + out + " --start 1,2", "--start '1,2'"},
        {"--config " + kDefault + out + " --duration -3", "--duration '-3'"},
        {"--config " + kDefault + out + " --ramp 0", "--ramp '0'"},
        {"--config " + kDefault + out + " --samples 1.5", "--samples '1.5'"},
        {"--config " + kDefault + out + " --samples 100 --dt-sampling 0.001", "--samples and --dt-sampling"},
        {"--config " + kDefault + out + " --duration 0.8", "--duration 0.8"},
        {"--config " + kDefault + out + " --frobnicate", "unknown argument '--frobnicate'"},
        {"--config " + kDefault + out + " --symbol 9lives", "--symbol '9lives'"},
        {"--config " + kDefault, "--out: required"},
        {out, "--config: required"},
        {"--config " + kDefault + out + " --ramp", "--ramp: missing value"},
    };
    for (const auto &c : cases) {
        const CmdResult r = run(c.args);
        EXPECT_EQ(r.status, 2) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << "\n" << r.out;
    }
    std::ifstream never(tmp("never.bin"));
    EXPECT_FALSE(never.good());
}

TEST(PlannerCli, BadConfigurationExitsOneWithTheLoadersMessage)
{
    const std::string cfg = tmp("bad.ini");
    {
        std::ofstream f(cfg);
        f << "[robot]\nwheel_radius_m = -0.18\n";
    }
    const std::string out = tmp("bad.bin");
    CmdResult r = run("--config " + cfg + " --out " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("wheel_radius_m"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("-0.18"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(cfg), std::string::npos) << r.out;
    r = run("--config " + tmp("missing.ini") + " --out " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("missing.ini"), std::string::npos) << r.out;
    std::ifstream never(out);
    EXPECT_FALSE(never.good());
    std::remove(cfg.c_str());
}

TEST(PlannerCli, WrongOptionOrMissingValuePrintsTheUsageLine)
{
    const std::string out = " --out " + tmp("usage.bin");
    const std::string cases[] = {
        "--config " + kDefault + out + " --frobnicate",
        "--config " + kDefault + out + " --goal",
        "--config " + kDefault + " --out",
        "-x",
    };
    for (const auto &c : cases) {
        const CmdResult r = run(c);
        std::printf("$ wmr-plan %s -> exit %d\n%s", c.c_str(), r.status, r.out.c_str());
        EXPECT_EQ(r.status, 2) << c << "\n" << r.out;
        EXPECT_NE(r.out.find("usage: wmr-plan --config FILE --out PLAN.bin [options]"), std::string::npos) << c << "\n"
                                                                                                           << r.out;
    }
    const CmdResult h = run("--help");
    EXPECT_EQ(h.status, 0);
    EXPECT_EQ(h.out.rfind("usage: wmr-plan --config FILE --out PLAN.bin [options]", 0), 0u) << h.out;
    EXPECT_FALSE(exists(tmp("usage.bin")));
}

TEST(PlannerCli, AnOutputEqualToAnInputOrAnotherOutputIsRefusedBeforeWriting)
{
    const std::string dir = fresh_dir("same");
    const std::string cfg = dir + "/c.ini", other = dir + "/other.bin";
    const std::string cfg_text = slurp(kDefault);
    ASSERT_FALSE(cfg_text.empty());
    spit(cfg, cfg_text);
    const std::string base = "--config " + cfg + " --samples 201 --no-optimal --quiet";
    const struct {
        std::string args, expect_a, expect_b, file;
    } cases[] = {
        {base + " --out " + cfg, "--out", "--config", cfg},
        {base + " --out " + dir + "/../" + dir.substr(dir.rfind('/') + 1u) + "/c.ini", "--out", "--config", cfg},
        {base + " --out " + other + " --json " + cfg, "--json", "--config", cfg},
        {base + " --out " + other + " --c-header " + cfg, "--c-header", "--config", cfg},
        {base + " --out " + other + " --json " + other, "--json", "--out", other},
        {base + " --out " + other + " --c-header " + dir + "/./other.bin", "--c-header", "--out", other},
        {base + " --out " + other + " --json " + dir + "/j.json --c-header " + dir + "/j.json", "--c-header", "--json",
         dir + "/j.json"},
    };
    for (const auto &c : cases) {
        const CmdResult r = run(c.args);
        std::printf("$ wmr-plan %s -> exit %d\n%s", c.args.c_str(), r.status, r.out.c_str());
        EXPECT_EQ(r.status, 2) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.expect_a), std::string::npos) << r.out;
        EXPECT_NE(r.out.find(c.expect_b), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("same file"), std::string::npos) << r.out;
        EXPECT_TRUE(slurp(cfg) == cfg_text) << c.args << ": the configuration was overwritten";
        spit(cfg, cfg_text);
        EXPECT_FALSE(exists(other)) << c.args;
        EXPECT_FALSE(exists(dir + "/j.json")) << c.args;
        EXPECT_TRUE(temporaries(dir).empty()) << c.args;
    }
    /* a symbolic link to the configuration is the same file too */
    ASSERT_EQ(::symlink(cfg.c_str(), (dir + "/link.ini").c_str()), 0);
    const CmdResult r = run(base + " --out " + dir + "/link.ini");
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_TRUE(slurp(cfg) == cfg_text) << "the configuration was overwritten through a link";
}

TEST(PlannerCli, ABadJsonOrHeaderPathWritesNoOutputAndLeavesAnOldOneByteIdentical)
{
    const std::string dir = fresh_dir("allornone");
    const std::string out = dir + "/plan.bin", json = dir + "/s.json";
    const std::string base = "--config " + kDefault + " --samples 201 --no-optimal --quiet";
    const std::string bad_dir = dir + "/no/such/dir";
    const std::string cases[] = {
        base + " --out " + out + " --json " + bad_dir + "/s.json",
        base + " --out " + out + " --c-header " + bad_dir + "/p.h",
        base + " --out " + out + " --json " + json + " --c-header " + bad_dir + "/p.h",
    };
    for (int pass = 0; pass < 2; ++pass) {
        const std::string old = "an old plan file, not a plan\n";
        if (pass == 1) {
            spit(out, old); /* an existing --out must stay byte-identical */
        }
        for (const auto &c : cases) {
            const CmdResult r = run(c);
            std::printf("$ wmr-plan %s -> exit %d\n%s", c.c_str(), r.status, r.out.c_str());
            EXPECT_EQ(r.status, 1) << c << "\n" << r.out;
            EXPECT_NE(r.out.find(bad_dir), std::string::npos) << r.out;
            if (pass == 0) {
                EXPECT_FALSE(exists(out)) << c << ": --out was written although another output failed";
            } else {
                EXPECT_TRUE(slurp(out) == old) << c << ": --out was replaced although another output failed";
            }
            EXPECT_FALSE(exists(json)) << c;
            EXPECT_TRUE(temporaries(dir).empty()) << c;
        }
    }
}

/* Plan 2 000 000 samples (seconds of work), wait until the temporary file of
 * --out appears, send sig: no temporary file may be left, the old --out must
 * be unchanged and the status must say killed by sig. */
void kill_while_planning(int sig, const char *dir_name)
{
    const std::string dir = fresh_dir(dir_name);
    const std::string out = dir + "/big.bin";
    const std::string old = "the previous plan\n";
    spit(out, old);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::signal(sig, SIG_DFL); /* not ignored, whatever the test runner does */
        const int null_fd = ::open("/dev/null", O_WRONLY);
        (void)::dup2(null_fd, 1);
        ::execl(WMR_PLAN_EXE, WMR_PLAN_EXE, "--config", kDefault.c_str(), "--samples", "2000000", "--no-optimal",
                "--quiet", "--out", out.c_str(), static_cast<char *>(nullptr));
        ::_exit(127);
    }
    /* wait for the temporary file of --out, then kill */
    const auto t0 = std::chrono::steady_clock::now();
    bool seen = false;
    int status = 0;
    bool ended = false;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
        if (!temporaries(dir).empty()) {
            seen = true;
            break;
        }
        if (::waitpid(pid, &status, WNOHANG) == pid) {
            ended = true;
            break;
        }
        const struct timespec ms {
            0, 1000000
        };
        ::nanosleep(&ms, nullptr);
    }
    const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!ended) {
        /* well inside the planning work (seconds for 2 000 000 samples) */
        const struct timespec pause {
            0, 300000000
        };
        ::nanosleep(&pause, nullptr);
        ended = ::waitpid(pid, &status, WNOHANG) == pid;
    }
    if (!ended) {
        ::kill(pid, sig);
        ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    }
    std::printf("signal %d (%s): temporary file seen: %s after %.3f s; the program %s\n", sig, strsignal(sig),
                seen ? "yes" : "no", waited_s, ended ? "had ended by itself" : "was sent the signal");
    std::printf("status: %s %d\n", WIFSIGNALED(status) ? "killed by signal" : "exited",
                WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
    for (const auto &n : temporaries(dir)) {
        struct stat st;
        ::stat((dir + "/" + n).c_str(), &st);
        std::printf("left behind: %s (%lld bytes)\n", n.c_str(), static_cast<long long>(st.st_size));
    }
    EXPECT_TRUE(seen) << "no temporary file appeared while planning";
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << "status " << status;
    EXPECT_TRUE(temporaries(dir).empty()) << "a temporary file was left behind";
    EXPECT_TRUE(slurp(out) == old) << "the old --out was changed";
}

TEST(PlannerCli, SigtermWhilePlanningLeavesNoTemporaryAndTheOldOutput)
{
    kill_while_planning(SIGTERM, "killed");
}

TEST(PlannerCli, SigintOrSighupWhilePlanningLikewise)
{
    kill_while_planning(SIGINT, "interrupted");
    kill_while_planning(SIGHUP, "hungup");
}

TEST(PlannerCliParse, ReturnsInsteadOfExitingAndCreatesNothing)
{
    using wmr::planner::CliOptions;
    using wmr::planner::parse_cli;
    const std::string dir = fresh_dir("parse");
    const std::string out = dir + "/p.bin", cfg = kDefault;
    CliOptions o;
    std::string err;
    {
        const char *argv[] = {"wmr-plan", "--config",  cfg.c_str(), "--out",   out.c_str(), "--goal",
                              "2,3,45",   "--samples", "1001",      "--quiet", nullptr};
        ASSERT_EQ(parse_cli(10, argv, &o, &err), 0) << err;
        EXPECT_FALSE(o.help);
        EXPECT_EQ(o.out_path, out);
        EXPECT_EQ(o.samples, 1001u);
        EXPECT_DOUBLE_EQ(o.goal.y_m, 3.0);
        EXPECT_NEAR(o.goal.theta_rad, 0.7853981633974483, 1e-15);
        EXPECT_TRUE(o.quiet);
    }
    {
        const char *argv[] = {"wmr-plan", "--config", cfg.c_str(), "--out", out.c_str(), "--bogus", nullptr};
        o = CliOptions{};
        o.symbol = "kept";
        EXPECT_EQ(parse_cli(6, argv, &o, &err), -EINVAL);
        EXPECT_NE(err.find("'--bogus'"), std::string::npos) << err;
        EXPECT_EQ(o.symbol, "kept") << "options changed on error";
    }
    {
        const char *argv[] = {"wmr-plan", "--out", out.c_str(), "--help", nullptr};
        ASSERT_EQ(parse_cli(4, argv, &o, &err), 0);
        EXPECT_TRUE(o.help);
    }
    EXPECT_FALSE(exists(out));
    EXPECT_TRUE(temporaries(dir).empty());
}

TEST(PlannerCli, PlansAbsurdForTheRobotAreRefusedNamingTheOptionAndValue)
{
    const std::string out = tmp("absurd.bin");
    const std::string base = "--config " + kDefault + " --no-optimal --quiet --out " + out;
    const struct {
        std::string args, expect_a, expect_b;
    } cases[] = {
        {base + " --goal 1e6,1e6,0", "--goal", "1e6,1e6,0"},
        {base + " --goal 1e300,0,0", "--goal", "1e300,0,0"},
        {base + " --start -2000,0,0", "--start", "-2000,0,0"},
        /* inside the coordinate bound, but 1.3 km in 17 s: a cruise of 78 m/s */
        {base + " --goal 900,900,0", "cruise", "--duration"},
        /* the paper's path on 20 samples: 0.54 m between samples */
        {base + " --samples 20", "sample spacing", "--samples"},
    };
    for (const auto &c : cases) {
        std::remove(out.c_str());
        const CmdResult r = run(c.args);
        std::printf("$ wmr-plan %s -> exit %d\n%s", c.args.c_str(), r.status, r.out.c_str());
        EXPECT_NE(r.status, 0) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.expect_a), std::string::npos) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.expect_b), std::string::npos) << c.args << "\n" << r.out;
        EXPECT_FALSE(exists(out)) << c.args;
    }
    /* the scenarios of the repository still plan: the paper's (default and
     * 20 kg), the torque-bound variant (config/fast.ini, 3.6 s) and the
     * fault campaign's short run */
    const std::string cfg = std::string(WMR_CONFIG_DIR);
    const std::string ok[] = {
        "--config " + cfg + "/default.ini --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 17",
        "--config " + cfg + "/load20.ini --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 17",
        "--config " + cfg + "/fast.ini --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 3.6",
        "--config " + cfg + "/default.ini --start 0,0,0 --goal 0.5,2,30 --ramp 0.3 --duration 2",
    };
    for (const auto &c : ok) {
        const CmdResult r = run(c + " --no-optimal --quiet --out " + out);
        EXPECT_EQ(r.status, 0) << c << "\n" << r.out;
    }
    std::remove(out.c_str());
}

} // namespace
