// The wmr-plan command: a good run, --help, bad arguments (exit 2) and a bad
// configuration (exit 1), each with its message.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"

namespace {

struct CmdResult {
    int status;
    std::string out; // stdout + stderr
};

CmdResult run(const std::string &args)
{
    const std::string cmd = std::string(WMR_PLAN_EXE) + " " + args + " 2>&1";
    CmdResult r{-1, ""};
    FILE *f = popen(cmd.c_str(), "r");
    if (f == nullptr) {
        return r;
    }
    char buf[512];
    while (fgets(buf, sizeof buf, f) != nullptr) {
        r.out += buf;
    }
    const int st = pclose(f);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

std::string tmp(const char *name)
{
    return std::string(::testing::TempDir()) + "wmr_plan_cli_" + std::to_string(getpid()) + "_" + name;
}

const std::string kDefault = std::string(WMR_CONFIG_DIR) + "/default.ini";

TEST(PlannerCli, PaperScenarioWritesAPlanThatLoadsAndASummary)
{
    const std::string out = tmp("plan.bin"), json = tmp("summary.json"), hdr = tmp("plan.h");
    const CmdResult r = run("--config " + kDefault + " --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 17 --samples 3001 --out " +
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

}  // namespace
