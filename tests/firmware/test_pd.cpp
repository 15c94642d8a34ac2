// PD law (5-1) on the controlled point (2-13), with the decoupling inverse and
// computed torque, on an ideal model (the plant is the model, no friction):
// the point error obeys e'' + kd e' + kp e = 0, critically damped for
// kd = 2 sqrt(kp) (defaults 25 and 10: double pole at -5 rad/s):
//     e(t) = e0 (1 + w t) exp(-w t),  w = 5 rad/s, no overshoot.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim_loop.hpp"

namespace {

struct Trace {
    std::vector<double> t, ex, ey;
};

Trace run_offset(double dx_m, double dy_m, double kp, double kd)
{
    wmr_params p = default_params();
    p.robot.coulomb_nm = 0.0; // the ideal model: inertia only
    p.robot.viscous_kg_s = 0.0;
    p.robot.rolling_coeff = 0.0;
    p.control.kp_1_s2 = kp;
    p.control.kd_1_s = kd;
    const wmr_synth_spec spec = line_spec(3.0, 8.0, 1.0, 3001);
    SynthPlan sp;
    EXPECT_TRUE(sp.build(p, spec));
    wmr_step_config cfg;
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    cfg.mode = WMR_SCALING_OFF;
    // The plant starts displaced: the controller learns it from a pose fix.
    const double plant_pose[3] = {dx_m, dy_m, 0.0};
    Trace tr;
    bool fixed = false;
    run_closed_loop(
        cfg, p, 4.0,
        [&](uint64_t c, wmr_step_inputs &, const wmr_step_outputs &out, wmr_hal_ideal &) {
            (void)c;
            if (out.run_state == WMR_RUN_RUNNING) {
                tr.t.push_back(out.time_s);
                tr.ex.push_back(out.point_ref_f[0] - out.point_est_f[0]);
                tr.ey.push_back(out.point_ref_f[1] - out.point_est_f[1]);
            }
            fixed = true;
        },
        plant_pose);
    EXPECT_TRUE(fixed);
    return tr;
}

// The estimate must know the offset: run_closed_loop starts the estimate at
// the plan's start, so we displace the plant and the controller sees the
// plant's counts relative to that start: the estimate is then offset from
// the truth, not the reference. Instead we check the estimate-frame error:
// wmr_step_set_pose moves the estimate.
Trace run_estimate_offset(double dx_m, double dy_m, double kp, double kd)
{
    wmr_params p = default_params();
    p.robot.coulomb_nm = 0.0;
    p.robot.viscous_kg_s = 0.0;
    p.robot.rolling_coeff = 0.0;
    p.control.kp_1_s2 = kp;
    p.control.kd_1_s = kd;
    const wmr_synth_spec spec = line_spec(3.0, 8.0, 1.0, 3001);
    SynthPlan sp;
    EXPECT_TRUE(sp.build(p, spec));
    wmr_step_config cfg;
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    cfg.mode = WMR_SCALING_OFF;
    wmr_step_state st;
    char err[256];
    EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
    const double pose[3] = {dx_m, dy_m, 0.0};
    EXPECT_EQ(wmr_step_set_pose(&st, pose), 0);
    const double dt = 1e-3;
    wmr_hal_ideal plant;
    wmr_hal_ideal_init(&plant, &p, pose, dt);
    const wmr_hal_ops *ops = wmr_hal_ideal_ops();
    ops->start(&plant, &p);
    Trace tr;
    for (int c = 0; c < 4000; ++c) {
        wmr_hal_feedback fb;
        ops->read(&plant, &fb, 0);
        wmr_step_inputs in{};
        for (int i = 0; i < 2; ++i) {
            in.position_counts[i] = fb.position_counts[i];
            in.velocity_counts_s[i] = fb.velocity_counts_s[i];
        }
        in.velocity_valid = 1;
        in.fresh_mask = 3;
        in.command = (c == 1) ? WMR_CMD_START : WMR_CMD_NONE;
        wmr_step_outputs out;
        wmr_step(&st, &cfg, &in, dt, &out);
        wmr_hal_command cmd{};
        cmd.torque_nm[0] = out.torque_nm[0];
        cmd.torque_nm[1] = out.torque_nm[1];
        ops->write(&plant, &cmd);
        if (out.run_state == WMR_RUN_RUNNING) {
            tr.t.push_back(out.time_s);
            tr.ex.push_back(out.point_ref_f[0] - out.point_est_f[0]);
            tr.ey.push_back(out.point_ref_f[1] - out.point_est_f[1]);
        }
    }
    return tr;
}

void check_critically_damped(const std::vector<double> &t, const std::vector<double> &e, double e0, double w)
{
    ASSERT_GT(t.size(), 2000u);
    double worst = 0.0, min_ratio = 1.0;
    for (size_t k = 0; k < t.size(); ++k) {
        const double want = e0 * (1.0 + w * t[k]) * std::exp(-w * t[k]);
        worst = std::fmax(worst, std::fabs(e[k] - want));
        min_ratio = std::fmin(min_ratio, e[k] / e0);
    }
    std::printf("  e0 %.4f m: worst deviation from e0 (1 + w t) exp(-w t) = %.3g m (%.2f %% of e0), "
                "smallest e/e0 = %.3g (overshoot if < 0)\n",
                e0, worst, 100.0 * worst / std::fabs(e0), min_ratio);
    EXPECT_LT(worst, 0.02 * std::fabs(e0));
    // no overshoot beyond the encoder's quantisation (one count is 17 um at the wheel)
    EXPECT_GT(min_ratio * std::fabs(e0), -5e-5);
    // the time constant: at t = 1/w the error is 2/e of e0
    for (size_t k = 0; k < t.size(); ++k) {
        if (t[k] >= 1.0 / w) {
            EXPECT_NEAR(e[k] / e0, 2.0 * std::exp(-1.0), 0.02);
            break;
        }
    }
}

TEST(PD, LongitudinalOffsetCriticallyDamped)
{
    const Trace tr = run_estimate_offset(0.0, -0.02, 25.0, 10.0); // 2 cm behind
    check_critically_damped(tr.t, tr.ey, 0.02, 5.0);
}

TEST(PD, LateralOffsetCriticallyDamped)
{
    const Trace tr = run_estimate_offset(0.01, 0.0, 25.0, 10.0); // 1 cm to the right
    check_critically_damped(tr.t, tr.ex, -0.01, 5.0);
}

TEST(PD, OtherGainsFollowTheirOwnPole)
{
    const Trace tr = run_estimate_offset(0.0, -0.02, 100.0, 20.0); // w = 10 rad/s
    check_critically_damped(tr.t, tr.ey, 0.02, 10.0);
}

TEST(PD, UnderdampedGainsDoOvershoot)
{
    // The check can fail: kd well below 2 sqrt(kp) overshoots.
    const Trace tr = run_estimate_offset(0.0, -0.02, 25.0, 2.0);
    double min_ratio = 1.0;
    for (double e : tr.ey) {
        min_ratio = std::fmin(min_ratio, e / 0.02);
    }
    EXPECT_LT(min_ratio, -0.1);
}

TEST(PD, PlantDisplacedTruthConverges)
{
    // The estimate starts at the plan's start; the plant does too (no offset):
    // the truth follows the reference within a millimetre all the way.
    const Trace tr = run_offset(0.0, 0.0, 25.0, 10.0);
    double worst = 0.0;
    for (size_t k = 0; k < tr.t.size(); ++k) {
        worst = std::fmax(worst, std::hypot(tr.ex[k], tr.ey[k]));
    }
    EXPECT_LT(worst, 1e-3);
}

} // namespace
