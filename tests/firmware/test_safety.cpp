// Safety cases of the step function (docs/control.md, "Safety"): each reaches
// its safe state in the documented number of cycles, and no input makes the
// state or the outputs non-finite.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "sim_loop.hpp"
#include "wmr_test_seed.h"

namespace {

struct Rig {
    wmr_params p = default_params();
    SynthPlan sp;
    wmr_step_config cfg{};
    wmr_step_state st{};
    wmr_hal_ideal plant{};
    wmr_step_outputs out{};
    double dt = 1e-3;
    uint64_t cycles = 0;

    explicit Rig(wmr_scaling_mode mode = WMR_SCALING_OFF)
    {
        const wmr_synth_spec spec = line_spec(2.0, 4.0, 1.0, 2001);
        EXPECT_TRUE(sp.build(p, spec));
        wmr_step_config_defaults(&cfg, &p, &sp.plan);
        cfg.mode = mode;
        char err[256];
        EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
        wmr_hal_ideal_init(&plant, &p, sp.plan.header.start_pose, dt);
        wmr_hal_ideal_ops()->start(&plant, &p);
    }

    wmr_hal hal() { return wmr_hal{wmr_hal_ideal_ops(), &plant}; }

    // The loop's first half (firmware/src/app/loop.h): a test may change the
    // inputs before the second.
    wmr_step_inputs inputs(wmr_step_command cmd = WMR_CMD_NONE)
    {
        const wmr_hal h = hal();
        wmr_loop_io io;
        wmr_loop_sense(&h, 0, cmd, &io);
        io.in.velocity_valid = 1;
        return io.in;
    }

    void step(const wmr_step_inputs &in, double dt_s)
    {
        const wmr_hal h = hal();
        wmr_loop_io io{};
        io.in = in;
        wmr_loop_act(&h, &st, &cfg, dt_s, &io, &out);
        ++cycles;
    }

    void run(int n)
    {
        for (int k = 0; k < n; ++k) {
            step(inputs(cycles == 1 ? WMR_CMD_START : WMR_CMD_NONE), dt);
        }
    }
};

void expect_safe(const wmr_step_outputs &o, wmr_fault_code code)
{
    EXPECT_EQ(o.run_state, WMR_RUN_FAULT);
    EXPECT_EQ(o.fault_code, code) << wmr_fault_name(o.fault_code);
    EXPECT_EQ(o.torque_nm[0], 0.0);
    EXPECT_EQ(o.torque_nm[1], 0.0);
    EXPECT_EQ(o.quick_stop, 1);
}

TEST(Safety, NonFiniteDtFaultsInTheSameCycle)
{
    for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()}) {
        Rig r;
        r.run(1500);
        ASSERT_EQ(r.out.run_state, WMR_RUN_RUNNING);
        r.step(r.inputs(), bad);
        expect_safe(r.out, WMR_FAULT_NONFINITE_INPUT);
        EXPECT_TRUE(std::isfinite(r.out.est_pose_f[1]));
        EXPECT_TRUE(std::isfinite(r.out.s_m));
    }
}

TEST(Safety, DtBelowHalfNominalOrBeyondTheToleranceFaults)
{
    for (double f : {0.49, 0.0, -1.0}) {
        Rig r;
        r.run(1500);
        r.step(r.inputs(), f * r.dt);
        expect_safe(r.out, WMR_FAULT_DT_RANGE);
    }
    // beyond max_cycle_gap_s (40 ms by default): a late cycle the robot cannot absorb
    for (double f : {41.0, 100.0, 1e6}) {
        Rig r;
        r.run(1500);
        r.step(r.inputs(), f * r.dt);
        expect_safe(r.out, WMR_FAULT_CYCLE_GAP);
        EXPECT_TRUE(std::isfinite(r.out.est_pose_f[1]));
    }
    // inside: run (above 2 periods: run with that dt and counted, test_late_cycles)
    for (double f : {0.51, 1.99, 2.01, 25.0}) {
        Rig r;
        r.run(1500);
        r.step(r.inputs(), f * r.dt);
        EXPECT_EQ(r.out.run_state, WMR_RUN_RUNNING) << f;
        EXPECT_EQ(r.out.late_cycles, f > 2.0 ? 1u : 0u) << f;
    }
}

TEST(Safety, EncoderJumpFaultsAndIsNotIntegrated)
{
    Rig r;
    r.run(1500);
    const double y = r.out.est_pose_f[1];
    wmr_step_inputs in = r.inputs();
    in.position_counts[1] += 100000; // 1.7 m in one millisecond
    r.step(in, r.dt);
    expect_safe(r.out, WMR_FAULT_ENCODER_JUMP);
    EXPECT_NEAR(r.out.est_pose_f[1], y, 0.01);
    // a jump just inside the bound is motion, not a fault
    Rig q;
    q.run(1500);
    wmr_step_inputs in2 = q.inputs();
    const double per_cycle = q.cfg.max_wheel_speed_rad_s * q.dt * 16384 * 4 / 6.283185307179586;
    in2.position_counts[0] += static_cast<int32_t>(0.5 * per_cycle);
    q.step(in2, q.dt);
    EXPECT_EQ(q.out.run_state, WMR_RUN_RUNNING);
}

TEST(Safety, DriveFaultFaultsInTheSameCycle)
{
    Rig r;
    r.run(1500);
    wmr_step_inputs in = r.inputs();
    in.fault_flags = 0x0008u; // TPDO timeout
    in.fault_drive_mask = 0x2u;
    r.step(in, r.dt);
    expect_safe(r.out, WMR_FAULT_DRIVE);
    // latched: a clean cycle afterwards keeps it
    r.step(r.inputs(), r.dt);
    expect_safe(r.out, WMR_FAULT_DRIVE);
    // and the plant (quick stop) comes to rest
    for (int k = 0; k < 3000; ++k) {
        r.step(r.inputs(), r.dt);
    }
    EXPECT_NEAR(r.plant.v_m_s, 0.0, 1e-3);
}

TEST(Safety, DriveVelocityOutOfRangeFaults)
{
    Rig r;
    r.run(1500);
    wmr_step_inputs in = r.inputs();
    in.velocity_counts_s[0] = INT32_MAX;
    r.step(in, r.dt);
    expect_safe(r.out, WMR_FAULT_VELOCITY_RANGE);
}

TEST(Safety, TrackingErrorFaults)
{
    Rig r;
    r.run(1500);
    const double far[3] = {1.0, 0.0, 0.0};
    ASSERT_EQ(wmr_step_set_pose(&r.st, far), 0);
    r.step(r.inputs(), r.dt);
    expect_safe(r.out, WMR_FAULT_TRACKING);
    const double nan_pose[3] = {std::nan(""), 0.0, 0.0};
    EXPECT_EQ(wmr_step_set_pose(&r.st, nan_pose), -EINVAL);
}

TEST(Safety, EndOfPlanHoldsThenReleasesInTheDocumentedCycles)
{
    Rig r;
    const uint64_t start = 1; // START is given in cycle 1
    uint64_t done_at = 0, released_at = 0;
    for (int k = 0; k < 8000 && released_at == 0; ++k) {
        r.run(1);
        if (r.out.run_state == WMR_RUN_DONE && done_at == 0) {
            done_at = r.cycles - 1;
            EXPECT_EQ(r.out.sdot_m_s, 0.0);
            EXPECT_DOUBLE_EQ(r.out.s_m, r.sp.plan.header.length_m);
        }
        if (r.out.hold_released && released_at == 0) {
            released_at = r.cycles - 1;
            EXPECT_EQ(r.out.torque_nm[0], 0.0);
            EXPECT_EQ(r.out.torque_nm[1], 0.0);
        }
    }
    // DONE in the cycle whose time reaches T (4 s = 4000 cycles after START, +-1)
    const double T = r.sp.plan.header.duration_nominal_s;
    EXPECT_NEAR(static_cast<double>(done_at - start), T / r.dt, 1.0);
    // zero torque settle_s later (1 s = 1000 cycles, +-1)
    EXPECT_NEAR(static_cast<double>(released_at - done_at), r.cfg.settle_s / r.dt, 1.0);
    EXPECT_EQ(r.out.quick_stop, 0);
    EXPECT_EQ(r.out.fault_code, WMR_FAULT_NONE);
}

TEST(Safety, StopCommandStopsWithinTheDocumentedCycles)
{
    Rig r;
    r.run(2000); // at cruise speed
    ASSERT_EQ(r.out.run_state, WMR_RUN_RUNNING);
    const double v = r.out.sdot_m_s;
    ASSERT_GT(v, 0.3);
    r.step(r.inputs(WMR_CMD_STOP), r.dt);
    EXPECT_EQ(r.out.run_state, WMR_RUN_STOPPING);
    const double bound = std::ceil(v / (r.p.control.stop_decel_m_s2 * r.dt)) + 1.0;
    int n = 1;
    while (r.out.run_state == WMR_RUN_STOPPING && n < 100000) {
        r.step(r.inputs(), r.dt);
        ++n;
        EXPECT_LE(r.out.sddot_m_s2, 0.0);
    }
    std::printf("  stop from %.3f m/s: DONE after %d cycles (bound %.0f)\n", v, n, bound);
    EXPECT_EQ(r.out.run_state, WMR_RUN_DONE);
    EXPECT_LE(n, static_cast<int>(bound));
    for (int k = 0; k < 1500; ++k) {
        r.step(r.inputs(), r.dt);
    }
    EXPECT_NEAR(r.plant.v_m_s, 0.0, 1e-3);
    EXPECT_LT(r.out.point_error_m, 1e-3);
}

// QUICK_STOP (the program's terminating signals): zero torque and quick stop
// in the very cycle, from any state; an earlier fault's cause is kept.
TEST(Safety, QuickStopCommandStopsInTheSameCycleFromAnyState)
{
    for (int at : {0, 1, 2000, 8000}) { /* IDLE, the START cycle, RUNNING, DONE */
        SCOPED_TRACE(at);
        Rig r;
        r.run(at);
        r.step(r.inputs(WMR_CMD_QUICK_STOP), r.dt);
        expect_safe(r.out, WMR_FAULT_QUICK_STOP);
        r.step(r.inputs(), r.dt);
        expect_safe(r.out, WMR_FAULT_QUICK_STOP); /* latched */
    }
    Rig r;
    r.run(100);
    wmr_step_inputs in = r.inputs();
    in.fault_flags = 1;
    r.step(in, r.dt);
    r.step(r.inputs(WMR_CMD_QUICK_STOP), r.dt);
    expect_safe(r.out, WMR_FAULT_DRIVE);
    EXPECT_STREQ(wmr_fault_name(WMR_FAULT_QUICK_STOP), "QUICK_STOP");
}

TEST(Safety, ResetLeavesFaultForIdle)
{
    Rig r;
    r.run(100);
    wmr_step_inputs in = r.inputs();
    in.fault_flags = 1;
    r.step(in, r.dt);
    ASSERT_EQ(r.out.run_state, WMR_RUN_FAULT);
    r.step(r.inputs(WMR_CMD_START), r.dt); // START does not leave FAULT
    EXPECT_EQ(r.out.run_state, WMR_RUN_FAULT);
    r.step(r.inputs(WMR_CMD_RESET), r.dt);
    EXPECT_EQ(r.out.run_state, WMR_RUN_IDLE);
    EXPECT_EQ(r.out.fault_code, WMR_FAULT_NONE);
    EXPECT_EQ(r.out.quick_stop, 0);
    EXPECT_EQ(r.out.torque_nm[0], 0.0);
}

TEST(Safety, InitRejectsBadConfigurationAndLeavesStateUntouched)
{
    Rig r;
    wmr_step_config bad = r.cfg;
    bad.params.control.control_point_m = 0.0;
    wmr_step_state st;
    std::memset(&st, 0xab, sizeof st);
    const wmr_step_state copy = st;
    char err[256] = "";
    EXPECT_EQ(wmr_step_init(&st, &bad, err, sizeof err), -EINVAL);
    EXPECT_NE(std::strstr(err, "control.control_point_m"), nullptr) << err;
    EXPECT_EQ(std::memcmp(&st, &copy, sizeof st), 0);
    bad = r.cfg;
    bad.mode = WMR_SCALING_TIME_OPTIMAL; // the line plan has no optimal profile
    EXPECT_EQ(wmr_step_init(&st, &bad, err, sizeof err), -EINVAL);
    EXPECT_NE(std::strstr(err, "HAS_OPTIMAL"), nullptr) << err;
    bad = r.cfg;
    bad.plan.samples = nullptr;
    EXPECT_EQ(wmr_step_init(&st, &bad, err, sizeof err), -EINVAL);
}

TEST(Safety, RandomInputsNeverMakeTheOutputsNonFinite)
{
    std::mt19937_64 rng(wmr_test_seed(3));
    for (wmr_scaling_mode mode : {WMR_SCALING_OFF, WMR_SCALING_ONLINE}) {
        Rig r(mode);
        r.run(500);
        std::uniform_int_distribution<int> pick(0, 9);
        std::uniform_int_distribution<int32_t> counts(INT32_MIN, INT32_MAX);
        for (int k = 0; k < 20000; ++k) {
            wmr_step_inputs in = r.inputs(static_cast<wmr_step_command>(pick(rng) % 4));
            double dt = r.dt;
            switch (pick(rng)) {
            case 0: dt = std::nan(""); break;
            case 1: dt = r.dt * 3.0; break;
            case 2: in.position_counts[pick(rng) % 2] = counts(rng); break;
            case 3: in.velocity_counts_s[0] = counts(rng); break;
            case 4: in.fault_flags = 0x10; break;
            case 5: in.fresh_mask = static_cast<uint8_t>(pick(rng) % 4); break;
            default: break;
            }
            r.step(in, dt);
            const double *vals[] = {r.out.torque_nm, r.out.est_pose_f, r.out.ref_pose_f, r.out.point_est_f};
            for (const double *v : vals) {
                ASSERT_TRUE(std::isfinite(v[0]) && std::isfinite(v[1])) << "cycle " << k;
            }
            ASSERT_TRUE(std::isfinite(r.out.s_m) && std::isfinite(r.out.sdot_m_s) &&
                        std::isfinite(r.out.progress_rate));
            ASSERT_LE(std::fabs(r.out.torque_nm[0]), r.p.robot.tau_max_nm);
            if (r.out.run_state == WMR_RUN_FAULT) {
                ASSERT_EQ(r.out.torque_nm[0], 0.0);
                ASSERT_EQ(r.out.quick_stop, 1);
            }
        }
    }
}

} // namespace
