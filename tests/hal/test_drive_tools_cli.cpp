// The command lines of wmr-sim-drives (sim/cia402/server.cpp) and
// wmr-can-master (hal/cli/wmr_can_master.c): --help, unknown options and
// numbers that are not numbers. All of it is decided before a CAN socket is
// opened, so these tests need no SocketCAN.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <vector>

#include "wmr_run_cmd.h"

namespace {

using CmdResult = WmrCmdResult;

CmdResult run(const char *exe, const std::string &args)
{
    return wmr_run_cmd(std::string(exe) + " " + args);
}

bool has(const CmdResult &r, const std::string &s)
{
    return r.out.find(s) != std::string::npos;
}

struct Tool {
    const char *exe;
    const char *name;
};
const Tool kTools[] = {{WMR_SIM_DRIVES_EXE, "wmr-sim-drives"}, {WMR_CAN_MASTER_EXE, "wmr-can-master"}};

const std::string kConfig = std::string("--config ") + WMR_CONFIG_DIR + "/default.ini";

} // namespace

TEST(DriveToolsCli, HelpPrintsUsageAndExitsZero)
{
    for (const Tool &t : kTools) {
        for (const char *opt : {"--help", "-h"}) {
            const CmdResult r = run(t.exe, opt);
            EXPECT_EQ(0, r.status) << t.name << " " << opt << ":\n" << r.out;
            EXPECT_TRUE(has(r, std::string("usage: ") + t.name)) << r.out;
            EXPECT_FALSE(has(r, "unknown option")) << r.out;
            EXPECT_FALSE(has(r, "needs a value")) << r.out;
        }
    }
}

TEST(DriveToolsCli, UnknownOptionNamesItAndPrintsUsage)
{
    for (const Tool &t : kTools) {
        for (const std::string &args : std::vector<std::string>{"--bogus", "--bogus 1", kConfig + " --bogus"}) {
            const CmdResult r = run(t.exe, args);
            EXPECT_EQ(2, r.status) << t.name << " " << args << ":\n" << r.out;
            EXPECT_TRUE(has(r, "unknown option '--bogus'")) << t.name << " " << args << ":\n" << r.out;
            EXPECT_TRUE(has(r, std::string("usage: ") + t.name)) << r.out;
        }
    }
}

TEST(DriveToolsCli, MissingValueNamesTheOption)
{
    for (const Tool &t : kTools) {
        const CmdResult r = run(t.exe, kConfig + " --iface");
        EXPECT_EQ(2, r.status) << t.name << ":\n" << r.out;
        EXPECT_TRUE(has(r, "--iface needs a value")) << t.name << ":\n" << r.out;
        EXPECT_TRUE(has(r, std::string("usage: ") + t.name)) << r.out;
    }
}

namespace {

// Each bad number: exit 2, and the message names the option, the value and
// what is expected.
void expect_refused(const Tool &t, const std::string &opt, const std::string &value, const std::string &expected)
{
    const CmdResult r = run(t.exe, "--iface vcan0 " + kConfig + " " + opt + " '" + value + "'");
    EXPECT_EQ(2, r.status) << t.name << " " << opt << " " << value << ":\n" << r.out;
    EXPECT_TRUE(has(r, opt + " '" + value + "': expected " + expected)) << t.name << " " << opt << " " << value << ":\n"
                                                                        << r.out;
}

} // namespace

TEST(DriveToolsCli, CanMasterRefusesBadNumbers)
{
    const Tool &m = kTools[1];
    for (const char *v : {"abc", "10x", "-1", "", "99999999999999999999"}) {
        expect_refused(m, "--cycles", v, "a whole number in [0, 2147483647]");
    }
    expect_refused(m, "--after-fault", "abc", "a whole number in [0, 2147483647]");
    for (const char *v : {"abc", "5ms", "0", "1e5", "nan"}) {
        expect_refused(m, "--deadline-ms", v, "a number in (0, 10000]");
    }
    for (const char *v : {"1", "1,2x", "x,1", "inf,0", "1,"}) {
        expect_refused(m, "--torque", v, "R,L: two numbers in N m");
    }
}

TEST(DriveToolsCli, SimDrivesRefusesBadNumbers)
{
    const Tool &s = kTools[0];
    for (const char *v : {"abc", "-1", "1.5"}) {
        expect_refused(s, "--seed", v, "a whole number in [0, 18446744073709551615]");
    }
    for (const char *v : {"abc", "10s", "-1", "nan"}) {
        expect_refused(s, "--duration", v, "a number in [0, 1e+07] s");
    }
    for (const char *v : {"abc", "0", "2.5"}) {
        expect_refused(s, "--substeps", v, "a whole number in [1, 10000]");
    }
    for (const char *v : {"abc", "5%", "100"}) {
        expect_refused(s, "--uncertainty", v, "a number in (-50, 100) %");
    }
    for (const char *v : {"abc", "-5", "12000.5", "2:12000", "0:", "0:1:2", "x:12000", "1:4294967296"}) {
        expect_refused(s, "--rated-torque-mnm", v, "[D:]V (drive 0|1; V mN m, a whole number in [0, 4294967295])");
    }
    for (const char *v : {"2", "-1", "x", "0:1"}) {
        expect_refused(s, "--fixed-mapping", v, "D (drive 0|1)");
    }
    for (const char *v : {"0.01abc", "abc", "0.01,x", "-1"}) {
        expect_refused(s, "--noise", v, "off, default or VEL_RAD_S[,ENC_COUNTS] (numbers >= 0)");
    }
}

TEST(DriveToolsCli, GoodNumbersGetPastTheArgumentsWithoutACanSocket)
{
    // Valid arguments and a configuration that does not exist: the program
    // stops at the configuration (exit 2, its message), before any socket.
    const CmdResult m = run(WMR_CAN_MASTER_EXE, "--iface vcan0 --config /nonexistent.ini --cycles 10 --after-fault 0 "
                                                "--deadline-ms 2.5 --torque 1,-1 --free-run");
    EXPECT_EQ(2, m.status) << m.out;
    EXPECT_TRUE(has(m, "/nonexistent.ini: cannot open configuration")) << m.out;
    const CmdResult s = run(WMR_SIM_DRIVES_EXE, "--iface vcan0 --config /nonexistent.ini --seed 7 --duration 1.5 "
                                                "--substeps 2 --uncertainty 5 --rated-torque-mnm 12000 --noise 0.01,1");
    EXPECT_EQ(2, s.status) << s.out;
    EXPECT_TRUE(has(s, "/nonexistent.ini: cannot open configuration")) << s.out;
}

TEST(DriveToolsCli, SimDrivesRefusesBadInjections)
{
    const Tool &s = kTools[0];
    const std::string dtk = "D:T:K (drive 0|1, plant time >= 0 s, cycles in [1, 4294967295])";
    for (const char *v : {"1:0.2:-1", "1:0.2:0", "1:0.2:2x", "2:0.2:2", "1:-1:2", "1:nan:2", "1:0.2", "1:0.2:2:3"}) {
        expect_refused(s, "--drop-tpdo", v, dtk);
    }
    expect_refused(s, "--dup-tpdo", "0:1:99999999999", dtk);
    for (const char *v : {"0:1:0", "0:1:1001", "0:1:2:0", "0:1:2:-1"}) {
        expect_refused(s, "--delay-tpdo", v,
                       "D:T:K[:N] (drive 0|1, plant time >= 0 s, delay in [1, 1000] cycles, N in [1, 100000] SYNCs)");
    }
    for (const char *v : {"0:1:0", "0:1:1e3", "0:1:1000000001"}) {
        expect_refused(s, "--encoder-jump", v,
                       "D:T:COUNTS (drive 0|1, plant time >= 0 s, COUNTS != 0, |COUNTS| <= 1e9)");
    }
    for (const char *v : {"0:1:0", "0:1:10000", "0:1:xyz", "0:1:-1"}) {
        expect_refused(s, "--fault", v, "D:T[:CODE] (drive 0|1, plant time >= 0 s, CODE hex in [1, FFFF])");
    }
    for (const char *v : {"0", "0:1x", "-1:1"}) {
        expect_refused(s, "--heartbeat-stop", v, "D:T (drive 0|1, plant time >= 0 s)");
    }
    for (const char *v : {"0,0", "0,0,x", "0,0,0,", "nan,0,0", "1e999,0,0"}) {
        expect_refused(s, "--start-pose", v, "X,Y,THETA_DEG (three numbers: m, m, degrees)");
    }
    expect_refused(s, "--no-follow", "0", "D:T (drive 0|1, plant time >= 0 s)");
    for (const char *v : {"0", "2:0", "0:128", "0:x"}) {
        expect_refused(s, "--reject-mode", v, "D:M (drive 0|1, mode -128..127 that 0x6061 reads)");
    }
    for (const char *v : {"0:0:4210", "0:1:0", "0:1:10000", "0:1:4210:100", "0:1"}) {
        expect_refused(s, "--boot-emcy", v,
                       "D:K:CODE[:REG] (drive 0|1, SDO reply 1..1000, CODE hex 1..FFFF, REG hex 0..FF)");
    }
    for (const char *v : {"0:0", "0:1001", "0:5:0", "0:5:101", "1"}) {
        expect_refused(s, "--reboot-at-sdo", v, "D:K[:N] (drive 0|1, SDO reply 1..1000, N 1..100 reboots)");
    }
}

TEST(DriveToolsCli, SimDrivesAcceptsGoodInjections)
{
    const CmdResult r =
        run(WMR_SIM_DRIVES_EXE, "--iface vcan0 --config /nonexistent.ini --drop-tpdo 1:0.2:2 --dup-tpdo 0:1:3 "
                                "--delay-tpdo 0:1:2 --delay-tpdo 1:0.5:3:4 --encoder-jump 0:1:-500 --fault 1:0.3:3210 "
                                "--fault 0:0.2 --heartbeat-stop 1:0.3 --late-tpdo 0:1 --reverse-tpdo 0:1:2 "
                                "--start-pose 0,-1.5,90 --no-follow 1:0 --reject-mode 0:-2 --boot-emcy 1:6:4210 "
                                "--boot-emcy 0:2:FF00:80 --reboot-at-sdo 0:12 --reboot-at-sdo 1:3:4 "
                                "--fixed-mapping 1 --rated-torque-mnm 0:12000 --rated-torque-mnm 1:9000");
    EXPECT_EQ(2, r.status) << r.out;
    EXPECT_TRUE(has(r, "/nonexistent.ini: cannot open configuration")) << r.out;
}
