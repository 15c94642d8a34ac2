// The pure CiA 402 master against the fake bus: the exact frames of boot,
// enable, a cycle, faults and shutdown, and the boot failures.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "fake_bus.hpp"

extern "C" {
#include "wmr/config.h"
}

using wmr_test::FakeBus;
using Lines = std::vector<std::string>;

namespace {

const Lines kSdoNode1 = {
    "601#4000100000000000", // read 0x1000 device type
    "601#2F6060000A000000", // 0x6060 = 10 (cyclic synchronous torque)
    "601#2FC2600101000000", // 0x60C2:01 interpolation time period value 1
    "601#2FC26002FD000000", // 0x60C2:02 index -3: 1 x 10^-3 s
    "601#40C2600100000000", //   read back
    "601#40C2600200000000",
    "601#23061000E8030000", // 0x1006 communication cycle period 1000 us
    "601#4006100000000000", //   read back
    "601#2B17100032000000", // 0x1017 = 50 ms
    "601#2300140101020080", // RPDO1 COB-ID 0x201, disabled
    "601#2F00140201000000", // RPDO1 transmission type 1 (synchronous)
    "601#2F00160000000000", // RPDO1 mapping: clear
    "601#2300160110004060", //   0x6040:00, 16 bit
    "601#2300160210007160", //   0x6071:00, 16 bit
    "601#2F00160002000000", //   2 entries
    "601#2300140101020000", // RPDO1 COB-ID 0x201, enabled
    "601#2300180181010080", // TPDO1 COB-ID 0x181, disabled
    "601#2F00180201000000", // TPDO1 on every SYNC
    "601#2F001A0000000000",
    "601#23001A0110004160", //   0x6041:00, 16 bit
    "601#23001A0220006460", //   0x6064:00, 32 bit
    "601#2F001A0002000000", "601#2300180181010000",
    "601#2301180181020080", // TPDO2 COB-ID 0x281, disabled
    "601#2F01180201000000", "601#2F011A0000000000",
    "601#23011A0120006C60", //   0x606C:00, 32 bit
    "601#2F011A0001000000", "601#2301180181020000",
    "601#2316100132007F00", // 0x1016:01 consumer heartbeat: producer 127 (0x7F), 50 ms
    "601#4016100100000000", //   read back
    "601#2B07600003000000", // 0x6007 abort connection option: 3 = quick stop
    "601#4007600000000000", //   read back
    "601#2B0014052D000000", // 0x1400:05 RPDO1 event timer: 45 ms deadline
    "601#4000140500000000", //   read back
    "601#4061600000000000", // read 0x6061 modes of operation display: must be 10
    "601#4076600000000000", // read 0x6076 motor rated torque: the per-mille scale
    "601#4072600000000000", // read 0x6072 max torque: the loop's largest torque must fit
};

const Lines kSdoNode2 = {
    "602#4000100000000000", "602#2F6060000A000000", "602#2FC2600101000000", "602#2FC26002FD000000",
    "602#40C2600100000000", "602#40C2600200000000", "602#23061000E8030000", "602#4006100000000000",
    "602#2B17100032000000", "602#2300140102020080", "602#2F00140201000000", "602#2F00160000000000",
    "602#2300160110004060", "602#2300160210007160", "602#2F00160002000000", "602#2300140102020000",
    "602#2300180182010080", "602#2F00180201000000", "602#2F001A0000000000", "602#23001A0110004160",
    "602#23001A0220006460", "602#2F001A0002000000", "602#2300180182010000", "602#2301180182020080",
    "602#2F01180201000000", "602#2F011A0000000000", "602#23011A0120006C60", "602#2F011A0001000000",
    "602#2301180182020000", "602#2316100132007F00", "602#4016100100000000", "602#2B07600003000000",
    "602#4007600000000000", "602#2B0014052D000000", "602#4000140500000000", "602#4061600000000000",
    "602#4076600000000000", "602#4072600000000000",
};

constexpr int64_t kMs = 1000000;

struct Rig {
    wmr_params p{};
    FakeBus bus;
    wmr_cia402_master m{};
    wmr_hal_feedback fb{};
    char err[256] = {0};

    Rig() { wmr_config_defaults(&p); }

    int init() { return wmr_cia402_master_init(&m, &p, FakeBus::send_cb, &bus, err, sizeof err); }

    void boot()
    {
        ASSERT_EQ(init(), 0) << err;
        ASSERT_EQ(wmr_cia402_master_boot(&m, bus.now_ns), 0);
        bus.pump(&m);
    }

    // One control period of 1 ms: time passes, queued frames, SYNC, TPDOs,
    // collect, command.
    void cycle(const wmr_hal_command *cmd = nullptr)
    {
        bus.advance_to(bus.now_ns + kMs);
        bus.pump(&m);
        ASSERT_EQ(wmr_cia402_master_sync(&m, bus.now_ns), 0);
        bus.pump(&m);
        wmr_cia402_master_collect(&m, bus.now_ns, &fb);
        (void)wmr_cia402_master_command(&m, cmd, bus.now_ns);
    }

    void enable()
    {
        boot();
        for (int i = 0; i < 10 && m.phase == WMR_MASTER_ENABLING; ++i) {
            cycle();
        }
        ASSERT_EQ(m.phase, WMR_MASTER_OPERATIONAL) << m.error_text;
    }
};

Lines interleave(const Lines &a, const Lines &b)
{
    Lines out;
    for (size_t i = 0; i < a.size(); ++i) {
        out.push_back(a[i]);
        out.push_back(b[i]);
    }
    return out;
}

} // namespace

TEST(Cia402Master, BootSendsTheExactSequence)
{
    Rig r;
    r.boot();
    Lines expect = {"000#8201", "000#8202"};
    for (const auto &s : interleave(kSdoNode1, kSdoNode2)) {
        expect.push_back(s);
    }
    expect.push_back("000#0101");
    expect.push_back("000#0102");
    EXPECT_EQ(r.bus.tx_text(), expect);
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.m.drive[0].rated_torque_mnm, 10000u);
    EXPECT_EQ(r.m.drive[1].rated_torque_mnm, 10000u);
}

TEST(Cia402Master, ProfileTorqueModeIsWritten)
{
    Rig r;
    r.p.drive.mode = WMR_DRIVE_MODE_PROFILE_TORQUE;
    r.boot();
    const Lines tx = r.bus.tx_text();
    ASSERT_GT(tx.size(), 6u);
    EXPECT_EQ(tx[4], "601#2F60600004000000");
    EXPECT_EQ(tx[5], "602#2F60600004000000");
}

TEST(Cia402Master, EnableWalksThePowerStateMachine)
{
    Rig r;
    r.boot();
    const size_t from = r.bus.master_tx.size();
    const wmr_master_phase phases[] = {WMR_MASTER_ENABLING, WMR_MASTER_ENABLING, WMR_MASTER_ENABLING};
    for (const auto ph : phases) {
        r.cycle();
        EXPECT_EQ(r.m.phase, ph);
    }
    wmr_hal_command cmd{{1.5, -2.25}, 0};
    r.cycle(&cmd);
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL);
    const Lines expect = {
        "080#", "201#06000000", "202#06000000", // Switch on disabled -> shutdown
        "080#", "201#07000000", "202#07000000", // Ready to switch on -> switch on
        "080#", "201#0F000000", "202#0F000000", // Switched on -> enable operation
        "080#", "201#0F009600", "202#0F001FFF", // Operation enabled: +150, -225 per mille
    };
    EXPECT_EQ(r.bus.tx_text(from), expect);
    EXPECT_EQ(r.fb.statusword[0], 0x1237); // bit 12: the drive follows the command value (CST)
    EXPECT_EQ(r.fb.fault_flags, 0u);
}

TEST(Cia402Master, CycleAppliesMotorSignAndClamps)
{
    Rig r;
    r.p.drive.motor_sign[1] = -1;
    r.enable();
    const size_t from = r.bus.master_tx.size();
    wmr_hal_command cmd{{1.0e6, -2.25}, 0};
    r.cycle(&cmd);
    // drive 1's position/velocity come back with motor_sign applied
    r.bus.drive[1].position = 1000;
    r.bus.drive[0].position = -7;
    r.cycle(&cmd);
    const Lines expect = {"080#", "201#0F00FF7F", "202#0F00E100", "080#", "201#0F00FF7F", "202#0F00E100"};
    EXPECT_EQ(r.bus.tx_text(from), expect);
    EXPECT_EQ(r.fb.fresh_mask, 3u);
    EXPECT_EQ(r.fb.velocity_valid, 1u);
    // the fake drive integrates velocity = 10 * per mille before sending
    EXPECT_EQ(r.fb.velocity_counts_s[0], 327670);
    EXPECT_EQ(r.fb.velocity_counts_s[1], -2250);
    EXPECT_EQ(r.fb.position_counts[0], -7 + 327);
    EXPECT_EQ(r.fb.position_counts[1], -(1000 + 2));
    EXPECT_EQ(r.fb.rx_time_ns, static_cast<uint64_t>(r.bus.now_ns));
}

TEST(Cia402Master, TorquePermilleRoundsAndClamps)
{
    EXPECT_EQ(wmr_cia402_torque_permille(0.01234, 10.0, 1), 1);
    EXPECT_EQ(wmr_cia402_torque_permille(-0.0155, 10.0, 1), -2); // half away from zero
    EXPECT_EQ(wmr_cia402_torque_permille(0.0155, 10.0, -1), -2);
    EXPECT_EQ(wmr_cia402_torque_permille(10.0, 10.0, 1), 1000);
    EXPECT_EQ(wmr_cia402_torque_permille(400.0, 10.0, 1), 32767);
    EXPECT_EQ(wmr_cia402_torque_permille(-400.0, 10.0, 1), -32768);
    EXPECT_EQ(wmr_cia402_torque_permille(NAN, 10.0, 1), 0);
    EXPECT_EQ(wmr_cia402_torque_permille(INFINITY, 10.0, 1), 0);
}

TEST(Cia402Master, EmcyAndFaultQuickStopTheOtherDrive)
{
    Rig r;
    r.enable();
    r.bus.raise_fault(1, 0x2310);
    const size_t from = r.bus.master_tx.size();
    wmr_hal_command cmd{{3.0, 3.0}, 0};
    r.cycle(&cmd);
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_EMCY | WMR_HAL_FAULT_DRIVE_FAULT);
    EXPECT_EQ(r.fb.fault_drive_mask, 0x2u);
    EXPECT_EQ(r.fb.emcy_code[1], 0x2310u);
    EXPECT_EQ(r.fb.emcy_code[0], 0u);
    EXPECT_EQ(r.fb.statusword[1], 0x0218u);
    r.cycle(&cmd);
    const Lines expect = {"080#", "201#02000000", "202#02000000", "080#", "201#02000000", "202#02000000"};
    EXPECT_EQ(r.bus.tx_text(from), expect);
    EXPECT_EQ(r.bus.drive[0].state_sw, 0x0217) << "the healthy drive is in Quick stop active";
    EXPECT_NE(std::string(r.m.error_text).find("node 2: EMCY 0x2310"), std::string::npos) << r.m.error_text;
}

TEST(Cia402Master, HeartbeatTimeoutWithinOneCycleOfTheLimit)
{
    Rig r;
    r.enable();
    r.bus.drive[0].mute_heartbeat = true; // last heartbeat consumed: NMT start at t = 0
    int64_t fault_at = -1;
    for (int i = 0; i < 300 && fault_at < 0; ++i) {
        r.cycle();
        if (r.fb.fault_flags != 0) {
            fault_at = r.bus.now_ns;
        }
    }
    ASSERT_GT(fault_at, 0);
    EXPECT_GT(fault_at, 150 * kMs);
    EXPECT_LE(fault_at, 151 * kMs);
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_HEARTBEAT);
    EXPECT_EQ(r.fb.fault_drive_mask, 0x1u);
    r.cycle();
    EXPECT_EQ(wmr_test::frame_text(r.bus.master_tx.back()), "202#02000000");
}

TEST(Cia402Master, HeartbeatsKeepTheConsumerQuiet)
{
    Rig r;
    r.enable();
    for (int i = 0; i < 500; ++i) {
        r.cycle();
    }
    EXPECT_EQ(r.fb.fault_flags, 0u) << r.m.error_text;
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL);
}

TEST(Cia402Master, TpdoTimeoutAfterConfiguredCycles)
{
    Rig r;
    r.enable();
    r.bus.drive[1].drop_tpdo_cycles = 2; // below the limit of 3
    r.cycle();
    EXPECT_EQ(r.fb.fresh_mask, 0x1u);
    r.cycle();
    r.cycle();
    EXPECT_EQ(r.fb.fresh_mask, 0x3u);
    EXPECT_EQ(r.fb.fault_flags, 0u);
    r.bus.drive[1].drop_tpdo_cycles = 3;
    r.cycle();
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, 0u);
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_TPDO_TIMEOUT);
    EXPECT_EQ(r.fb.fault_drive_mask, 0x2u);
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
}

TEST(Cia402Master, ShutdownSequence)
{
    Rig r;
    r.enable();
    const size_t from = r.bus.master_tx.size();
    wmr_cia402_master_request_stop(&r.m, r.bus.now_ns);
    for (int i = 0; i < 10 && r.m.phase == WMR_MASTER_STOPPING; ++i) {
        r.cycle();
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_STOPPED);
    const Lines expect = {
        "080#", "201#02000000", "202#02000000",                         // quick stop
        "080#", "201#00000000", "202#00000000",                         // Quick stop active -> disable voltage
        "080#", "201#00000000", "202#00000000", "000#8001", "000#8002", // Switch on disabled; pre-operational
    };
    EXPECT_EQ(r.bus.tx_text(from), expect);
    EXPECT_EQ(r.bus.drive[0].state_sw, 0x0240);
    EXPECT_FALSE(r.bus.drive[1].operational);
}

TEST(Cia402Master, LoopQuickStopLatches)
{
    Rig r;
    r.enable();
    wmr_hal_command cmd{{1.0, 1.0}, 1};
    r.cycle(&cmd);
    EXPECT_EQ(r.m.phase, WMR_MASTER_QUICK_STOP);
    cmd.quick_stop = 0;
    r.cycle(&cmd);
    EXPECT_EQ(r.m.phase, WMR_MASTER_QUICK_STOP);
    EXPECT_EQ(wmr_test::frame_text(r.bus.master_tx.back()), "202#02000000");
    EXPECT_EQ(r.fb.fault_flags, 0u) << "a requested quick stop is not a fault";
}

TEST(Cia402Master, NonFiniteTorqueSendsQuickStopAndFails)
{
    Rig r;
    r.enable();
    r.bus.advance_to(r.bus.now_ns + kMs);
    ASSERT_EQ(wmr_cia402_master_sync(&r.m, r.bus.now_ns), 0);
    r.bus.pump(&r.m);
    wmr_cia402_master_collect(&r.m, r.bus.now_ns, &r.fb);
    const size_t from = r.bus.master_tx.size();
    wmr_hal_command cmd{{1.0, NAN}, 0};
    EXPECT_EQ(wmr_cia402_master_command(&r.m, &cmd, r.bus.now_ns), -EINVAL);
    const Lines expect = {"201#02000000", "202#02000000"};
    EXPECT_EQ(r.bus.tx_text(from), expect);
    EXPECT_NE(std::string(r.m.error_text).find("torque_nm[1]"), std::string::npos) << r.m.error_text;
}

TEST(Cia402Master, FaultResetWhileEnabling)
{
    Rig r;
    r.boot();
    r.bus.drive[0].state_sw = 0x0218; // Fault left over from before
    const size_t from = r.bus.master_tx.size();
    for (int i = 0; i < 10 && r.m.phase == WMR_MASTER_ENABLING; ++i) {
        r.cycle();
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL) << r.m.error_text;
    const Lines tx = r.bus.tx_text(from);
    ASSERT_GE(tx.size(), 6u);
    EXPECT_EQ(tx[1], "201#80000000"); // fault reset (rising edge of bit 7)
    EXPECT_EQ(tx[2], "202#06000000");
    EXPECT_EQ(tx[4], "201#06000000"); // Switch on disabled -> shutdown
}

TEST(Cia402Master, StuckFaultFailsEnableAfterResets)
{
    Rig r;
    r.boot();
    r.bus.drive[0].state_sw = 0x0218;
    r.bus.drive[0].apply_controlword(0); // no-op
    // make the drive ignore resets: put it back into Fault each cycle
    for (int i = 0; i < 20 && r.m.phase == WMR_MASTER_ENABLING; ++i) {
        r.bus.drive[0].state_sw = 0x0218;
        r.bus.drive[0].cw_pending = false;
        r.cycle();
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
    EXPECT_TRUE(r.fb.fault_flags & WMR_HAL_FAULT_DRIVE_FAULT);
    EXPECT_NE(std::string(r.m.error_text).find("fault resets"), std::string::npos) << r.m.error_text;
}

TEST(Cia402Master, SdoAbortFailsBootNamingTheObject)
{
    Rig r;
    r.bus.drive[1].abort_index = 0x6060;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 0), -EIO);
    EXPECT_STREQ(r.m.error_text, "node 2: SDO abort 0x06020000 on write of 0x6060:00");
}

// ---- the drive description (docs/can.md, "Drive description") ----

TEST(Cia402Master, RatedTorqueReadFromEachDriveScalesItsTarget)
{
    Rig r;
    r.bus.drive[0].rated_mnm = 12000; // 12 N m: 0.5 N m is 41.67 per mille
    r.enable();
    EXPECT_EQ(r.m.drive[0].rated_torque_mnm, 12000u);
    EXPECT_EQ(r.m.drive[1].rated_torque_mnm, 10000u);
    wmr_hal_command cmd{};
    cmd.torque_nm[0] = 0.5;
    cmd.torque_nm[1] = -0.5;
    r.cycle(&cmd);
    EXPECT_EQ(r.bus.drive[0].torque_permille, 42);
    EXPECT_EQ(r.bus.drive[1].torque_permille, -50);
}

TEST(Cia402Master, RatedTorqueOutsideTheLoopsRangeFailsBoot)
{
    // [robot] tau_max_nm 30: 0 mN m has no scale; 900 mN m makes 30 N m 33333 per mille (beyond int16);
    // 400 N m makes it 75 per mille (a per mille step of 0.4 N m, 1.3 % of the range)
    const struct {
        uint32_t mnm;
        const char *text;
    } cases[] = {
        {0, "node 2: 0x6076 motor rated torque is 0 mN m: the loop's largest torque 30 N m would be inf per mille of "
            "it, must be 100..32767 (int16 target 0x6071, 1 % resolution)"},
        {900, "node 2: 0x6076 motor rated torque is 900 mN m: the loop's largest torque 30 N m would be 33333 per "
              "mille of it, must be 100..32767 (int16 target 0x6071, 1 % resolution)"},
        {400000, "node 2: 0x6076 motor rated torque is 400000 mN m: the loop's largest torque 30 N m would be 75 "
                 "per mille of it, must be 100..32767 (int16 target 0x6071, 1 % resolution)"},
    };
    for (const auto &c : cases) {
        Rig r;
        r.bus.drive[1].rated_mnm = c.mnm;
        r.boot();
        EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED) << c.mnm;
        EXPECT_STREQ(r.m.error_text, c.text);
    }
    Rig ok; // 917 mN m: 32715 per mille, fits
    ok.bus.drive[1].rated_mnm = 917;
    ok.bus.drive[1].max_torque_pm = 32767;
    ok.boot();
    EXPECT_EQ(ok.m.phase, WMR_MASTER_ENABLING) << ok.m.error_text;
}

TEST(Cia402Master, MaxTorqueBelowTheLoopsFailsBoot)
{
    Rig r;
    r.bus.drive[0].max_torque_pm = 2999; // 29.99 N m of 10 N m rated, the loop needs 30
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text, "node 1: 0x6072 max torque is 2999 per mille of 0x6076 10000 mN m, below the loop's "
                                 "largest torque 30 N m (3000 per mille): the drive would clip it");
}

TEST(Cia402Master, FixedMappingIsReadNotWritten)
{
    Rig r;
    r.p.drive.pdo_mapping[1] = WMR_PDO_MAPPING_FIXED;
    r.bus.drive[1].set_fixed_mapping(); // writes of 0x1600/0x1A00/0x1A01 abort (read only)
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    Lines node2;
    for (const auto &t : r.bus.tx_text()) {
        if (t.rfind("602#", 0) == 0) {
            node2.push_back(t);
        }
    }
    Lines expect(kSdoNode2.begin(), kSdoNode2.begin() + 11);
    for (const char *t :
         {"602#4000160000000000", "602#4000160100000000", "602#4000160200000000", "602#2300140102020000",
          "602#2300180182010080", "602#2F00180201000000", "602#40001A0000000000", "602#40001A0100000000",
          "602#40001A0200000000", "602#2300180182010000", "602#2301180182020080", "602#2F01180201000000",
          "602#40011A0000000000", "602#40011A0100000000", "602#2301180182020000"}) {
        expect.emplace_back(t);
    }
    expect.insert(expect.end(), kSdoNode2.end() - 9, kSdoNode2.end());
    EXPECT_EQ(node2, expect);
    r.enable();
}

TEST(Cia402Master, FixedMappingMismatchFailsBootNamingTheEntry)
{
    const struct {
        uint16_t index;
        uint8_t sub;
        uint32_t value;
        const char *text;
    } cases[] = {
        {0x1A00, 2, 0x60640010u,
         "node 1: fixed PDO mapping 0x1A00:02 is 0x60640010, the loop needs 0x60640020 (TPDO1 "
         "entry 2: position actual value 0x6064, 32 bit)"},
        {0x1600, 0, 3, "node 1: fixed PDO mapping 0x1600:00 is 0x00000003, the loop needs 0x00000002 (RPDO1 entries)"},
        {0x1A01, 1, 0x60690020u,
         "node 1: fixed PDO mapping 0x1A01:01 is 0x60690020, the loop needs 0x606C0020 (TPDO2 "
         "entry 1: velocity actual value 0x606C, 32 bit)"},
    };
    for (const auto &c : cases) {
        Rig r;
        r.p.drive.pdo_mapping[0] = WMR_PDO_MAPPING_FIXED;
        r.bus.drive[0].set_fixed_mapping();
        r.bus.drive[0].od[wmr_test::MiniDrive::key(c.index, c.sub)] = c.value;
        r.boot();
        EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
        EXPECT_EQ(r.m.error, -EINVAL);
        EXPECT_STREQ(r.m.error_text, c.text);
    }
    Rig dyn; // a dynamic mapping on a drive whose mapping is fixed: the first mapping write aborts
    dyn.bus.drive[0].set_fixed_mapping();
    dyn.boot();
    EXPECT_STREQ(dyn.m.error_text, "node 1: SDO abort 0x06010002 on write of 0x1600:00");
}

namespace {
void add_writes(wmr_params &p)
{
    p.drive.sdo_write[1][0] = wmr_sdo_write{0x6072, 0, 2, 3200};        // max torque 320 %, read back, then checked
    p.drive.sdo_write[1][3] = wmr_sdo_write{0x2000, 1, 4, 0xFFFFFFFEu}; // a vendor object (entries may skip)
    p.drive.sdo_write[1][7] = wmr_sdo_write{0x3000, 0x10, 1, 0x7F};
}
} // namespace

TEST(Cia402Master, ExtraSdoWritesAfterTheScriptEachReadBack)
{
    Rig r;
    add_writes(r.p);
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    Lines node2;
    for (const auto &t : r.bus.tx_text()) {
        if (t.rfind("602#", 0) == 0) {
            node2.push_back(t);
        }
    }
    Lines expect(kSdoNode2.begin(), kSdoNode2.end() - 3);
    expect.emplace_back("602#2B726000800C0000"); // 0x6072:00 = 3200, 2 bytes
    expect.emplace_back("602#4072600000000000"); //   read back
    expect.emplace_back("602#23002001FEFFFFFF"); // 0x2000:01 = 0xFFFFFFFE, 4 bytes
    expect.emplace_back("602#4000200100000000");
    expect.emplace_back("602#2F0030107F000000"); // 0x3000:10 = 0x7F, 1 byte
    expect.emplace_back("602#4000301000000000");
    expect.insert(expect.end(), kSdoNode2.end() - 3, kSdoNode2.end());
    EXPECT_EQ(node2, expect);
    EXPECT_EQ(r.bus.drive[1].max_torque_pm, 3200u);
    EXPECT_EQ(r.bus.drive[1].od[wmr_test::MiniDrive::key(0x2000, 1)], 0xFFFFFFFEu);
    EXPECT_EQ(r.m.drive[1].max_torque_permille, 3200u) << "0x6072 is read after the extra writes";
    EXPECT_EQ(r.m.drive[0].max_torque_permille, 3000u);
}

TEST(Cia402Master, ExtraSdoWriteReadBackDifferentFailsBoot)
{
    Rig r;
    add_writes(r.p);
    r.bus.drive[1].readback_wrong[wmr_test::MiniDrive::key(0x2000, 1)] = 0x0000FFFEu;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text,
                 "node 2: 0x2000:01 reads back 0x0000FFFE after writing 0xFFFFFFFE ([drive] sdo_write_left_4)");
    Rig narrow; // a 1-byte object whose reply carries more bytes: only the size's are compared
    add_writes(narrow.p);
    narrow.bus.drive[1].readback_wrong[wmr_test::MiniDrive::key(0x3000, 0x10)] = 0xAB7Fu;
    narrow.boot();
    EXPECT_EQ(narrow.m.phase, WMR_MASTER_ENABLING) << narrow.m.error_text;
}

TEST(Cia402Master, ExtraSdoWriteAbortedFailsBoot)
{
    Rig r;
    add_writes(r.p);
    r.bus.drive[1].abort_index = 0x2000;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(r.m.error, -EIO);
    EXPECT_STREQ(r.m.error_text,
                 "node 2: SDO abort 0x06020000 on write of 0x2000:01 = 0xFFFFFFFE, [drive] sdo_write_left_4");
}

TEST(Cia402Master, InitRejectsBadDescription)
{
    Rig r;
    r.p.drive.sdo_write[0][2] = wmr_sdo_write{0x2000, 0, 3, 1};
    EXPECT_EQ(r.init(), -EINVAL);
    EXPECT_STREQ(r.err, "cia402: [drive] sdo_write_right_3: size 3, must be 1, 2 or 4");
    Rig r2;
    r2.p.drive.sdo_write[1][0] = wmr_sdo_write{0x1A00, 1, 4, 0x60410010u};
    EXPECT_EQ(r2.init(), -EINVAL);
    EXPECT_STREQ(r2.err, "cia402: [drive] sdo_write_left_1: 0x1A00 is PDO communication / mapping (0x1400..0x1BFF, "
                         "set by the boot script)");
    Rig r3;
    r3.p.drive.drive_counts_per_rev[1] = 3;
    EXPECT_EQ(r3.init(), -EINVAL);
    EXPECT_STREQ(r3.err, "cia402: [drive] encoder_counts_per_rev_left is 3, must be 0 or 4..2^24");
    Rig r4;
    r4.p.drive.pdo_mapping[0] = 2;
    EXPECT_EQ(r4.init(), -EINVAL);
    EXPECT_STREQ(r4.err, "cia402: [drive] pdo_mapping_right is 2, must be dynamic (0) or fixed (1)");
}

TEST(Cia402Master, DriveIncrementsAndPolarityConvertedToTheLoopsCounts)
{
    Rig r;
    r.p.drive.drive_counts_per_rev[0] = 4096; // the loop counts 16384 per revolution: x 4
    r.p.drive.motor_sign[0] = -1;
    r.p.drive.drive_counts_per_rev[1] = 0; // as the loop: unchanged
    r.enable();
    r.bus.drive[0].position = 1000;
    r.bus.drive[1].position = 1000;
    wmr_hal_command cmd{};
    cmd.torque_nm[0] = -0.5; // sign -1: +50 per mille, the fake drive's velocity 500 counts/s
    cmd.torque_nm[1] = 0.5;
    r.cycle(&cmd);
    r.cycle(&cmd);
    EXPECT_EQ(r.fb.position_counts[0], -4000);
    EXPECT_EQ(r.fb.position_counts[1], 1000);
    EXPECT_EQ(r.fb.velocity_counts_s[0], -2000);
    EXPECT_EQ(r.fb.velocity_counts_s[1], 500);
    // across the drive's int32 wrap: 0x7FFFFFF0 -> 0x80000010 is +32 increments, +128 loop counts
    r.bus.drive[0].position = 0x7FFFFFF0;
    r.cycle(&cmd);
    const uint32_t before = static_cast<uint32_t>(r.fb.position_counts[0]);
    r.bus.drive[0].position = INT32_MIN + 0x10;
    r.cycle(&cmd);
    EXPECT_EQ(before - static_cast<uint32_t>(r.fb.position_counts[0]), 128u) << "sign -1: the loop's count falls";
}

TEST(Cia402Master, NotA402DriveFailsBoot)
{
    Rig r;
    r.bus.drive[0].device_type = 0x00000191u;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(r.m.error, -ENODEV);
}

TEST(Cia402Master, MissingBootupTimesOut)
{
    Rig r;
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    // deliver only node 2's boot-up: drop node 1's
    r.bus.to_master.pop_front();
    r.bus.pump(&r.m);
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 2000 * kMs), 0);
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 2001 * kMs), -ETIMEDOUT);
    EXPECT_STREQ(r.m.error_text, "node 1: no boot-up (id 0x701) within 2000 ms of NMT reset communication");
}

TEST(Cia402Master, MissingSdoReplyIsRetriedThenFails)
{
    Rig r;
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    const wmr_can_frame b1 = r.bus.to_master[0];
    r.bus.to_master.clear();
    wmr_cia402_master_on_frame(&r.m, &b1, 0, 0); // node 1 boots, its SDO replies are lost
    r.bus.to_master.clear();
    const size_t sent = r.bus.master_tx.size();
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 500 * kMs), 0);
    EXPECT_EQ(r.bus.master_tx.size(), sent) << "no retry before the timeout";
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 501 * kMs), 0);
    r.bus.to_master.clear();
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 1002 * kMs), 0);
    r.bus.to_master.clear();
    const Lines expect = {"601#4000100000000000", "601#4000100000000000"};
    EXPECT_EQ(r.bus.tx_text(sent), expect) << "the same request, sent again";
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 1502 * kMs), 0);
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 1503 * kMs), -ETIMEDOUT);
    EXPECT_STREQ(r.m.error_text, "node 1: no SDO reply (id 0x581) to 0x1000:00 within 500 ms, 3 tries");
}

TEST(Cia402Master, LateReplyToARetriedRequestIsIgnored)
{
    Rig r;
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    const wmr_can_frame b1 = r.bus.to_master[0];
    r.bus.to_master.clear();
    wmr_cia402_master_on_frame(&r.m, &b1, 0, 0);
    const wmr_can_frame late = r.bus.to_master.back(); // reply to the first try, held back
    r.bus.to_master.clear();
    EXPECT_EQ(wmr_cia402_master_poll(&r.m, 501 * kMs), 0); // second try; its reply is queued
    ASSERT_EQ(r.bus.to_master.size(), 1u);
    const wmr_can_frame second = r.bus.to_master.front();
    r.bus.to_master.clear();
    wmr_cia402_master_on_frame(&r.m, &second, 502 * kMs, 0); // -> step 2 (0x6060), its reply queued
    const uint64_t unknown = r.m.unknown_frames;
    wmr_cia402_master_on_frame(&r.m, &late, 503 * kMs, 0); // the late reply to 0x1000
    EXPECT_EQ(r.m.phase, WMR_MASTER_BOOT) << r.m.error_text;
    EXPECT_EQ(r.m.unknown_frames, unknown + 1);
    r.bus.pump(&r.m);
    EXPECT_EQ(r.m.phase, WMR_MASTER_BOOT);
    EXPECT_TRUE(r.m.drive[0].configured);
    EXPECT_EQ(r.m.error, 0) << r.m.error_text;
}

TEST(Cia402Master, BusOffIsAFaultOfBothDrives)
{
    Rig r;
    r.enable();
    wmr_can_frame e{};
    e.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_BUSOFF;
    e.dlc = 8;
    r.bus.emit(e);
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_BUS_OFF);
    EXPECT_EQ(r.fb.fault_drive_mask, 0x3u);
    EXPECT_EQ(r.m.error_frames, 1u);
}

TEST(Cia402Master, UnknownAndMalformedFramesAreCountedNotUsed)
{
    Rig r;
    r.enable();
    const uint64_t before = r.m.unknown_frames;
    wmr_can_frame junk{};
    junk.id = 0x123;
    junk.dlc = 3;
    r.bus.emit(junk);
    wmr_can_frame short_tpdo{};
    short_tpdo.id = 0x181;
    short_tpdo.dlc = 5; // TPDO1 is 6 bytes
    r.bus.emit(short_tpdo);
    wmr_can_frame other_node{};
    other_node.id = 0x185;
    other_node.dlc = 6;
    r.bus.emit(other_node);
    r.cycle();
    EXPECT_EQ(r.m.unknown_frames, before + 3);
    EXPECT_EQ(r.fb.fault_flags, 0u);
    EXPECT_EQ(r.fb.fresh_mask, 3u);
}

TEST(Cia402Master, EnobufsIsCountedAndTheMasterCarriesOn)
{
    Rig r;
    r.enable();
    r.bus.enobufs_left = 1; // the next SYNC is dropped
    r.bus.advance_to(r.bus.now_ns + kMs);
    r.bus.pump(&r.m);
    EXPECT_EQ(wmr_cia402_master_sync(&r.m, r.bus.now_ns), -ENOBUFS);
    wmr_cia402_master_collect(&r.m, r.bus.now_ns, &r.fb);
    EXPECT_EQ(r.fb.fresh_mask, 0u);
    EXPECT_EQ(r.m.tx_failed, 1u);
    r.cycle();
    EXPECT_EQ(r.fb.fresh_mask, 3u);
    EXPECT_EQ(r.fb.fault_flags, 0u);
}

TEST(Cia402Master, InitRejectsBadDriveConfiguration)
{
    Rig r;
    r.p.drive.node_id[1] = r.p.drive.node_id[0];
    EXPECT_EQ(r.init(), -EINVAL);
    EXPECT_STREQ(r.err, "cia402: [drive] both wheels have node id 1");
    Rig r2;
    r2.p.drive.node_id[0] = 0;
    EXPECT_EQ(r2.init(), -EINVAL);
    Rig r3;
    r3.p.drive.motor_sign[1] = 0;
    EXPECT_EQ(r3.init(), -EINVAL);
    EXPECT_STREQ(r3.err, "cia402: [drive] motor_sign of wheel 1 is 0, must be +1 or -1");
    Rig r4;
    r4.p.robot.tau_max_nm = NAN;
    EXPECT_EQ(r4.init(), -EINVAL);
    EXPECT_STREQ(r4.err, "cia402: [robot] tau_max_nm nan, tau_min_nm -30: the loop's largest torque must be finite, "
                         "> 0 and <= 1e6 N m");
    Rig r5;
    r5.p.drive.mode = static_cast<wmr_drive_mode>(8);
    EXPECT_EQ(r5.init(), -EINVAL);
}

// ---- the master's heartbeat and the drives' watchdog on it (docs/can.md, "Master heartbeat") ----

TEST(Cia402Master, HeartbeatFromBootAtItsPeriod)
{
    Rig r;
    r.enable(); // boot at t = 0, enabled after 4 cycles
    for (int i = 0; i < 200; ++i) {
        r.cycle();
    }
    const auto &hb = r.bus.master_hb_ns;
    ASSERT_GE(hb.size(), 20u);
    EXPECT_EQ(hb[0], 0) << "the first heartbeat goes out with the boot";
    for (size_t i = 1; i < hb.size(); ++i) {
        EXPECT_EQ(hb[i] - hb[i - 1], 10 * kMs) << "heartbeat " << i;
    }
    EXPECT_EQ(r.bus.hb_bad, 0) << "id 0x77F (0x700 + 127), state 0x05 operational";
    EXPECT_EQ(r.m.heartbeats_sent, hb.size());
}

TEST(Cia402Master, HeartbeatDuringBootAndAfterAStall)
{
    Rig r;
    ASSERT_EQ(r.init(), 0);
    EXPECT_EQ(wmr_cia402_master_heartbeat(&r.m, 0), 0) << "nothing before boot";
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    // the drives do not answer: boot waits, poll() keeps the heartbeat going
    for (int64_t t = 1; t <= 40; ++t) {
        r.bus.now_ns = t * kMs;
        EXPECT_EQ(wmr_cia402_master_poll(&r.m, r.bus.now_ns), 0);
    }
    EXPECT_EQ(r.bus.master_hb_ns, (std::vector<int64_t>{0, 10 * kMs, 20 * kMs, 30 * kMs, 40 * kMs}));
    // a stall of 25 ms: one heartbeat at once (no burst), then the period from there
    r.bus.now_ns = 65 * kMs;
    EXPECT_EQ(wmr_cia402_master_heartbeat(&r.m, r.bus.now_ns), 1);
    EXPECT_EQ(wmr_cia402_master_heartbeat(&r.m, r.bus.now_ns), 0);
    EXPECT_EQ(wmr_cia402_master_heartbeat(&r.m, 74 * kMs), 0);
    EXPECT_EQ(wmr_cia402_master_heartbeat(&r.m, 75 * kMs), 1);
}

TEST(Cia402Master, WatchdogObjectsAreWrittenPerDrive)
{
    Rig r;
    r.p.drive.master_node_id = 0x70;
    r.p.drive.master_heartbeat_timeout_ms = 300;
    r.p.drive.abort_connection[1] = 1; // fault on node 2
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.bus.drive[0].consumer_1016, 0x0070012Cu);
    EXPECT_EQ(r.bus.drive[1].consumer_1016, 0x0070012Cu);
    EXPECT_EQ(r.bus.drive[0].abort_6007, 3u);
    EXPECT_EQ(r.bus.drive[1].abort_6007, 1u);
    EXPECT_STREQ(r.m.warning_text, "");
}

TEST(Cia402Master, ConsumerTimeReadBackMismatchFailsBoot)
{
    Rig r;
    r.bus.drive[1].readback_xor = 0x1;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(r.m.error, -EINVAL);
    EXPECT_STREQ(r.m.error_text,
                 "node 2: 0x1016:01 consumer heartbeat time reads back 0x007F0033 after writing 0x007F0032");
}

TEST(Cia402Master, AbortOptionReadBackMismatchFailsBoot)
{
    Rig r;
    r.p.drive.abort_connection[0] = 2;
    r.bus.drive[0].readback_6007 = 1; // a drive that keeps its own default (fault)
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text,
                 "node 1: 0x6007:00 abort connection option code reads back 0x00000001 after writing 0x00000002");
}

TEST(Cia402Master, SdoAbortOnTheConsumerTimeFailsBoot)
{
    Rig r;
    r.bus.drive[0].abort_index = 0x1016;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text, "node 1: SDO abort 0x06020000 on write of 0x1016:01");
}

TEST(Cia402Master, DriveWithoutWatchdogObjectsIsSkippedWithAWarning)
{
    Rig r;
    r.p.drive.watchdog_objects[0] = 0;
    r.bus.drive[0].abort_index = 0x1016; // would abort: the master must not ask
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    for (const auto &t : r.bus.tx_text()) {
        EXPECT_NE(t.rfind("601#2316", 0), 0u) << t;
        EXPECT_NE(t.rfind("601#2B07", 0), 0u) << t;
    }
    EXPECT_EQ(r.bus.drive[1].consumer_1016, 0x007F0032u);
    EXPECT_STREQ(r.m.warning_text,
                 "node 1 lacks 0x1016/0x6007 ([drive] watchdog_objects = 0): it keeps its last torque if the "
                 "controller dies");
}

TEST(Cia402Master, RpdoDeadlineWrittenAndReadBack)
{
    Rig r;
    r.p.drive.rpdo_timeout_ms = 300;
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.bus.drive[0].od[wmr_test::MiniDrive::key(0x1400, 5)], 300u);
    EXPECT_EQ(r.bus.drive[1].od[wmr_test::MiniDrive::key(0x1400, 5)], 300u);
}

TEST(Cia402Master, RpdoDeadlineReadBackMismatchFailsBoot)
{
    Rig r;
    r.bus.drive[1].readback_wrong[wmr_test::MiniDrive::key(0x1400, 5)] = 0; // a drive that ignores it
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text,
                 "node 2: 0x1400:05 RPDO1 event timer [ms] reads back 0x00000000 after writing 0x0000002D");
}

TEST(Cia402Master, DriveLackingTheRpdoDeadlineFailsBootUnlessDescribed)
{
    Rig r;
    r.bus.drive[0].abort_index = 0x1400;
    r.bus.drive[0].abort_subindex = 5;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(r.m.error_text, "node 1: SDO abort 0x06090011 on write of 0x1400:05");

    Rig described;
    described.p.drive.rpdo_deadline[0] = 0;
    described.bus.drive[0].abort_index = 0x1400;
    described.bus.drive[0].abort_subindex = 5;
    described.boot();
    ASSERT_EQ(described.m.phase, WMR_MASTER_ENABLING) << described.m.error_text;
    for (const auto &t : described.bus.tx_text()) {
        EXPECT_NE(t.rfind("601#2B001405", 0), 0u) << t;
        EXPECT_NE(t.rfind("601#40001405", 0), 0u) << t;
    }
    EXPECT_STREQ(described.m.warning_text,
                 "node 1 lacks the RPDO deadline 0x1400:05 ([drive] rpdo_deadline = 0): RPDOs that stop while the "
                 "heartbeat goes on leave it on its last torque");
}

TEST(Cia402Master, DriveLackingTheSyncPeriodIsSkippedWithAWarning)
{
    Rig r;
    r.p.drive.sync_watch[1] = 0;
    r.p.drive.watchdog_objects[1] = 0;
    r.bus.drive[1].abort_index = 0x1006; // would abort: the master must not ask
    r.boot();
    ASSERT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    for (const auto &t : r.bus.tx_text()) {
        EXPECT_NE(t.rfind("602#23061000", 0), 0u) << t;
    }
    EXPECT_EQ(r.bus.drive[0].cycle_us, 1000u);
    EXPECT_STREQ(r.m.warning_text,
                 "node 2 lacks 0x1016/0x6007 ([drive] watchdog_objects = 0): it keeps its last torque if the "
                 "controller dies; node 2 lacks 0x1006 ([drive] sync_watch = 0): a SYNC that stops while the "
                 "heartbeat goes on leaves it on its last torque");
}

// Without the watchdog objects the step before the 0x6061 read is TPDO2's
// 0x1801:01: a late reply to its retry is still recognised as such.
TEST(Cia402Master, LateReplyBeforeSkippedStepsIsIgnored)
{
    Rig r;
    r.p.drive.watchdog_objects[0] = 0;
    r.p.drive.rpdo_deadline[0] = 0;
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    wmr_can_frame late{};
    bool held = false;
    for (int i = 0; i < 1000 && !r.bus.to_master.empty(); ++i) {
        const wmr_can_frame f = r.bus.to_master.front();
        r.bus.to_master.pop_front();
        if (!held && f.id == 0x581u && r.m.drive[0].sdo_step == 28) {
            late = f; // the reply to 0x1801:01 = 0x281, held back
            held = true;
            EXPECT_EQ(wmr_cia402_master_poll(&r.m, 501 * kMs), 0); // second try
            continue;
        }
        wmr_cia402_master_on_frame(&r.m, &f, held ? 502 * kMs : 0, 0);
        if (held && r.m.drive[0].sdo_step == 51) {
            break; // node 1 now reads 0x6061 (0x1400:05 and the unused extra writes 35..50 skipped too)
        }
    }
    ASSERT_TRUE(held);
    ASSERT_EQ(r.m.drive[0].sdo_step, 51) << r.m.error_text;
    const uint64_t unknown = r.m.unknown_frames;
    wmr_cia402_master_on_frame(&r.m, &late, 503 * kMs, 0);
    EXPECT_EQ(r.m.unknown_frames, unknown + 1);
    r.bus.pump(&r.m);
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
}

TEST(Cia402Master, AbortOptionNoActionIsWarned)
{
    Rig r;
    r.p.drive.abort_connection[1] = 0;
    r.p.drive.watchdog_objects[0] = 0;
    ASSERT_EQ(r.init(), 0) << r.err;
    EXPECT_STREQ(r.m.warning_text,
                 "node 1 lacks 0x1016/0x6007 ([drive] watchdog_objects = 0): it keeps its last torque if the "
                 "controller dies; node 2 has 0x6007 = 0 (no action): it keeps its last torque if the controller dies");
    Rig r2;
    r2.p.drive.watchdog_objects[0] = 0;
    r2.p.drive.watchdog_objects[1] = 0;
    ASSERT_EQ(r2.init(), 0) << r2.err;
    const std::string w = r2.m.warning_text;
    EXPECT_NE(w.find("; node 2 lacks 0x1016/0x6007"), std::string::npos) << w;
    EXPECT_EQ(w.substr(w.size() - 15), "controller dies") << "not truncated: " << w;
}

// A controller stopped (SIGSTOP) or stalled between read() and write() for
// longer than the drives' consumer time resumes with a stale command: the
// drives have quick-stopped by 0x6007, and 0x0F would re-enable one whose
// 0x605A is 5..8 (transition 16). The master latches HEARTBEAT instead.
TEST(Cia402Master, CommandAfterTheConsumerTimeIsAQuickStop)
{
    Rig r;
    r.enable();
    wmr_hal_command cmd{{1.0, 1.0}, 0};
    r.cycle(&cmd);
    const int64_t last_hb = r.m.last_heartbeat_ns;
    // a stall shorter than the consumer time: the command goes out
    r.bus.now_ns = last_hb + 49 * kMs;
    size_t from = r.bus.master_tx.size();
    EXPECT_EQ(wmr_cia402_master_command(&r.m, &cmd, r.bus.now_ns), 0);
    EXPECT_EQ(r.bus.tx_text(from), (Lines{"201#0F006400", "202#0F006400"}));
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL);
    // one past it
    r.bus.now_ns = last_hb + 50 * kMs + 1;
    from = r.bus.master_tx.size();
    EXPECT_EQ(wmr_cia402_master_command(&r.m, &cmd, r.bus.now_ns), 0);
    EXPECT_EQ(r.bus.tx_text(from), (Lines{"201#02000000", "202#02000000"}));
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
    EXPECT_EQ(r.m.fault_flags, WMR_HAL_FAULT_HEARTBEAT);
    EXPECT_EQ(r.m.fault_drive_mask, 0x3u);
    EXPECT_STREQ(r.m.error_text, "master: command 50 ms after its last heartbeat 0x77F (drives' consumer time 50 ms): "
                                 "stalled or stopped");
}

// Stopped (SIGSTOP) between the two RPDO1s of one write(): after SIGCONT the
// rest of that write() sends node 2 the enable-operation command computed
// before the stop. The drives took it at the next SYNC (synchronous RPDO), so
// before that SYNC the master sends both a quick stop that replaces it.
TEST(Cia402Master, SyncAfterTheConsumerTimeIsPrecededByQuickStops)
{
    Rig r;
    r.enable();
    wmr_hal_command cmd{{1.0, 1.0}, 0};
    r.cycle(&cmd);
    const int64_t last_hb = r.m.last_heartbeat_ns;
    r.bus.now_ns = last_hb + 50 * kMs + 1;
    const size_t from = r.bus.master_tx.size();
    EXPECT_EQ(wmr_cia402_master_sync(&r.m, r.bus.now_ns), 0);
    const Lines sent = r.bus.tx_text(from);
    ASSERT_GE(sent.size(), 3u);
    EXPECT_EQ(Lines(sent.begin(), sent.begin() + 2), (Lines{"201#02000000", "202#02000000"}));
    EXPECT_EQ(sent.back(), "080#") << "the SYNC after the quick stops";
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
    EXPECT_EQ(r.m.fault_flags, WMR_HAL_FAULT_HEARTBEAT);
    EXPECT_STREQ(r.m.error_text, "master: SYNC 50 ms after its last heartbeat 0x77F (drives' consumer time 50 ms): "
                                 "stalled or stopped");
    // the next command is a quick stop too
    const size_t next = r.bus.master_tx.size();
    EXPECT_EQ(wmr_cia402_master_command(&r.m, &cmd, r.bus.now_ns), 0);
    EXPECT_EQ(r.bus.tx_text(next), (Lines{"201#02000000", "202#02000000"}));
}

TEST(Cia402Master, InitRejectsMasterIdOfADrive)
{
    Rig r;
    r.p.drive.master_node_id = 2;
    EXPECT_EQ(r.init(), -EINVAL);
    EXPECT_STREQ(r.err, "cia402: [drive] master_node_id 2 is also node_id_left (wheel 1): the master's heartbeat "
                        "0x702 would be that drive's");
    Rig r2;
    r2.p.drive.master_heartbeat_timeout_ms = r2.p.drive.master_heartbeat_ms;
    EXPECT_EQ(r2.init(), -EINVAL);
    Rig r3;
    r3.p.drive.abort_connection[0] = 4;
    EXPECT_EQ(r3.init(), -EINVAL);
    EXPECT_STREQ(r3.err, "cia402: [drive] 0x6007 abort_connection of wheel 0 is 4, must be 0..3");
}

// Writes the bus log of boot, enable, 20 cycles, a fault and the stop as a
// candump -l file; tests/hal/decode_candump_log.py decodes it with the DBC.
TEST(Cia402Master, WritesCandumpLogOfAFullRun)
{
    Rig r;
    r.enable();
    wmr_hal_command cmd{{0.5, -0.5}, 0};
    for (int i = 0; i < 20; ++i) {
        r.cycle(&cmd);
    }
    r.bus.raise_fault(0, 0x7500);
    r.bus.raise_fault(1, 0x2310);
    r.cycle(&cmd);
    wmr_cia402_master_request_stop(&r.m, r.bus.now_ns);
    for (int i = 0; i < 10 && r.m.phase == WMR_MASTER_STOPPING; ++i) {
        r.cycle();
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_STOPPED);
    const char *out = std::getenv("WMR_CANDUMP_LOG");
    /* CTest sets the path (the DBC decoding test reads it); run by hand, the
     * log goes to the temporary directory, never into the source tree */
    const char *tmp = std::getenv("TMPDIR");
    const std::string path =
        out != nullptr ? out : std::string(tmp != nullptr ? tmp : "/tmp") + "/fake_bus_candump.log";
    std::ofstream f(path);
    for (const auto &l : r.bus.log) {
        f << l << "\n";
    }
    f.close();
    EXPECT_TRUE(f.good());
    EXPECT_GT(r.bus.log.size(), 150u);
}

// The boot of node 1 with a fixed mapping and docs/can.md's example extra
// writes, logged for tests/hal/test_boot_table.py --fixed --extra (CTest).
TEST(Cia402Master, WritesTheFixedMappingExtraWritesLog)
{
    Rig r;
    r.p.drive.pdo_mapping[0] = WMR_PDO_MAPPING_FIXED;
    r.p.drive.sdo_write[0][0] = wmr_sdo_write{0x6072, 0, 2, 3200};
    r.p.drive.sdo_write[0][1] = wmr_sdo_write{0x605A, 0, 2, 2};
    r.bus.drive[0].set_fixed_mapping();
    r.enable();
    const char *out = std::getenv("WMR_CANDUMP_LOG_FIXED_EXTRA");
    const char *tmp = std::getenv("TMPDIR");
    const std::string path =
        out != nullptr ? out : std::string(tmp != nullptr ? tmp : "/tmp") + "/fake_bus_fixed_extra.log";
    std::ofstream f(path);
    for (const auto &l : r.bus.log) {
        f << l << "\n";
    }
    f.close();
    EXPECT_TRUE(f.good());
}

// ---- the master checks that the drive does what it was told (docs/can.md, "The drive does what it was told") ----

namespace {

std::string text_of(const wmr_cia402_master &m)
{
    return m.error_text;
}

bool sent(const FakeBus &bus, const std::string &line)
{
    for (const auto &t : bus.tx_text()) {
        if (t == line) {
            return true;
        }
    }
    return false;
}

size_t count_sent(const FakeBus &bus, const std::string &line)
{
    size_t n = 0;
    for (const auto &t : bus.tx_text()) {
        n += t == line ? 1u : 0u;
    }
    return n;
}

wmr_can_frame emcy_frame(uint8_t node, uint16_t code, uint8_t reg)
{
    wmr_emcy e{};
    e.node_id = node;
    e.error_code = code;
    e.error_register = reg;
    wmr_can_frame f;
    wmr_emcy_encode(&f, &e);
    return f;
}

} // namespace

TEST(Cia402Master, ModeDisplayMismatchFailsBootNamingNodeValueAndMode)
{
    Rig r;
    r.bus.drive[1].mode_display = 0; // the drive took 0x6060 but runs in no mode
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(r.m.error, -EINVAL);
    EXPECT_EQ(text_of(r.m), "node 2: 0x6061 modes of operation display is 0 after writing 0x6060 = 10 (cst)");
    EXPECT_FALSE(sent(r.bus, "000#0101")) << "no NMT start after a failed boot";
    EXPECT_FALSE(sent(r.bus, "000#0102"));
}

TEST(Cia402Master, ModeDisplayNegativeValueIsReadAsSigned)
{
    Rig r;
    r.p.drive.mode = WMR_DRIVE_MODE_PROFILE_TORQUE;
    r.bus.drive[0].mode_display = -2; // a manufacturer-specific mode
    r.boot();
    EXPECT_EQ(text_of(r.m), "node 1: 0x6061 modes of operation display is -2 after writing 0x6060 = 4 (pt)");
}

TEST(Cia402Master, InterpolationPeriodAndCyclePeriodFollowTheRate)
{
    struct Case {
        double rate_hz;
        uint32_t period_us;
        unsigned value;
        int index;
    };
    const Case cases[] = {
        {1000.0, 1000u, 1u, -3}, {250.0, 4000u, 4u, -3},  {10.0, 100000u, 100u, -3}, {2000.0, 500u, 5u, -4},
        {20000.0, 50u, 5u, -5},  {300.0, 3333u, 33u, -4}, // 3333 us: the nearest at the finest unit that fits
    };
    for (const auto &c : cases) {
        Rig r;
        r.p.loop.rate_hz = c.rate_hz;
        ASSERT_EQ(r.init(), 0) << r.err;
        EXPECT_EQ(r.m.period_us, c.period_us) << c.rate_hz;
        EXPECT_EQ(r.m.ip_period_value, c.value) << c.rate_hz;
        EXPECT_EQ(r.m.ip_period_index, c.index) << c.rate_hz;
    }
    Rig r;
    r.p.loop.rate_hz = 250.0;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_TRUE(sent(r.bus, "601#2FC2600104000000"));
    EXPECT_TRUE(sent(r.bus, "601#2FC26002FD000000"));
    EXPECT_TRUE(sent(r.bus, "601#23061000A00F0000")); // 4000 us
    EXPECT_EQ(r.bus.drive[0].cycle_us, 4000u);
    EXPECT_EQ(r.bus.drive[1].ip_value, 4u);
}

TEST(Cia402Master, CyclePeriodReadBackMismatchFailsBoot)
{
    Rig r;
    r.bus.drive[0].readback_1006 = 0; // a drive that does not keep 0x1006
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(text_of(r.m),
              "node 1: 0x1006:00 communication cycle period [us] reads back 0x00000000 after writing 0x000003E8");
}

TEST(Cia402Master, ProfileTorqueWritesNoInterpolationPeriodAndHasNoBit12Check)
{
    Rig r;
    r.p.drive.mode = WMR_DRIVE_MODE_PROFILE_TORQUE;
    r.enable();
    for (const auto &t : r.bus.tx_text()) {
        EXPECT_EQ(t.find("C260"), std::string::npos) << t << ": 0x60C2 is for the cyclic synchronous modes";
    }
    EXPECT_TRUE(sent(r.bus, "601#23061000E8030000"));
    EXPECT_EQ(r.fb.statusword[0] & 0x1000u, 0u); // pt: bit 12 is reserved (the fake drive leaves it clear)
    for (int i = 0; i < 50; ++i) {
        r.cycle();
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL) << r.m.error_text;
    EXPECT_EQ(r.fb.fault_flags, 0u);
}

TEST(Cia402Master, Bit12ClearForNCyclesFaultsNMinus1DoesNot)
{
    Rig r;
    r.enable();
    ASSERT_EQ(r.m.follow_timeout_cycles, 10u);
    r.bus.drive[1].follows = false;
    for (int i = 0; i < 9; ++i) {
        r.cycle();
        ASSERT_EQ(r.fb.fault_flags, 0u) << "cycle " << i + 1;
    }
    r.bus.drive[1].follows = true; // 9 cycles, then it follows again: the count starts over
    r.cycle();
    r.bus.drive[1].follows = false;
    for (int i = 0; i < 9; ++i) {
        r.cycle();
        ASSERT_EQ(r.fb.fault_flags, 0u) << "cycle " << i + 1 << " after the restart";
    }
    const size_t from = r.bus.master_tx.size();
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_NOT_FOLLOWING);
    EXPECT_EQ(r.fb.fault_drive_mask, 2u);
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAULT);
    EXPECT_EQ(text_of(r.m),
              "node 2: statusword 0x0237: bit 12 clear (target torque ignored) 10 cycles in CST (limit 10)");
    // the same cycle's command quick-stops both drives with zero torque
    EXPECT_EQ(r.bus.tx_text(from), (Lines{"080#", "201#02000000", "202#02000000"}));
}

TEST(Cia402Master, FollowTimeoutIsConfigured)
{
    Rig r;
    r.p.drive.follow_timeout_cycles = 1;
    r.enable();
    r.bus.drive[0].follows = false;
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_NOT_FOLLOWING);
    Rig z;
    z.p.drive.follow_timeout_cycles = 0;
    EXPECT_EQ(z.init(), -EINVAL);
    EXPECT_STREQ(z.err, "cia402: [drive] follow_timeout_cycles is 0, must be >= 1");
}

TEST(Cia402Master, WarningEmcyDuringBootIsCountedAndTheBootGoesOn)
{
    const uint8_t regs[] = {0x00, 0x80}; // no error bit; manufacturer-specific bit 7 alone
    for (const uint8_t reg : regs) {
        Rig r;
        r.bus.drive[0].emcy_after_sdo = 4;
        r.bus.drive[0].after_sdo_emcy = {emcy_frame(1, 0xFF01, reg)};
        r.boot();
        EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
        EXPECT_EQ(r.m.emcy_warnings, 1u);
        char want[160];
        std::snprintf(want, sizeof want,
                      "node 1: EMCY 0xFF01 (error register 0x%02X) during boot: a warning, not a fault",
                      static_cast<unsigned>(reg));
        EXPECT_STREQ(r.m.emcy_warning_text, want);
        EXPECT_EQ(r.m.error_text[0], '\0');
    }
}

TEST(Cia402Master, ErrorEmcyDuringBootFailsUnlessItsCodeIsAllowed)
{
    Rig r;
    r.bus.drive[1].emcy_after_sdo = 4;
    r.bus.drive[1].after_sdo_emcy = {emcy_frame(2, 0x3220, 0x05)}; // undervoltage: generic + voltage
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(text_of(r.m), "node 2: EMCY 0x3220 (error register 0x05) during boot");
    EXPECT_EQ(r.m.emcy_warnings, 0u);

    Rig a;
    a.p.drive.boot_emcy_allow[1] = 0x3220; // the DC link still charging at power-up
    a.bus.drive[1].emcy_after_sdo = 4;
    a.bus.drive[1].after_sdo_emcy = {emcy_frame(2, 0x3220, 0x05)};
    a.boot();
    EXPECT_EQ(a.m.phase, WMR_MASTER_ENABLING) << a.m.error_text;
    EXPECT_EQ(a.m.emcy_warnings, 1u);
    EXPECT_STREQ(a.m.emcy_warning_text,
                 "node 2: EMCY 0x3220 (error register 0x05) during boot: a warning, not a fault");
}

TEST(Cia402Master, AfterEnableOnlyRegisterZeroIsAWarning)
{
    Rig r;
    r.enable();
    r.bus.emit(emcy_frame(1, 0xFF01, 0x00));
    r.bus.emit(emcy_frame(1, 0x0000, 0x00)); // error reset: neither a warning nor a fault
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, 0u);
    EXPECT_EQ(r.m.phase, WMR_MASTER_OPERATIONAL);
    EXPECT_EQ(r.m.emcy_warnings, 1u);
    EXPECT_STREQ(r.m.emcy_warning_text,
                 "node 1: EMCY 0xFF01 (error register 0x00) during operational: a warning, not a fault");
    EXPECT_EQ(r.fb.emcy_code[0], 0u);
    r.bus.emit(emcy_frame(2, 0xFF02, 0x80)); // bit 7 alone while driving: a fault
    r.cycle();
    EXPECT_EQ(r.fb.fault_flags, WMR_HAL_FAULT_EMCY);
    EXPECT_EQ(r.fb.emcy_code[1], 0xFF02u);
    EXPECT_EQ(text_of(r.m), "node 2: EMCY 0xFF02 (error register 0x80)");
}

TEST(Cia402Master, BootUpBeforeTheHeartbeatIsWrittenRestartsTheScript)
{
    Rig r;
    r.bus.drive[1].reboot_after_sdo = 4; // after 0x60C2:01 read back
    r.bus.drive[1].reboots_left = 1;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.m.drive[1].boot_restarts, 1u);
    EXPECT_EQ(r.m.drive[0].boot_restarts, 0u);
    EXPECT_EQ(count_sent(r.bus, "602#4000100000000000"), 2u) << "node 2's script from the start again";
    EXPECT_EQ(count_sent(r.bus, "601#4000100000000000"), 1u);
    EXPECT_EQ(r.bus.drive[1].mode, 10) << "the rebooted drive is configured again";
    EXPECT_EQ(r.bus.drive[1].hb_ms, 50u);
}

TEST(Cia402Master, BootUpAfterTheHeartbeatIsWrittenIsToldByReadingItBack)
{
    Rig r;
    r.bus.drive[0].reboot_after_sdo = 20; // in the RPDO1 mapping: 0x1017 was written, then lost by the reset
    r.bus.drive[0].reboots_left = 1;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.m.drive[0].boot_restarts, 1u);
    EXPECT_EQ(count_sent(r.bus, "601#4017100000000000"), 1u) << "0x1017 read back once";
    EXPECT_EQ(count_sent(r.bus, "601#4000100000000000"), 2u);
    EXPECT_EQ(r.bus.drive[0].consumer_1016, 0x007F0032u);
}

TEST(Cia402Master, ADriveThatKeepsRebootingFailsAfterTheBoundedRestarts)
{
    Rig r;
    r.bus.drive[0].reboot_after_sdo = 3;
    r.bus.drive[0].reboots_left = 100;
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(r.m.error, -ECONNRESET);
    EXPECT_EQ(r.m.drive[0].boot_restarts, 3u);
    EXPECT_EQ(text_of(r.m), "node 1: boot-up (0x701, 0x00) again during its SDO configuration at 0x60C2:01 after 3 "
                            "restarts (limit 3)");
    EXPECT_FALSE(sent(r.bus, "000#0101"));
}

// A node that reports 0x00 in its heartbeats until started (python-canopen's
// LocalNode): its heartbeats during the script are not boot-ups.
TEST(Cia402Master, ZeroHeartbeatsWhileRepliesComeAreNotBootUps)
{
    Rig r;
    r.bus.drive[0].bootup_until_started = true;
    r.bus.drive[1].bootup_until_started = true;
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    int heartbeats = 0;
    for (int i = 0; i < 2000 && r.m.phase == WMR_MASTER_BOOT; ++i) {
        if (r.bus.to_master.empty()) {
            break;
        }
        const wmr_can_frame f = r.bus.to_master.front();
        r.bus.to_master.pop_front();
        wmr_cia402_master_on_frame(&r.m, &f, r.bus.now_ns, 0);
        if (f.id == 0x581u || f.id == 0x582u) {
            r.bus.advance_to(r.bus.now_ns + 7 * kMs); // slow replies: 0x00 heartbeats (50 ms) come in between
        }
        heartbeats += (f.id == 0x701u || f.id == 0x702u) ? 1 : 0;
    }
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_GT(heartbeats, 4);
    EXPECT_EQ(r.m.drive[0].boot_restarts, 0u);
    EXPECT_EQ(r.m.drive[1].boot_restarts, 0u);
    EXPECT_GE(count_sent(r.bus, "601#4017100000000000"), 1u) << "each 0x00 after 0x1017 is checked by reading it";
}

// python canopen's LocalNode starts its heartbeat (0x00 until started) inside
// the write of 0x1017, before its reply: the master restarts the script once
// with 0x1017 taken as written, then tells its 0x00s by reading 0x1017 back.
TEST(Cia402Master, ZeroHeartbeatBeforeTheReplyTo0x1017RestartsOnceThenBoots)
{
    Rig r;
    for (auto &d : r.bus.drive) {
        d.bootup_until_started = true;
        d.heartbeat_before_ack = true;
    }
    r.boot();
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.m.drive[0].boot_restarts, 1u);
    EXPECT_EQ(r.m.drive[1].boot_restarts, 1u);
    EXPECT_EQ(count_sent(r.bus, "601#4000100000000000"), 2u) << "node 1's script twice, not three times";
    EXPECT_EQ(r.bus.drive[0].hb_ms, 50u);
    EXPECT_EQ(r.bus.drive[0].consumer_1016, 0x007F0032u);
}

// An extra write and its read-back are on the same object: a late reply to a
// retry of the write, arriving while the read-back is pending, is ignored,
// not taken for the read's (nor failed as a reply of the wrong kind).
TEST(Cia402Master, LateReplyToAnExtraWriteDuringItsReadBackIsIgnored)
{
    Rig r;
    add_writes(r.p);
    ASSERT_EQ(r.init(), 0);
    ASSERT_EQ(wmr_cia402_master_boot(&r.m, 0), 0);
    wmr_can_frame late{};
    bool held = false;
    for (int i = 0; i < 2000 && !r.bus.to_master.empty(); ++i) {
        const wmr_can_frame f = r.bus.to_master.front();
        r.bus.to_master.pop_front();
        if (!held && f.id == 0x582u && f.data[0] == 0x60 && f.data[1] == 0x72 && f.data[2] == 0x60) {
            late = f; // the acknowledgement of 0x6072:00 = 3200, held back
            held = true;
            EXPECT_EQ(wmr_cia402_master_poll(&r.m, 501 * kMs), 0); // the write's second try
            continue;
        }
        wmr_cia402_master_on_frame(&r.m, &f, held ? 502 * kMs : 0, 0);
        if (held && r.m.drive[1].sdo_step == 36) {
            break; // node 2 now reads 0x6072 back
        }
    }
    ASSERT_TRUE(held);
    ASSERT_EQ(r.m.drive[1].sdo_step, 36) << r.m.error_text;
    const uint64_t unknown = r.m.unknown_frames;
    wmr_cia402_master_on_frame(&r.m, &late, 503 * kMs, 0);
    EXPECT_EQ(r.m.unknown_frames, unknown + 1);
    EXPECT_NE(r.m.phase, WMR_MASTER_FAILED) << r.m.error_text;
    r.bus.pump(&r.m);
    EXPECT_EQ(r.m.phase, WMR_MASTER_ENABLING) << r.m.error_text;
    EXPECT_EQ(r.m.drive[1].max_torque_permille, 3200u);
}
