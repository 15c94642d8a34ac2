// The simulated CiA 402 drive (sim/cia402/drive.cpp) on its own (SDO server
// conformance, state machine, PDO mapping) and against the master of hal/
// (two independent readings of CiA 301/402), in-process, with the plant in
// lock-step: the same wiring as wmr-sim-drives, without a socket.
#include <gtest/gtest.h>

#include <cerrno>
#include <deque>
#include <string>
#include <vector>

#include "drive.hpp"
#include "wmr/plant.hpp"

extern "C" {
#include "wmr/canopen.h"
#include "wmr/cia402_master.h"
#include "wmr/config.h"
}

using wmr::sim::CanFrame;
using wmr::sim::Cia402Drive;
using wmr::sim::PowerState;

namespace {

CanFrame sdo_req(uint8_t node, uint8_t cs, uint16_t index, uint8_t sub, uint32_t v = 0)
{
    CanFrame f;
    f.id = 0x600u + node;
    f.dlc = 8;
    f.data = {cs,
              static_cast<uint8_t>(index & 0xFF),
              static_cast<uint8_t>(index >> 8),
              sub,
              static_cast<uint8_t>(v & 0xFF),
              static_cast<uint8_t>((v >> 8) & 0xFF),
              static_cast<uint8_t>((v >> 16) & 0xFF),
              static_cast<uint8_t>(v >> 24)};
    return f;
}

uint32_t reply_value(const CanFrame &f)
{
    return static_cast<uint32_t>(f.data[4]) | (static_cast<uint32_t>(f.data[5]) << 8) |
           (static_cast<uint32_t>(f.data[6]) << 16) | (static_cast<uint32_t>(f.data[7]) << 24);
}

struct One {
    Cia402Drive d{wmr::sim::DriveSettings{3, 10000, 16384, 7}};
    std::vector<CanFrame> out;
    One()
    {
        d.power_on(out);
        out.clear();
    }
    // the SDO reply to f (exactly one; an EMCY it causes stays in out)
    CanFrame ask(const CanFrame &f)
    {
        out.clear();
        d.on_frame(f, out);
        CanFrame r{};
        int replies = 0;
        for (const auto &x : out) {
            if (x.id == 0x583u) {
                r = x;
                ++replies;
            }
        }
        EXPECT_EQ(replies, 1);
        return r;
    }
    void enable()
    {
        for (uint32_t cw : {0x06u, 0x07u, 0x0Fu}) {
            EXPECT_EQ(write_abort(0x2B, 0x6040, 0, cw), 0u);
        }
        EXPECT_EQ(d.power(), PowerState::OperationEnabled);
    }
    // a heartbeat of the master (node 127) at time t
    void master_heartbeat(int64_t t_ns)
    {
        out.clear();
        EXPECT_FALSE(d.tick(t_ns, out));
        CanFrame hb;
        hb.id = 0x77Fu;
        hb.dlc = 1;
        hb.data[0] = 0x05;
        d.on_frame(hb, out);
    }
    uint32_t read(uint16_t index, uint8_t sub)
    {
        const CanFrame r = ask(sdo_req(3, 0x40, index, sub));
        EXPECT_EQ(r.id, 0x583u);
        return r.data[0] == 0x80 ? 0xDEADBEEFu : reply_value(r);
    }
    uint32_t write_abort(uint8_t cs, uint16_t index, uint8_t sub, uint32_t v)
    {
        const CanFrame r = ask(sdo_req(3, cs, index, sub, v));
        return r.data[0] == 0x80 ? reply_value(r) : (r.data[0] == 0x60 ? 0u : 0xFFFFFFFFu);
    }
};

} // namespace

TEST(SimDrive, BootupAndIdentityObjects)
{
    Cia402Drive d(wmr::sim::DriveSettings{3, 10000, 16384, 7});
    std::vector<CanFrame> out;
    d.power_on(out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].id, 0x703u);
    EXPECT_EQ(out[0].data[0], 0x00);
    One o;
    EXPECT_EQ(o.read(0x1000, 0), 0x00020192u);
    EXPECT_EQ(o.read(0x1018, 0), 4u);
    EXPECT_EQ(o.read(0x1018, 4), 7u);
    EXPECT_EQ(o.read(0x6076, 0), 10000u);
    EXPECT_EQ(o.read(0x6041, 0), 0x0250u);
    EXPECT_EQ(o.read(0x1A00, 1), 0x60410010u) << "predefined TPDO1 mapping after reset";
}

TEST(SimDrive, SdoAbortCodes)
{
    One o;
    EXPECT_EQ(o.write_abort(0x40, 0x2000, 0, 0), WMR_SDO_ABORT_NO_OBJECT);
    EXPECT_EQ(o.write_abort(0x40, 0x1018, 9, 0), WMR_SDO_ABORT_NO_SUBINDEX);
    EXPECT_EQ(o.write_abort(0x23, 0x1000, 0, 5), WMR_SDO_ABORT_READ_ONLY);
    EXPECT_EQ(o.write_abort(0x23, 0x6060, 0, 10), WMR_SDO_ABORT_LENGTH) << "4 bytes into an INTEGER8";
    EXPECT_EQ(o.write_abort(0x2F, 0x6060, 0, 3), WMR_SDO_ABORT_VALUE_RANGE) << "mode 3 unsupported";
    EXPECT_EQ(o.write_abort(0x2F, 0x6060, 0, 10), 0u);
    EXPECT_EQ(o.write_abort(0x2F, 0x1A00, 0, 0), WMR_SDO_ABORT_STATE) << "mapping of a valid TPDO";
    EXPECT_EQ(o.write_abort(0x23, 0x1800, 1, 0x80000183u), 0u);
    EXPECT_EQ(o.write_abort(0x2F, 0x1A00, 0, 0), 0u);
    EXPECT_EQ(o.write_abort(0x23, 0x1A00, 1, 0x60400010u), WMR_SDO_ABORT_CANNOT_MAP) << "0x6040 is not a TPDO object";
    EXPECT_EQ(o.write_abort(0x23, 0x1A00, 1, 0x60640010u), WMR_SDO_ABORT_CANNOT_MAP) << "wrong length";
    EXPECT_EQ(o.write_abort(0x21, 0x1017, 0, 4), WMR_SDO_ABORT_BAD_COMMAND) << "segmented download";
    EXPECT_EQ(o.write_abort(0x22, 0x1017, 0, 100), 0u) << "expedited, size not indicated";
    EXPECT_EQ(o.read(0x1017, 0), 100u);
    EXPECT_EQ(o.d.sdo_aborts(), 9u);
}

// 0x1008 (13 bytes) by segmented upload: the size in the initiate reply,
// then 7 + 6 bytes with the toggle bit echoed and c on the last; a wrong
// toggle aborts 0x05030000; 0x6502 names the torque modes.
TEST(SimDrive, DeviceNameBySegmentedUploadAndSupportedModes)
{
    One o;
    const CanFrame init = o.ask(sdo_req(3, 0x40, 0x1008, 0));
    EXPECT_EQ(init.data[0], 0x41) << "segmented, size indicated";
    ASSERT_EQ(reply_value(init), 13u);
    std::string name;
    uint8_t toggle = 0;
    for (int k = 0; k < 4; ++k) {
        const CanFrame seg =
            o.ask(sdo_req(3, static_cast<uint8_t>(0x60u | (static_cast<unsigned>(toggle) << 4u)), 0, 0));
        ASSERT_NE(seg.data[0], 0x80) << "segment " << k << " aborted";
        EXPECT_EQ((seg.data[0] >> 4) & 1u, toggle);
        const unsigned n = 7u - ((seg.data[0] >> 1) & 7u);
        name.append(reinterpret_cast<const char *>(&seg.data[1]), n);
        toggle ^= 1u;
        if (seg.data[0] & 1u) {
            break;
        }
    }
    EXPECT_EQ(name, "wmr-sim-drive");
    EXPECT_EQ(o.write_abort(0x60, 0, 0, 0), WMR_SDO_ABORT_BAD_COMMAND) << "a segment with no upload under way";
    (void)o.ask(sdo_req(3, 0x40, 0x1008, 0));
    EXPECT_EQ(o.write_abort(0x70, 0, 0, 0), 0x05030000u) << "first segment with toggle 1";
    EXPECT_EQ(o.write_abort(0x60, 0, 0, 0), WMR_SDO_ABORT_BAD_COMMAND) << "the abort ended the upload";
    EXPECT_EQ(o.read(0x6502, 0), 0x208u) << "tq (bit 3) and cst (bit 9)";
    EXPECT_EQ(o.write_abort(0x40, 0x1008, 1, 0), WMR_SDO_ABORT_NO_SUBINDEX);
}

// A third-party master that uses SDO only: 0x6040 = 6, 7, 15 walks the
// state machine, read back in 0x6041.
TEST(SimDrive, EnableBySdoControlword)
{
    One o;
    EXPECT_EQ(o.write_abort(0x2B, 0x6040, 0, 0x06), 0u);
    EXPECT_EQ(o.read(0x6041, 0) & 0x6Fu, 0x21u);
    EXPECT_EQ(o.write_abort(0x2B, 0x6040, 0, 0x07), 0u);
    EXPECT_EQ(o.read(0x6041, 0) & 0x6Fu, 0x23u);
    EXPECT_EQ(o.write_abort(0x2B, 0x6040, 0, 0x0F), 0u);
    EXPECT_EQ(o.read(0x6041, 0) & 0x6Fu, 0x27u);
    EXPECT_EQ(o.d.power(), PowerState::OperationEnabled);
    EXPECT_EQ(o.write_abort(0x2B, 0x6040, 0, 0x02), 0u);
    EXPECT_EQ(o.d.power(), PowerState::QuickStopActive);
    EXPECT_EQ(o.read(0x6041, 0) & 0x6Fu, 0x07u);
    o.d.inject_fault(0x2310, o.out);
    EXPECT_EQ(o.read(0x6041, 0) & 0x4Fu, 0x08u);
    EXPECT_EQ(o.read(0x603F, 0), 0x2310u);
    EXPECT_EQ(o.write_abort(0x2B, 0x6040, 0, 0x80), 0u);
    EXPECT_EQ(o.d.power(), PowerState::SwitchOnDisabled);
    ASSERT_EQ(o.out.size(), 2u) << "SDO reply, then EMCY 0x0000 (error reset, docs/can.md)";
    EXPECT_EQ(o.out[1].id, 0x083u);
    EXPECT_EQ(reply_value(o.out[1]), 0u);
    EXPECT_EQ(o.out[1].data[0] | o.out[1].data[1] | o.out[1].data[2], 0);
    EXPECT_EQ(o.read(0x1001, 0), 0u);
}

constexpr int64_t kMs = 1000000;

TEST(SimDrive, SyncEmcyAndWatchdogObjects)
{
    One o;
    EXPECT_EQ(o.read(0x1005, 0), 0x00000080u) << "COB-ID SYNC: consumer of 0x080";
    EXPECT_EQ(o.read(0x1014, 0), 0x00000083u) << "COB-ID EMCY: 0x080 + node";
    EXPECT_EQ(o.read(0x1016, 0), 1u);
    EXPECT_EQ(o.read(0x1016, 1), 0u) << "consumer off after reset";
    EXPECT_EQ(o.write_abort(0x23, 0x1016, 1, 0x007F0032u), 0u);
    EXPECT_EQ(o.read(0x1016, 1), 0x007F0032u);
    EXPECT_EQ(o.write_abort(0x2F, 0x1016, 0, 2), WMR_SDO_ABORT_READ_ONLY);
    EXPECT_EQ(o.write_abort(0x23, 0x1016, 1, 0x017F0032u), WMR_SDO_ABORT_VALUE_RANGE) << "reserved bits";
    EXPECT_EQ(o.write_abort(0x23, 0x1016, 2, 0), WMR_SDO_ABORT_NO_SUBINDEX);
    EXPECT_EQ(o.read(0x6007, 0), 2u) << "disable voltage until written";
    EXPECT_EQ(o.write_abort(0x2B, 0x6007, 0, 3), 0u);
    EXPECT_EQ(o.read(0x6007, 0), 3u);
    EXPECT_EQ(o.write_abort(0x2B, 0x6007, 0, 4), WMR_SDO_ABORT_VALUE_RANGE);
    EXPECT_EQ(o.write_abort(0x23, 0x1005, 0, 0x80), WMR_SDO_ABORT_READ_ONLY);
    // reset communication clears 0x1016, keeps 0x6007 (application area)
    CanFrame nmt;
    nmt.id = 0;
    nmt.dlc = 2;
    nmt.data[0] = 0x82;
    nmt.data[1] = 3;
    o.d.on_frame(nmt, o.out);
    EXPECT_EQ(o.read(0x1016, 1), 0u);
    EXPECT_EQ(o.read(0x6007, 0), 3u);
}

// 0x6007 = 3: no heartbeat of the master for longer than 0x1016:01 -> EMCY
// 0x8130 and quick stop; not a nanosecond before; once per silence.
TEST(SimDrive, HeartbeatLossQuickStopsAfterTheConsumerTimeNotBefore)
{
    One o;
    EXPECT_EQ(o.write_abort(0x23, 0x1016, 1, 0x007F0032u), 0u); // producer 127, 50 ms
    EXPECT_EQ(o.write_abort(0x2B, 0x6007, 0, 3), 0u);
    o.enable();
    o.out.clear();
    EXPECT_FALSE(o.d.tick(10 * kMs, o.out)) << "not armed before the first heartbeat";
    EXPECT_FALSE(o.d.tick(5000 * kMs, o.out));
    for (int64_t t = 5000; t <= 6000; t += 10) {
        o.master_heartbeat(t * kMs); // every 10 ms for 1 s: quiet
    }
    EXPECT_TRUE(o.out.empty());
    EXPECT_EQ(o.d.power(), PowerState::OperationEnabled);
    // the master dies after its heartbeat at 6000 ms
    EXPECT_FALSE(o.d.tick(6050 * kMs, o.out));
    EXPECT_EQ(o.d.power(), PowerState::OperationEnabled);
    EXPECT_EQ(o.d.consumer_deadline_ns(), 6050 * kMs);
    EXPECT_TRUE(o.d.tick(6050 * kMs + 1, o.out));
    EXPECT_EQ(o.d.power(), PowerState::QuickStopActive);
    EXPECT_EQ(o.d.statusword() & 0x6Fu, 0x07u) << "Quick stop active";
    ASSERT_EQ(o.out.size(), 1u);
    EXPECT_EQ(o.out[0].id, 0x083u);
    EXPECT_EQ(o.out[0].dlc, 8u);
    EXPECT_EQ(o.out[0].data[0], 0x30u);
    EXPECT_EQ(o.out[0].data[1], 0x81u) << "EMCY 0x8130 heartbeat error";
    EXPECT_EQ(o.out[0].data[2], 0x11u) << "error register: generic + communication";
    EXPECT_EQ(o.read(0x1001, 0), 0x11u);
    EXPECT_DOUBLE_EQ(o.d.torque_nm(), 0.0) << "standing still: the quick-stop velocity loop applies nothing";
    o.out.clear();
    EXPECT_FALSE(o.d.tick(9000 * kMs, o.out)) << "once per silence";
    EXPECT_TRUE(o.out.empty());
    // the master is back: communication error over, EMCY 0x0000; the drive stays stopped
    o.master_heartbeat(9001 * kMs);
    ASSERT_EQ(o.out.size(), 1u);
    EXPECT_EQ(o.out[0].id, 0x083u);
    EXPECT_EQ(o.out[0].data[0] | o.out[0].data[1] | o.out[0].data[2], 0);
    EXPECT_EQ(o.d.power(), PowerState::QuickStopActive);
    EXPECT_EQ(o.read(0x1001, 0), 0u);
}

TEST(SimDrive, HeartbeatLossReactsPerAbortConnectionOption)
{
    for (uint32_t option : {0u, 1u, 2u}) {
        One o;
        EXPECT_EQ(o.write_abort(0x23, 0x1016, 1, 0x007F0064u), 0u); // 100 ms
        EXPECT_EQ(o.write_abort(0x2B, 0x6007, 0, option), 0u);
        EXPECT_EQ(o.write_abort(0x2B, 0x6071, 0, 500), 0u); // half the rated torque
        o.enable();
        EXPECT_DOUBLE_EQ(o.d.torque_nm(), 5.0);
        o.master_heartbeat(0);
        o.out.clear();
        EXPECT_TRUE(o.d.tick(101 * kMs, o.out));
        ASSERT_EQ(o.out.size(), 1u) << "EMCY 0x8130 whatever the option";
        switch (option) {
        case 0: EXPECT_EQ(o.d.power(), PowerState::OperationEnabled) << "no action"; break;
        case 1:
            EXPECT_EQ(o.d.power(), PowerState::Fault);
            EXPECT_EQ(o.read(0x603F, 0), 0x8130u);
            EXPECT_DOUBLE_EQ(o.d.torque_nm(), 0.0);
            break;
        default:
            EXPECT_EQ(o.d.power(), PowerState::SwitchOnDisabled);
            EXPECT_DOUBLE_EQ(o.d.torque_nm(), 0.0);
            break;
        }
    }
}

namespace {

// The master of hal/ against two simulated drives and the plant, lock-step.
struct Sil {
    wmr_params p{};
    wmr::sim::Plant *plant = nullptr;
    std::vector<Cia402Drive> drives;
    std::deque<wmr_can_frame> to_master;
    std::vector<CanFrame> out;
    wmr_cia402_master m{};
    int64_t now_ns = 0;
    double dt_s = 0.001;
    bool drop_tpdo[2] = {false, false};
    uint64_t bus_frames = 0;

    static wmr_can_frame to_c(const CanFrame &f)
    {
        wmr_can_frame c{};
        c.id = f.id;
        c.dlc = f.dlc;
        for (int i = 0; i < 8; ++i) {
            c.data[i] = f.data[static_cast<size_t>(i)];
        }
        return c;
    }

    void flush()
    {
        for (const auto &f : out) {
            to_master.push_back(to_c(f));
            ++bus_frames;
        }
        out.clear();
    }

    static int send_cb(void *ctx, const wmr_can_frame *f) { return static_cast<Sil *>(ctx)->from_master(*f); }

    // the plant counts in encoder_counts_per_rev, drive i in drive_counts_per_rev[i] (0: the same), as wmr-sim-drives
    uint32_t drive_counts(unsigned i, int32_t plant_counts) const
    {
        const int64_t loop = p.drive.encoder_counts_per_rev;
        const int64_t own = p.drive.drive_counts_per_rev[i] != 0 ? p.drive.drive_counts_per_rev[i] : loop;
        return static_cast<uint32_t>(static_cast<uint64_t>(static_cast<int64_t>(plant_counts) * own / loop));
    }

    int from_master(const wmr_can_frame &c)
    {
        ++bus_frames;
        for (auto &d : drives) {
            (void)d.tick(now_ns, out);
        }
        CanFrame f;
        f.id = c.id;
        f.dlc = c.dlc;
        for (int i = 0; i < 8; ++i) {
            f.data[static_cast<size_t>(i)] = c.data[i];
        }
        if (f.id == 0x080u) {
            for (auto &d : drives) {
                d.sync_apply(out);
            }
            double tau[2];
            for (unsigned i = 0; i < 2; ++i) {
                tau[i] = p.drive.motor_sign[i] * drives[i].torque_nm();
            }
            plant->apply_torque(tau);
            plant->advance(dt_s);
            for (unsigned i = 0; i < 2; ++i) {
                const int32_t s = p.drive.motor_sign[i];
                const uint32_t pos = drive_counts(i, plant->encoder_counts(i));
                drives[i].set_feedback(s < 0 ? static_cast<int32_t>(0u - pos) : static_cast<int32_t>(pos),
                                       s * static_cast<int32_t>(drive_counts(i, plant->motor_velocity_counts_s(i))));
                if (!drop_tpdo[i]) {
                    drives[i].sync_transmit(out);
                }
            }
        } else {
            for (auto &d : drives) {
                d.on_frame(f, out);
            }
        }
        flush();
        return 0;
    }

    void pump()
    {
        while (!to_master.empty()) {
            const wmr_can_frame f = to_master.front();
            to_master.pop_front();
            wmr_cia402_master_on_frame(&m, &f, now_ns, static_cast<uint64_t>(now_ns));
        }
    }

    explicit Sil(int32_t left_sign = 1)
    {
        wmr_config_defaults(&p);
        p.drive.motor_sign[1] = left_sign;
        static wmr::sim::Plant *keep = nullptr;
        delete keep;
        keep = new wmr::sim::Plant(p);
        plant = keep;
        for (unsigned i = 0; i < 2; ++i) {
            drives.emplace_back(wmr::sim::DriveSettings{p.drive.node_id[i], 10000, p.drive.encoder_counts_per_rev, i});
        }
    }

    void boot()
    {
        char err[256];
        ASSERT_EQ(wmr_cia402_master_init(&m, &p, send_cb, this, err, sizeof err), 0) << err;
        ASSERT_EQ(wmr_cia402_master_boot(&m, 0), 0);
        pump();
        // heartbeats: the drives' producer time is now set; feed one per 50 ms in cycle()
    }

    wmr_hal_feedback cycle(double tau_r, double tau_l)
    {
        now_ns += 1000000;
        for (auto &d : drives) {
            (void)d.tick(now_ns, out);
        }
        if (now_ns % 50000000 == 0) {
            for (auto &d : drives) {
                out.push_back(d.heartbeat());
            }
            flush();
        }
        pump();
        wmr_hal_feedback fb{};
        EXPECT_EQ(wmr_cia402_master_sync(&m, now_ns), 0);
        pump();
        wmr_cia402_master_collect(&m, now_ns, &fb);
        wmr_hal_command cmd{{tau_r, tau_l}, 0};
        (void)wmr_cia402_master_command(&m, &cmd, now_ns);
        return fb;
    }
};

} // namespace

TEST(SimDrive, MasterBringsBothDrivesToOperationEnabledAndDrives)
{
    Sil s(-1);
    s.boot();
    ASSERT_EQ(s.m.phase, WMR_MASTER_ENABLING) << s.m.error_text;
    for (auto &d : s.drives) {
        EXPECT_EQ(d.sdo_aborts(), 0u);
        EXPECT_EQ(d.heartbeat_ms(), 50u);
    }
    int n = 0;
    while (s.m.phase == WMR_MASTER_ENABLING && n < 20) {
        (void)s.cycle(0.0, 0.0);
        ++n;
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL) << s.m.error_text;
    EXPECT_LE(n, 5);
    EXPECT_EQ(s.drives[0].power(), PowerState::OperationEnabled);
    EXPECT_EQ(s.drives[1].power(), PowerState::OperationEnabled);
    wmr_hal_feedback fb{};
    for (int i = 0; i < 1000; ++i) {
        fb = s.cycle(2.0, 2.0); // forward on both wheels
    }
    EXPECT_EQ(fb.fault_flags, 0u) << s.m.error_text;
    EXPECT_EQ(fb.fresh_mask, 3u);
    // both wheels forward in the wheel frame, even with the left motor mounted mirrored
    EXPECT_GT(fb.position_counts[0], 1000);
    EXPECT_GT(fb.position_counts[1], 1000);
    EXPECT_GT(fb.velocity_counts_s[0], 0);
    EXPECT_GT(s.plant->speed_m_s(), 0.05);
    EXPECT_NEAR(s.plant->applied_torque_nm(1), 2.0, 1e-9) << "motor_sign applied twice cancels";
    EXPECT_EQ(fb.position_counts[1], s.plant->encoder_counts(1));
}

TEST(SimDrive, InjectedFaultReachesTheMasterAndQuickStopsTheOther)
{
    Sil s;
    s.boot();
    for (int i = 0; i < 10; ++i) {
        (void)s.cycle(1.0, 1.0);
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL);
    s.drives[0].inject_fault(0x3210, s.out);
    s.flush();
    wmr_hal_feedback fb = s.cycle(1.0, 1.0);
    EXPECT_EQ(fb.fault_flags & (WMR_HAL_FAULT_EMCY | WMR_HAL_FAULT_DRIVE_FAULT),
              WMR_HAL_FAULT_EMCY | WMR_HAL_FAULT_DRIVE_FAULT);
    EXPECT_EQ(fb.fault_drive_mask, 0x1u);
    EXPECT_EQ(fb.emcy_code[0], 0x3210u);
    (void)s.cycle(1.0, 1.0);
    EXPECT_EQ(s.drives[1].power(), PowerState::QuickStopActive);
    EXPECT_EQ(s.drives[0].power(), PowerState::Fault);
}

TEST(SimDrive, MasterStopsTheDrives)
{
    Sil s;
    s.boot();
    for (int i = 0; i < 200; ++i) {
        (void)s.cycle(3.0, 3.0);
    }
    wmr_cia402_master_request_stop(&s.m, s.now_ns);
    for (int i = 0; i < 200 && s.m.phase == WMR_MASTER_STOPPING; ++i) {
        (void)s.cycle(0.0, 0.0);
    }
    EXPECT_EQ(s.m.phase, WMR_MASTER_STOPPED);
    EXPECT_EQ(s.drives[0].power(), PowerState::SwitchOnDisabled);
    EXPECT_EQ(s.drives[1].nmt(), wmr::sim::NmtState::PreOperational);
}

// The controller dies mid-run (SIGKILL: no frame at all from then on). With
// only the heartbeat consumer (drives described without 0x1006 and the RPDO
// deadline), both drives stop applying its torque once 0x1016:01 (50 ms) has
// passed since its last heartbeat, not before, and say so by EMCY 0x8130.
TEST(SimDrive, DeadMasterQuickStopsBothDrivesAfterTheConsumerTime)
{
    Sil s;
    for (unsigned i = 0; i < 2; ++i) {
        s.p.drive.sync_watch[i] = 0;
        s.p.drive.rpdo_deadline[i] = 0;
    }
    s.boot();
    ASSERT_EQ(s.m.phase, WMR_MASTER_ENABLING) << s.m.error_text;
    for (unsigned i = 0; i < 2; ++i) {
        EXPECT_EQ(s.drives[i].consumer_heartbeat(), 0x007F0032u);
        EXPECT_EQ(s.drives[i].abort_connection_option(), 3);
    }
    for (int i = 0; i < 300; ++i) {
        (void)s.cycle(2.0, 2.0);
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL) << s.m.error_text;
    EXPECT_GT(s.drives[0].torque_nm(), 1.9);
    const int64_t last_hb = s.now_ns - (s.now_ns % (10 * kMs)); // the master's 10 ms grid from boot at 0
    // killed: time passes, no frame from the master
    std::vector<CanFrame> emcy;
    int64_t reacted[2] = {-1, -1};
    for (int64_t t = s.now_ns + 1; t <= s.now_ns + 200 * kMs; t += kMs / 10) {
        for (unsigned i = 0; i < 2; ++i) {
            std::vector<CanFrame> out;
            if (s.drives[i].tick(t, out)) {
                reacted[i] = t;
                emcy.insert(emcy.end(), out.begin(), out.end());
            }
        }
    }
    for (unsigned i = 0; i < 2; ++i) {
        SCOPED_TRACE(i);
        EXPECT_GT(reacted[i], last_hb + 50 * kMs);
        EXPECT_LE(reacted[i], last_hb + 50 * kMs + kMs / 10);
        EXPECT_EQ(s.drives[i].power(), PowerState::QuickStopActive);
        EXPECT_LE(s.drives[i].torque_nm(), 0.0) << "no more driving torque: the quick stop brakes";
    }
    ASSERT_EQ(emcy.size(), 2u);
    EXPECT_EQ(emcy[0].id, 0x081u);
    EXPECT_EQ(emcy[1].id, 0x082u);
    for (const auto &e : emcy) {
        EXPECT_EQ(e.data[0] | (e.data[1] << 8), 0x8130);
        EXPECT_EQ(e.data[2] & 0x10u, 0x10u);
    }
}

// The same death with every watch the boot writes: the SYNC watch (1.5 x
// 0x1006 = 1.5 ms) notices first and stops the drive (EMCY 0x8100), then the
// RPDO deadline (0x1400:05, 45 ms: EMCY 0x8250), then the heartbeat consumer
// (50 ms: EMCY 0x8130), each once, each at its own window and not before.
TEST(SimDrive, DeadMasterIsNoticedByEachWatchAtItsWindow)
{
    Sil s;
    s.boot();
    for (int i = 0; i < 300; ++i) {
        (void)s.cycle(2.0, 2.0);
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL) << s.m.error_text;
    const int64_t last = s.now_ns; // the last SYNC and RPDO1
    const int64_t last_hb = s.now_ns - (s.now_ns % (10 * kMs));
    const int64_t expect_at[3] = {last_hb + 50 * kMs, last + 1500000, last + 45 * kMs}; // by Watch
    const uint16_t expect_code[3] = {0x8130, 0x8100, 0x8250};
    for (unsigned i = 0; i < 2; ++i) {
        SCOPED_TRACE(i);
        EXPECT_EQ(s.drives[i].window_ns(wmr::sim::Watch::Sync), 1500000);
        EXPECT_EQ(s.drives[i].rpdo_event_ms(), 45u);
        int64_t fired[3] = {-1, -1, -1};
        std::vector<uint16_t> codes;
        bool stopped_at_first = false;
        for (int64_t t = last + 1; t <= last + 200 * kMs; t += kMs / 10) {
            std::vector<CanFrame> out;
            const unsigned expired = s.drives[i].tick(t, out);
            for (unsigned w = 0; w < 3; ++w) {
                if (expired & (1u << w)) {
                    EXPECT_EQ(fired[w], -1) << "once per silence, watch " << w;
                    fired[w] = t;
                }
            }
            for (const auto &e : out) {
                codes.push_back(static_cast<uint16_t>(e.data[0] | (e.data[1] << 8)));
                EXPECT_EQ(e.data[2] & 0x11u, 0x11u) << "generic + communication";
            }
            if (expired & wmr::sim::watch_bit(wmr::sim::Watch::Sync)) {
                stopped_at_first = s.drives[i].power() == PowerState::QuickStopActive;
            }
        }
        for (unsigned w = 0; w < 3; ++w) {
            EXPECT_GT(fired[w], expect_at[w]) << "watch " << w;
            EXPECT_LE(fired[w], expect_at[w] + kMs / 10) << "watch " << w;
        }
        EXPECT_TRUE(stopped_at_first) << "the SYNC watch's 0x6007 reaction";
        EXPECT_EQ(codes, (std::vector<uint16_t>{expect_code[1], expect_code[2], expect_code[0]}));
    }
}

// SYNC and RPDO watches are CiA 301's: armed by the first frame, in NMT
// Operational only, re-armed by the next frame (EMCY 0x0000 when nothing else
// is wrong), and --sync-loss-ms's window replaces 1.5 x 0x1006.
TEST(SimDrive, SyncAndRpdoWatchesArmOnTheFirstFrameAndRearm)
{
    wmr::sim::DriveSettings ds;
    ds.sync_loss_ms = 300;
    Cia402Drive d(ds);
    std::vector<CanFrame> out;
    d.power_on(out);
    d.on_frame(sdo_req(1, 0x23, 0x1006, 0, 1000), out);
    d.on_frame(sdo_req(1, 0x2B, 0x1400, 5, 20), out);
    EXPECT_EQ(d.rpdo_event_ms(), 20u);
    EXPECT_EQ(d.window_ns(wmr::sim::Watch::Sync), 300 * kMs) << "--sync-loss-ms replaces 1.5 periods";
    CanFrame sync;
    sync.id = 0x080;
    d.tick(1 * kMs, out);
    d.sync_apply(out); // pre-operational: not armed
    EXPECT_EQ(d.next_deadline_ns(), INT64_MAX);
    CanFrame start;
    start.id = 0;
    start.dlc = 2;
    start.data[0] = 0x01;
    start.data[1] = 1;
    d.on_frame(start, out);
    out.clear();
    d.tick(10 * kMs, out);
    d.sync_apply(out);
    EXPECT_EQ(d.deadline_ns(wmr::sim::Watch::Sync), 310 * kMs);
    EXPECT_EQ(d.deadline_ns(wmr::sim::Watch::Rpdo), INT64_MAX) << "armed by the first RPDO";
    CanFrame rpdo;
    rpdo.id = 0x201;
    rpdo.dlc = 2;
    d.tick(11 * kMs, out);
    d.on_frame(rpdo, out);
    EXPECT_EQ(d.deadline_ns(wmr::sim::Watch::Rpdo), 31 * kMs);
    EXPECT_EQ(d.tick(31 * kMs, out), 0u) << "not before the window";
    EXPECT_EQ(d.tick(31 * kMs + 1, out), wmr::sim::watch_bit(wmr::sim::Watch::Rpdo));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].data[0] | (out[0].data[1] << 8), 0x8250);
    EXPECT_EQ(d.tick(200 * kMs, out), 0u) << "once per silence";
    out.clear();
    d.on_frame(rpdo, out); // heard again: the communication error is gone
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].id, 0x081u);
    EXPECT_EQ(out[0].data[0] | (out[0].data[1] << 8), 0x0000);
    out.clear();
    // the SYNC (last at 10 ms) and the RPDO heard again at 200 ms are both silent at 311 ms
    EXPECT_EQ(d.tick(311 * kMs, out),
              wmr::sim::watch_bit(wmr::sim::Watch::Sync) | wmr::sim::watch_bit(wmr::sim::Watch::Rpdo));
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].data[0] | (out[0].data[1] << 8), 0x8100);
    EXPECT_EQ(out[1].data[0] | (out[1].data[1] << 8), 0x8250);
    CanFrame preop = start;
    preop.data[0] = 0x80;
    d.on_frame(preop, out);
    d.sync_apply(out);
    EXPECT_EQ(d.deadline_ns(wmr::sim::Watch::Sync), INT64_MAX) << "disarmed outside Operational";
    EXPECT_EQ(d.deadline_ns(wmr::sim::Watch::Rpdo), INT64_MAX);
}

// ---- what the master checks the drive does (docs/can.md, "The drive does what it was told") ----

TEST(SimDrive, InterpolationAndCyclePeriodObjects)
{
    One o;
    EXPECT_EQ(o.read(0x60C2, 0), 2u);
    EXPECT_EQ(o.read(0x60C2, 1), 1u);
    EXPECT_EQ(o.read(0x60C2, 2), 0xFDu); // -3: ms
    EXPECT_EQ(o.write_abort(0x2F, 0x60C2, 1, 4), 0u);
    EXPECT_EQ(o.write_abort(0x2F, 0x60C2, 2, 0xFC), 0u); // -4
    EXPECT_EQ(o.read(0x60C2, 1), 4u);
    EXPECT_EQ(o.read(0x60C2, 2), 0xFCu);
    EXPECT_EQ(o.write_abort(0x2F, 0x60C2, 2, 64), 0x06090030u) << "CiA 402: index -128..63";
    EXPECT_EQ(o.write_abort(0x2F, 0x60C2, 0, 2), 0x06010002u) << "sub 0 is read-only";
    EXPECT_EQ(o.write_abort(0x2F, 0x60C2, 3, 2), 0x06090011u);
    EXPECT_EQ(o.read(0x1006, 0), 0u);
    EXPECT_EQ(o.write_abort(0x23, 0x1006, 0, 1000), 0u);
    EXPECT_EQ(o.read(0x1006, 0), 1000u);
    EXPECT_EQ(o.write_abort(0x2B, 0x1006, 0, 1000), 0x06070010u) << "u32: a 2-byte write is refused";
    // 0x1006 is a communication object: reset communication clears it
    CanFrame nmt;
    nmt.id = 0;
    nmt.dlc = 2;
    nmt.data[0] = 0x82;
    nmt.data[1] = 3;
    o.out.clear();
    o.d.on_frame(nmt, o.out);
    EXPECT_EQ(o.read(0x1006, 0), 0u);
    EXPECT_EQ(o.read(0x60C2, 1), 4u) << "0x60C2 is not (reset application is)";
}

TEST(SimDrive, ModeDisplayMirrorsTheModeAndBit12ShowsFollowing)
{
    One o;
    EXPECT_EQ(o.write_abort(0x2F, 0x6060, 0, 10), 0u);
    EXPECT_EQ(o.read(0x6061, 0), 10u);
    EXPECT_EQ(o.write_abort(0x2B, 0x6071, 0, 500), 0u);
    o.enable();
    EXPECT_EQ(o.d.statusword(), 0x1237u);
    EXPECT_GT(o.d.torque_nm(), 4.9);
    o.d.set_following(false);
    EXPECT_EQ(o.d.statusword(), 0x0237u) << "bit 12 clear: target torque ignored";
    EXPECT_EQ(o.d.torque_nm(), 0.0);
    EXPECT_EQ(o.write_abort(0x2F, 0x6060, 0, 4), 0u);
    EXPECT_EQ(o.read(0x6061, 0), 4u);
    EXPECT_EQ(o.d.statusword() & 0x1000u, 0u) << "pt: bit 12 is not the following bit";
}

namespace {

// The master against simulated drives with boot-time injections on drive `i`.
void boot_with(Sil &s, unsigned i, const wmr::sim::DriveSettings &inj)
{
    wmr::sim::DriveSettings ds = inj;
    ds.node_id = s.p.drive.node_id[i];
    ds.rated_torque_mnm = 10000;
    ds.encoder_counts_per_rev = s.p.drive.encoder_counts_per_rev;
    s.drives[i] = Cia402Drive(ds);
    s.boot();
}

} // namespace

TEST(SimDrive, RejectedModeFailsTheBootAndNoDriveIsEnabled)
{
    Sil s;
    wmr::sim::DriveSettings inj;
    inj.reject_mode = true;
    inj.mode_display = 0;
    boot_with(s, 0, inj);
    EXPECT_EQ(s.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(s.m.error_text, "node 1: 0x6061 modes of operation display is 0 after writing 0x6060 = 10 (cst)");
    EXPECT_EQ(s.drives[0].nmt(), wmr::sim::NmtState::PreOperational);
    EXPECT_EQ(s.drives[1].power(), PowerState::SwitchOnDisabled);
}

TEST(SimDrive, RebootDuringTheScriptRestartsItAndADriveThatKeepsRebootingFails)
{
    for (uint32_t k : {3u, 12u, 30u}) { // before and after 0x1017 is written, and in the watchdog steps
        Sil s;
        wmr::sim::DriveSettings inj;
        inj.reboot_after_sdo = k;
        inj.reboots = 1;
        boot_with(s, 1, inj);
        ASSERT_EQ(s.m.phase, WMR_MASTER_ENABLING) << "k=" << k << ": " << s.m.error_text;
        EXPECT_EQ(s.drives[1].reboots_done(), 1u);
        EXPECT_EQ(s.m.drive[1].boot_restarts, 1u);
        EXPECT_EQ(s.drives[1].heartbeat_ms(), 50u) << "configured again after its reset";
        EXPECT_EQ(s.drives[1].consumer_heartbeat(), 0x007F0032u);
        for (int n = 0; n < 10; ++n) {
            (void)s.cycle(1.0, 1.0);
        }
        EXPECT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL) << s.m.error_text;
        // the request in flight at the reset may be refused by the reset drive
        // (a mapping write to a valid PDO): the master has given it up, ignores it
        EXPECT_LE(s.drives[1].sdo_aborts(), 1u);
    }
    Sil s;
    wmr::sim::DriveSettings inj;
    inj.reboot_after_sdo = 5;
    inj.reboots = 4;
    boot_with(s, 0, inj);
    EXPECT_EQ(s.m.phase, WMR_MASTER_FAILED);
    EXPECT_EQ(s.m.error, -ECONNRESET);
    EXPECT_NE(std::string(s.m.error_text).find("node 1: boot-up (0x701, 0x00) again during its SDO configuration"),
              std::string::npos)
        << s.m.error_text;
}

TEST(SimDrive, WarningEmcyBeforeEnableLetsTheBootGoOnAnErrorEmcyDoesNot)
{
    Sil s;
    wmr::sim::DriveSettings inj;
    inj.emcy_after_sdo = 6;
    inj.boot_emcy_code = 0x4210;
    inj.boot_emcy_register = 0x00;
    boot_with(s, 1, inj);
    ASSERT_EQ(s.m.phase, WMR_MASTER_ENABLING) << s.m.error_text;
    EXPECT_EQ(s.m.emcy_warnings, 1u);
    EXPECT_STREQ(s.m.emcy_warning_text,
                 "node 2: EMCY 0x4210 (error register 0x00) during boot: a warning, not a fault");
    Sil e;
    inj.boot_emcy_register = 0x09; // generic + temperature: an error
    boot_with(e, 1, inj);
    EXPECT_EQ(e.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(e.m.error_text, "node 2: EMCY 0x4210 (error register 0x09) during boot");
}

TEST(SimDrive, DriveNotFollowingIsAFaultAfterTheFollowTimeout)
{
    Sil s;
    s.boot();
    int n = 0;
    while (s.m.phase == WMR_MASTER_ENABLING && n < 20) {
        (void)s.cycle(0.0, 0.0);
        ++n;
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL);
    s.drives[0].set_following(false);
    wmr_hal_feedback fb{};
    int cycles = 0;
    for (; cycles < 30 && fb.fault_flags == 0; ++cycles) {
        fb = s.cycle(1.0, 1.0);
    }
    EXPECT_EQ(fb.fault_flags, WMR_HAL_FAULT_NOT_FOLLOWING);
    EXPECT_EQ(fb.fault_drive_mask, 1u);
    // the TPDO1 of the first cycle after the injection already has bit 12 clear
    EXPECT_EQ(cycles, 10);
    EXPECT_EQ(s.plant->applied_torque_nm(0), 0.0) << "the drive applied nothing";
    (void)s.cycle(1.0, 1.0);
    EXPECT_EQ(s.drives[1].power(), PowerState::QuickStopActive);
}

// The drive description against the simulated drive: node 1 with its own
// fixed mapping, 12 N m rated and 4096 increments per revolution; the master
// reads the mapping back, scales by that drive's 0x6076 and reports the loop's
// counts (docs/can.md, "Drive description").
TEST(SimDrive, FixedMappingRatedTorqueAndIncrementsOfTheDriveDescription)
{
    Sil s;
    s.p.drive.pdo_mapping[0] = WMR_PDO_MAPPING_FIXED;
    s.p.drive.drive_counts_per_rev[0] = 4096;
    s.drives.clear();
    wmr::sim::DriveSettings d0{s.p.drive.node_id[0], 12000, 4096, 0};
    d0.fixed_mapping = true;
    s.drives.emplace_back(d0);
    s.drives.emplace_back(wmr::sim::DriveSettings{s.p.drive.node_id[1], 10000, s.p.drive.encoder_counts_per_rev, 1});
    s.boot();
    ASSERT_EQ(s.m.phase, WMR_MASTER_ENABLING) << s.m.error_text;
    EXPECT_EQ(s.drives[0].sdo_aborts(), 0u) << "no write of the fixed mapping";
    EXPECT_EQ(s.m.drive[0].rated_torque_mnm, 12000u);
    for (int n = 0; n < 20 && s.m.phase == WMR_MASTER_ENABLING; ++n) {
        (void)s.cycle(0.0, 0.0);
    }
    ASSERT_EQ(s.m.phase, WMR_MASTER_OPERATIONAL) << s.m.error_text;
    wmr_hal_feedback fb{};
    for (int i = 0; i < 1000; ++i) {
        fb = s.cycle(2.0, 2.0);
    }
    EXPECT_EQ(fb.fault_flags, 0u) << s.m.error_text;
    // 2 N m: 167 per mille of 12 N m (2.004 N m), 200 of 10 N m
    EXPECT_NEAR(s.plant->applied_torque_nm(0), 2.004, 1e-9);
    EXPECT_NEAR(s.plant->applied_torque_nm(1), 2.0, 1e-9);
    // the drive reports a quarter of the plant's counts, the master four times that
    EXPECT_GT(s.plant->encoder_counts(0), 1000);
    EXPECT_NEAR(fb.position_counts[0], s.plant->encoder_counts(0), 4.0);
    EXPECT_EQ(fb.position_counts[1], s.plant->encoder_counts(1));
    EXPECT_NEAR(fb.velocity_counts_s[0], s.plant->motor_velocity_counts_s(0), 4.0);

    Sil dyn; // the same drive, its mapping left dynamic in the configuration
    dyn.drives.clear();
    dyn.drives.emplace_back(d0);
    dyn.drives.emplace_back(
        wmr::sim::DriveSettings{dyn.p.drive.node_id[1], 10000, dyn.p.drive.encoder_counts_per_rev, 1});
    dyn.boot();
    EXPECT_EQ(dyn.m.phase, WMR_MASTER_FAILED);
    EXPECT_STREQ(dyn.m.error_text, "node 1: SDO abort 0x06010002 on write of 0x1600:00");
}
