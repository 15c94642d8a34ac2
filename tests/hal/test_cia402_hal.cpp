// The wmr_hal backend of the master (start/read/write/stop) over an
// in-process CAN port: the fake bus with a fake clock.
#include <gtest/gtest.h>

#include <cerrno>
#include <string>
#include <vector>

#include "fake_bus.hpp"

extern "C" {
#include "wmr/config.h"
}

using wmr_test::FakeBus;

namespace {

struct Port {
    FakeBus bus;
    wmr_hal_cia402 backend{};
    wmr_hal hal{};
    int recv_calls = 0;
    unsigned filter_count = 0;
    uint32_t filter_ids[16] = {0};
    std::vector<std::string> warnings;

    static Port *self(void *ctx) { return static_cast<Port *>(ctx); }
    static int send(void *ctx, const wmr_can_frame *f) { return self(ctx)->bus.on_master_frame(*f); }
    static int recv(void *ctx, wmr_can_frame *f, uint64_t *stamp, int64_t deadline_ns)
    {
        Port *p = self(ctx);
        ++p->recv_calls;
        if (p->bus.to_master.empty() && deadline_ns > p->bus.now_ns) {
            p->bus.advance_to(deadline_ns); // time passes to the deadline, heartbeats fall due
        }
        if (p->bus.to_master.empty()) {
            return 0;
        }
        *f = p->bus.to_master.front();
        p->bus.to_master.pop_front();
        *stamp = static_cast<uint64_t>(p->bus.now_ns);
        return 1;
    }
    static int64_t now(void *ctx) { return self(ctx)->bus.now_ns; }
    static void sleep_until(void *ctx, int64_t t)
    {
        Port *p = self(ctx);
        if (t > p->bus.now_ns) {
            p->bus.advance_to(t);
        }
    }
    static int set_filter(void *ctx, const uint32_t *ids, unsigned n)
    {
        Port *p = self(ctx);
        p->filter_count = n;
        for (unsigned i = 0; i < n && i < 16; ++i) {
            p->filter_ids[i] = ids[i];
        }
        return 0;
    }
    static void warn(void *ctx, const char *text) { self(ctx)->warnings.emplace_back(text); }
};

const wmr_can_port_ops kOps = {Port::send, Port::recv, Port::now, Port::sleep_until, Port::set_filter, Port::warn};

struct HalRig {
    wmr_params p{};
    Port port;
    HalRig()
    {
        wmr_config_defaults(&p);
        wmr_hal_cia402_init(&port.backend, &kOps, &port, &port.hal);
    }
    int start() { return port.hal.ops->start(port.hal.ctx, &p); }
    int read(wmr_hal_feedback *fb)
    {
        return port.hal.ops->read(port.hal.ctx, fb, port.bus.now_ns + 500000); // half a period
    }
    int write(double r, double l)
    {
        wmr_hal_command c{{r, l}, 0};
        return port.hal.ops->write(port.hal.ctx, &c);
    }
    // the loop's own pacing: 1 ms per cycle
    void tick() { port.bus.advance_to(port.bus.now_ns + 1000000); }
};

} // namespace

TEST(Cia402Hal, StartReadWriteStop)
{
    HalRig r;
    ASSERT_EQ(r.start(), 0) << wmr_hal_cia402_error(&r.port.backend);
    EXPECT_EQ(r.port.backend.master.phase, WMR_MASTER_OPERATIONAL);
    EXPECT_EQ(r.port.filter_count, 10u);
    EXPECT_EQ(r.port.filter_ids[0], 0x081u);
    EXPECT_EQ(r.port.filter_ids[9], 0x702u);
    EXPECT_LT(r.port.bus.now_ns, 20 * 1000000LL) << "boot and enable take a few cycles";
    wmr_hal_feedback fb{};
    for (int i = 0; i < 300; ++i) {
        r.tick();
        ASSERT_EQ(r.read(&fb), 2) << wmr_hal_cia402_error(&r.port.backend);
        ASSERT_EQ(r.write(1.0, -1.0), 0);
    }
    EXPECT_EQ(fb.fault_flags, 0u);
    EXPECT_EQ(fb.velocity_counts_s[0], 1000);
    EXPECT_EQ(fb.velocity_counts_s[1], -1000);
    r.port.hal.ops->stop(r.port.hal.ctx);
    EXPECT_EQ(r.port.backend.master.phase, WMR_MASTER_STOPPED);
    EXPECT_EQ(wmr_test::frame_text(r.port.bus.master_tx.back()), "000#8002");
    wmr_hal_stats st{};
    r.port.hal.ops->get_stats(r.port.hal.ctx, &st);
    EXPECT_EQ(st.tx_frames, r.port.bus.master_tx.size() + r.port.bus.master_hb_ns.size()); // + its own heartbeats
    EXPECT_GT(r.port.bus.master_hb_ns.size(), 25u);
    EXPECT_EQ(st.rx_deadline_misses, 0u);
    EXPECT_EQ(st.unknown_frames, 0u);
    EXPECT_GT(st.rx_frames, 4u * 300u);
}

TEST(Cia402Hal, HeartbeatLossMakesReadFailWithinTheBound)
{
    HalRig r;
    ASSERT_EQ(r.start(), 0);
    r.port.bus.drive[1].mute_heartbeat = true;
    const int64_t t0 = r.port.bus.now_ns;
    wmr_hal_feedback fb{};
    int rc = 0;
    int n = 0;
    for (; n < 1000 && rc >= 0; ++n) {
        r.tick();
        rc = r.read(&fb);
        (void)r.write(0.0, 0.0);
    }
    EXPECT_EQ(rc, -EIO);
    EXPECT_EQ(fb.fault_flags, WMR_HAL_FAULT_HEARTBEAT);
    EXPECT_EQ(fb.fault_drive_mask, 0x2u);
    // last heartbeat was at most one producer period (50 ms) before t0
    EXPECT_LE(r.port.bus.now_ns - t0, (150 + 2) * 1000000LL);
    EXPECT_NE(std::string(wmr_hal_cia402_error(&r.port.backend)).find("node 2: no heartbeat"), std::string::npos);
}

TEST(Cia402Hal, ReadNeverWaitsPastItsDeadline)
{
    HalRig r;
    ASSERT_EQ(r.start(), 0);
    r.port.bus.drive[0].drop_tpdo_cycles = 1;
    wmr_hal_feedback fb{};
    r.tick();
    const int64_t deadline = r.port.bus.now_ns + 500000;
    EXPECT_EQ(r.port.hal.ops->read(r.port.hal.ctx, &fb, deadline), 1);
    EXPECT_LE(r.port.bus.now_ns, deadline);
    EXPECT_EQ(fb.fresh_mask, 0x2u);
    wmr_hal_stats st{};
    r.port.hal.ops->get_stats(r.port.hal.ctx, &st);
    EXPECT_EQ(st.rx_deadline_misses, 1u);
}

TEST(Cia402Hal, StartFailsBoundedWhenADriveIsSilent)
{
    HalRig r;
    r.port.bus.drive[0].node = 9; // node 1 does not exist on this bus
    const int rc = r.start();
    EXPECT_EQ(rc, -ETIMEDOUT);
    EXPECT_LE(r.port.bus.now_ns, 2100 * 1000000LL);
    EXPECT_STREQ(wmr_hal_cia402_error(&r.port.backend),
                 "node 1: no boot-up (id 0x701) within 2000 ms of NMT reset communication");
}

TEST(Cia402Hal, EnobufsOnWriteIsCountedNotAnError)
{
    HalRig r;
    ASSERT_EQ(r.start(), 0);
    wmr_hal_feedback fb{};
    r.tick();
    ASSERT_EQ(r.read(&fb), 2);
    r.port.bus.enobufs_left = 2;
    EXPECT_EQ(r.write(1.0, 1.0), 0);
    wmr_hal_stats st{};
    r.port.hal.ops->get_stats(r.port.hal.ctx, &st);
    EXPECT_EQ(st.tx_enobufs, 2u);
    r.tick();
    EXPECT_EQ(r.read(&fb), 2);
}

// A drive without 0x1016/0x6007 keeps its last torque when the controller
// dies: every start says so through the port (SocketCAN: stderr, the journal).
TEST(Cia402Hal, DriveWithoutWatchdogIsWarnedAtEveryStart)
{
    HalRig r;
    ASSERT_EQ(r.start(), 0) << wmr_hal_cia402_error(&r.port.backend);
    EXPECT_TRUE(r.port.warnings.empty());
    r.port.hal.ops->stop(r.port.hal.ctx);
    r.p.drive.watchdog_objects[1] = 0;
    for (int run = 1; run <= 2; ++run) {
        ASSERT_EQ(r.start(), 0) << wmr_hal_cia402_error(&r.port.backend);
        ASSERT_EQ(r.port.warnings.size(), static_cast<size_t>(run));
        EXPECT_NE(r.port.warnings.back().find("node 2 lacks 0x1016/0x6007"), std::string::npos)
            << r.port.warnings.back();
        EXPECT_STREQ(wmr_hal_cia402_warning(&r.port.backend), r.port.warnings.back().c_str());
        EXPECT_EQ(r.port.bus.drive[1].consumer_1016, 0u) << "not written";
        EXPECT_EQ(r.port.bus.drive[0].consumer_1016, 0x007F0032u);
        r.port.hal.ops->stop(r.port.hal.ctx);
    }
}

// An EMCY taken as a warning (docs/can.md, "The drive does what it was told") is told once through the
// port's warn, in the call that took it in, and counted in the stats.
TEST(Cia402Hal, WarningEmcyIsToldOnceAndCounted)
{
    HalRig r;
    wmr_emcy e{};
    e.node_id = 2;
    e.error_code = 0x4210; // temperature, a warning: error register 0
    wmr_can_frame f;
    wmr_emcy_encode(&f, &e);
    r.port.bus.drive[1].emcy_after_sdo = 3;
    r.port.bus.drive[1].after_sdo_emcy = {f};
    ASSERT_EQ(r.start(), 0) << wmr_hal_cia402_error(&r.port.backend);
    ASSERT_EQ(r.port.warnings.size(), 1u);
    EXPECT_EQ(r.port.warnings[0], "node 2: EMCY 0x4210 (error register 0x00) during boot: a warning, not a fault");
    wmr_hal_feedback fb{};
    r.tick();
    ASSERT_EQ(r.read(&fb), 2);
    ASSERT_EQ(r.write(0.0, 0.0), 0);
    e.node_id = 1;
    e.error_code = 0xFF00;
    wmr_emcy_encode(&f, &e);
    r.port.bus.emit(f);
    r.tick();
    ASSERT_EQ(r.read(&fb), 2) << "a warning is not a fault";
    ASSERT_EQ(r.write(0.0, 0.0), 0);
    r.tick();
    ASSERT_EQ(r.read(&fb), 2);
    ASSERT_EQ(r.port.warnings.size(), 2u) << "each warning told once";
    EXPECT_EQ(r.port.warnings[1],
              "node 1: EMCY 0xFF00 (error register 0x00) during operational: a warning, not a fault");
    wmr_hal_stats st{};
    r.port.hal.ops->get_stats(r.port.hal.ctx, &st);
    EXPECT_EQ(st.emcy_warnings, 2u);
    r.port.hal.ops->stop(r.port.hal.ctx);
}
