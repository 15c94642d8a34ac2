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
    f.data = {cs, static_cast<uint8_t>(index & 0xFF), static_cast<uint8_t>(index >> 8), sub,
              static_cast<uint8_t>(v & 0xFF), static_cast<uint8_t>((v >> 8) & 0xFF),
              static_cast<uint8_t>((v >> 16) & 0xFF), static_cast<uint8_t>(v >> 24)};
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
    CanFrame ask(const CanFrame &f)
    {
        out.clear();
        d.on_frame(f, out);
        EXPECT_EQ(out.size(), 1u);
        return out.empty() ? CanFrame{} : out.back();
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
    EXPECT_EQ(o.read(0x1001, 0), 0u);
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

    int from_master(const wmr_can_frame &c)
    {
        ++bus_frames;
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
                const uint32_t pos = static_cast<uint32_t>(plant->encoder_counts(i));
                drives[i].set_feedback(s < 0 ? static_cast<int32_t>(0u - pos) : static_cast<int32_t>(pos),
                                       s * plant->motor_velocity_counts_s(i));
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
