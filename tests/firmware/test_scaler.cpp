// The on-board time scaler on a plan whose nominal peak torque is 1.5 x the
// drive limit (the paper's path, run faster): online and time-optimal modes
// keep every commanded torque inside the limits (no saturation), the constant
// eta_exact run takes T / eta_exact (within 2 %), and the nominal run does
// saturate (so the plan is binding and the checks can fail).
#include <gtest/gtest.h>

#include <cmath>

#include "sim_loop.hpp"

namespace {

struct Binding {
    wmr_params p = default_params();
    wmr_synth_spec spec{};
    SynthPlan sp;
    double peak_nm = 0.0;

    Binding()
    {
        p.control.max_accel_m_s2 = 30.0; // caps out of the way: the torque limit binds
        p.control.max_speed_m_s = 5.0;
        wmr_synth_paper_spec(&spec, 4001);
        spec.with_optimal = 0; // not needed while searching
        // duration with nominal peak = 1.5 x tau_max (peak ~ 1/T^2: bisection)
        double lo = 1.0, hi = 17.0;
        for (int it = 0; it < 40; ++it) {
            spec.duration_s = 0.5 * (lo + hi);
            EXPECT_TRUE(sp.build(p, spec));
            peak_nm = wmr_plan_nominal_peak_nm(&sp.plan);
            (peak_nm > 1.5 * p.robot.tau_max_nm ? lo : hi) = spec.duration_s;
        }
        spec.duration_s = lo; // peak just above 1.5 x
        spec.with_optimal = 1;
        EXPECT_TRUE(sp.build(p, spec));
        peak_nm = wmr_plan_nominal_peak_nm(&sp.plan);
    }

    RunResult run(wmr_scaling_mode mode, uint8_t exact = 0, const wmr_params *plant = nullptr)
    {
        wmr_step_config cfg;
        wmr_step_config_defaults(&cfg, &p, &sp.plan);
        cfg.mode = mode;
        cfg.paper_use_eta_exact = exact;
        RunResult r = run_closed_loop(cfg, plant != nullptr ? *plant : p, 60.0);
        const double *g = sp.plan.header.goal_pose;
        std::printf("  %-12s%s: duration %.3f s, peak |ff + fb| %.2f N m, saturated cycles %u, "
                    "min rate %.3f, final error %.3f mm\n",
                    wmr_scaling_mode_name(mode), exact ? " (exact)" : "        ", r.done_time_s, r.max_cmd_nm,
                    r.saturations, r.min_rate, 1e3 * std::hypot(r.true_pose[0] - g[0], r.true_pose[1] - g[1]));
        return r;
    }
};

TEST(Scaler, PlanIsBindingAtOnePointFiveTimesTheLimit)
{
    Binding b;
    std::printf("  plan: T %.3f s, nominal peak %.2f N m (%.3f x limit), eta_paper %.4f, eta_exact %.4f, "
                "T_opt %.3f s\n",
                b.spec.duration_s, b.peak_nm, b.peak_nm / b.p.robot.tau_max_nm, b.sp.plan.header.eta_paper,
                b.sp.plan.header.eta_exact, b.sp.plan.header.duration_optimal_s);
    EXPECT_GE(b.peak_nm / b.p.robot.tau_max_nm, 1.5);
    EXPECT_LT(b.peak_nm / b.p.robot.tau_max_nm, 1.52); // the peak sits on a sample: not continuous in T
    const RunResult r = b.run(WMR_SCALING_OFF);
    EXPECT_GT(r.saturations, 0u);
    EXPECT_GT(r.max_cmd_nm, 1.4 * b.p.robot.tau_max_nm);
}

TEST(Scaler, OnlineKeepsEveryTorqueInsideTheLimits)
{
    Binding b;
    const RunResult r = b.run(WMR_SCALING_ONLINE);
    EXPECT_TRUE(r.done);
    EXPECT_EQ(r.fault, WMR_FAULT_NONE) << wmr_fault_name(r.fault);
    EXPECT_EQ(r.saturations, 0u);
    EXPECT_LE(r.max_cmd_nm, b.p.robot.tau_max_nm);
    EXPECT_LT(r.min_rate, 0.95); // it did slow down
    // slower than nominal, not slower than the constant exact eta needs
    EXPECT_GT(r.done_time_s, b.spec.duration_s);
    EXPECT_LT(r.done_time_s, 1.02 * b.spec.duration_s / b.sp.plan.header.eta_exact);
}

TEST(Scaler, ConstantEtaExactTakesTOverEta)
{
    Binding b;
    const RunResult r = b.run(WMR_SCALING_PAPER, 1);
    const double want = b.spec.duration_s / b.sp.plan.header.eta_exact;
    std::printf("  T / eta_exact = %.3f s, run %.3f s (%.2f %%)\n", want, r.done_time_s,
                100.0 * (r.done_time_s / want - 1.0));
    EXPECT_TRUE(r.done);
    EXPECT_NEAR(r.done_time_s, want, 0.02 * want);
    // feed-forward alone touches the limit at most: only the feedback may clip
    EXPECT_LE(r.max_cmd_nm, 1.02 * b.p.robot.tau_max_nm);
    const RunResult rp = b.run(WMR_SCALING_PAPER, 0);
    const double want_p = b.spec.duration_s / b.sp.plan.header.eta_paper;
    EXPECT_NEAR(rp.done_time_s, want_p, 0.02 * want_p);
}

TEST(Scaler, TimeOptimalIsFasterAndInsideTheLimits)
{
    Binding b;
    const RunResult paper = b.run(WMR_SCALING_PAPER, 1);
    const RunResult r = b.run(WMR_SCALING_TIME_OPTIMAL);
    std::printf("  time-optimal %.3f s vs paper eta_exact %.3f s (%.1f %% shorter), planner T_opt %.3f s "
                "(+%.1f %%)\n",
                r.done_time_s, paper.done_time_s, 100.0 * (1.0 - r.done_time_s / paper.done_time_s),
                b.sp.plan.header.duration_optimal_s,
                100.0 * (r.done_time_s / b.sp.plan.header.duration_optimal_s - 1.0));
    EXPECT_TRUE(r.done);
    EXPECT_EQ(r.saturations, 0u);
    EXPECT_LE(r.max_cmd_nm, b.p.robot.tau_max_nm);
    EXPECT_LT(r.done_time_s, 0.85 * paper.done_time_s);
}

TEST(Scaler, HeavierRobotThanPlannedStaysInsideTheLimits)
{
    Binding b;
    wmr_params heavy = b.p;
    heavy.robot.load_mass_kg = 20.0; // the paper's load, on a plan made for none
    for (wmr_scaling_mode m : {WMR_SCALING_ONLINE, WMR_SCALING_TIME_OPTIMAL}) {
        const RunResult r = b.run(m, 0, &heavy);
        EXPECT_TRUE(r.done) << wmr_scaling_mode_name(m);
        EXPECT_EQ(r.saturations, 0u) << wmr_scaling_mode_name(m);
        EXPECT_LE(r.max_cmd_nm, b.p.robot.tau_max_nm) << wmr_scaling_mode_name(m);
    }
}

} // namespace
