// Late cycles (docs/control.md, "Late cycles"), with a fake clock: the test
// chooses every cycle's interval, the in-process plant advances by the same
// interval with the torques held (what the drives do during a stall), and the
// step gets it as dt_s. One stall within the tolerance is run and counted and
// the plan completes; an interval beyond the tolerance faults CYCLE_GAP;
// persistent lateness faults LATE_PERSISTENT.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "sim_loop.hpp"

namespace {

using Clock = std::function<double(uint64_t cycle, double nominal_s)>;

struct LateRun {
    RunResult r;
    wmr_step_outputs out{};
    double worst_dt_s = 0.0;
    bool finite = true;
};

// The closed loop of sim_loop.hpp with the interval of each cycle from clock.
LateRun run_with_clock(const wmr_step_config &cfg, const Clock &clock, double max_time_s = 40.0,
                       uint8_t velocity_valid = 1)
{
    LateRun L;
    static wmr_step_state st;
    char err[256];
    EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
    const double dt = 1.0 / cfg.params.loop.rate_hz;
    wmr_hal_ideal plant;
    wmr_hal_ideal_init(&plant, &cfg.params, cfg.plan.header.start_pose, dt);
    const wmr_hal hal = {wmr_hal_ideal_ops(), &plant};
    hal.ops->start(&plant, &cfg.params);
    double t = 0.0;
    for (uint64_t c = 0; t < max_time_s; ++c) {
        const double dt_c = (c == 0) ? dt : clock(c, dt);
        t += dt_c;
        plant.dt_s = dt_c; // the plant moves for the whole interval with the held torques
        wmr_loop_io io;
        wmr_loop_sense(&hal, 0, wmr_loop_command_at(c, 0), &io);
        io.in.velocity_valid = velocity_valid;
        wmr_loop_act(&hal, &st, &cfg, dt_c, &io, &L.out);
        L.worst_dt_s = std::fmax(L.worst_dt_s, dt_c);
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            L.finite = L.finite && std::isfinite(L.out.torque_nm[i]) && std::isfinite(L.out.wheel_speed_rad_s[i]);
        }
        L.finite = L.finite && std::isfinite(L.out.est_pose_f[0]) && std::isfinite(L.out.s_m) &&
                   std::isfinite(L.out.progress_rate);
        L.r.cycles = c + 1;
        if (L.out.run_state == WMR_RUN_RUNNING) {
            L.r.max_point_error_m = std::fmax(L.r.max_point_error_m, L.out.point_error_m);
        }
        if (L.out.run_state == WMR_RUN_DONE && !L.r.done) {
            L.r.done = true;
            L.r.done_time_s = L.out.time_s;
        }
        if (L.out.run_state == WMR_RUN_FAULT || (L.out.run_state == WMR_RUN_DONE && L.out.hold_released)) {
            break;
        }
    }
    L.r.state = L.out.run_state;
    L.r.fault = L.out.fault_code;
    const double *g = cfg.plan.header.goal_pose;
    L.r.true_pose[0] = plant.pose_f[0] - g[0];
    L.r.true_pose[1] = plant.pose_f[1] - g[1];
    std::printf("    %-12s cycles %llu, %s %s, late cycles %u, largest dt %.1f ms (tolerance %.1f ms), "
                "max point error %.3f mm, final error %.3f mm\n",
                wmr_scaling_mode_name(cfg.mode), static_cast<unsigned long long>(L.r.cycles),
                wmr_run_state_name(L.r.state), wmr_fault_name(L.r.fault), L.out.late_cycles, 1e3 * L.out.max_dt_s,
                1e3 * L.out.dt_tolerance_s, 1e3 * L.r.max_point_error_m,
                1e3 * std::hypot(L.r.true_pose[0], L.r.true_pose[1]));
    return L;
}

struct Paper {
    wmr_params p = default_params();
    SynthPlan sp;
    Paper()
    {
        wmr_synth_spec spec;
        wmr_synth_paper_spec(&spec, 4001);
        EXPECT_TRUE(sp.build(p, spec));
    }
    wmr_step_config cfg(wmr_scaling_mode mode) const
    {
        wmr_step_config c;
        wmr_step_config_defaults(&c, &p, &sp.plan);
        c.mode = mode;
        return c;
    }
};

Clock one_stall(uint64_t at, double interval_s)
{
    return [at, interval_s](uint64_t c, double nominal) { return c == at ? interval_s : nominal; };
}

TEST(LateCycles, OneEighteenMillisecondStallMidRunIsCountedAndThePlanCompletes)
{
    Paper P;
    for (wmr_scaling_mode m : {WMR_SCALING_OFF, WMR_SCALING_PAPER, WMR_SCALING_ONLINE, WMR_SCALING_TIME_OPTIMAL}) {
        for (int vv : {1, 0}) { // drive-measured speed, and count difference / dt
            const wmr_step_config cfg = P.cfg(m);
            // mid-run: at 1 s (the paper mode's run takes 8 s, time-optimal 4.4 s)
            const LateRun L = run_with_clock(cfg, one_stall(1000, 0.018), 40.0, static_cast<uint8_t>(vv));
            EXPECT_TRUE(L.finite);
            EXPECT_TRUE(L.r.done) << wmr_scaling_mode_name(m) << " " << wmr_fault_name(L.r.fault);
            EXPECT_EQ(L.r.fault, WMR_FAULT_NONE) << wmr_fault_name(L.r.fault);
            EXPECT_EQ(L.out.late_cycles, 1u);
            EXPECT_DOUBLE_EQ(L.out.max_dt_s, 0.018);
            // the stall costs a few millimetres at most (docs: <= 2 a_max L^2 / 2 = 1.9 mm at 18 ms)
            EXPECT_LT(L.r.max_point_error_m, 0.005);
            EXPECT_LT(std::hypot(L.r.true_pose[0], L.r.true_pose[1]), 0.001);
        }
    }
}

TEST(LateCycles, AnIntervalBeyondTheToleranceFaultsCycleGap)
{
    Paper P;
    const wmr_step_config cfg = P.cfg(WMR_SCALING_ONLINE);
    ASSERT_GT(cfg.max_cycle_gap_s, 0.018);
    // at the tolerance: run
    const LateRun ok = run_with_clock(cfg, one_stall(1000, cfg.max_cycle_gap_s));
    EXPECT_TRUE(ok.r.done);
    EXPECT_EQ(ok.r.fault, WMR_FAULT_NONE) << wmr_fault_name(ok.r.fault);
    // 1 ms beyond it: fault in that cycle, zero torque, quick stop
    const LateRun bad = run_with_clock(cfg, one_stall(1000, cfg.max_cycle_gap_s + 0.001));
    EXPECT_EQ(bad.r.state, WMR_RUN_FAULT);
    EXPECT_EQ(bad.r.fault, WMR_FAULT_CYCLE_GAP) << wmr_fault_name(bad.r.fault);
    EXPECT_EQ(bad.r.cycles, 1001u);
    EXPECT_EQ(bad.out.torque_nm[0], 0.0);
    EXPECT_EQ(bad.out.torque_nm[1], 0.0);
    EXPECT_EQ(bad.out.quick_stop, 1);
    EXPECT_TRUE(bad.finite);
    EXPECT_STREQ(wmr_fault_name(WMR_FAULT_CYCLE_GAP), "CYCLE_GAP");
    // a dt shorter than half a period is still a broken clock
    const LateRun early = run_with_clock(cfg, one_stall(1000, 0.0004));
    EXPECT_EQ(early.r.fault, WMR_FAULT_DT_RANGE) << wmr_fault_name(early.r.fault);
}

TEST(LateCycles, PersistentLatenessFaults)
{
    Paper P;
    const wmr_step_config cfg = P.cfg(WMR_SCALING_ONLINE);
    ASSERT_EQ(cfg.max_late_stalls, 4u);
    ASSERT_DOUBLE_EQ(cfg.late_window_s, 1.0);
    const double tol = cfg.max_cycle_gap_s;
    ASSERT_DOUBLE_EQ(tol, 0.040);
    // a burst of stalls of the whole tolerance (each weighs 1), one cycle apart:
    // n of them leave a load of about n - 0.164 (n - 1) (it drains 4 per second
    // of the 41 ms between their starts): 4 pass, the 5th faults
    const auto stalls = [tol](uint64_t n) {
        return [n, tol](uint64_t c, double nominal) {
            return (c >= 1000 && c < 1000 + 2 * n && c % 2 == 0) ? tol : nominal;
        };
    };
    const LateRun burst = run_with_clock(cfg, stalls(4));
    EXPECT_TRUE(burst.r.done);
    EXPECT_EQ(burst.r.fault, WMR_FAULT_NONE) << wmr_fault_name(burst.r.fault);
    EXPECT_EQ(burst.out.late_cycles, 4u);
    const LateRun more = run_with_clock(cfg, stalls(8));
    EXPECT_EQ(more.r.fault, WMR_FAULT_LATE_PERSISTENT) << wmr_fault_name(more.r.fault);
    EXPECT_GT(more.out.late_load, 4.0);
    EXPECT_EQ(more.out.late_cycles, 5u);
    // sustained: a 20 ms stall (0.25 each) every 20 cycles, 25.6 per second: 6.4 > 4 per second
    const LateRun steady = run_with_clock(cfg, [](uint64_t c, double n) { return (c % 20 == 10) ? 0.020 : n; });
    EXPECT_EQ(steady.r.fault, WMR_FAULT_LATE_PERSISTENT) << wmr_fault_name(steady.r.fault);
    // while many small late cycles, as a loaded host gives them (5 ms every 10
    // cycles, 71 per second, 0.016 each: 1.1 per second), run through: their drift is small
    const LateRun small = run_with_clock(cfg, [](uint64_t c, double n) { return (c % 10 == 5) ? 0.005 : n; });
    EXPECT_TRUE(small.r.done);
    EXPECT_EQ(small.r.fault, WMR_FAULT_NONE) << wmr_fault_name(small.r.fault);
    EXPECT_GT(small.out.late_cycles, 100u);
    EXPECT_LT(std::hypot(small.r.true_pose[0], small.r.true_pose[1]), 0.01);
}

} // namespace
