// Dead-reckoning (Fig. 4) through the public step API: straight lines, arcs,
// turns on the spot, encoder wrap-around, and the velocity sources.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "sim_loop.hpp"
#include "wmr_test_seed.h"

extern "C" {
#include "wmr/kinematics.h"
}

namespace {

constexpr double kTwoPi = 6.283185307179586;

struct Odo {
    wmr_params p = default_params();
    SynthPlan sp;
    wmr_step_config cfg{};
    wmr_step_state st{};
    wmr_step_outputs out{};
    double dt = 1e-3;
    double counts_per_wheel_rad = 0.0;
    // Motor counts kept as exact doubles, reported rounded and wrapped.
    double motor_counts[2] = {0, 0};
    int64_t offset[2] = {0, 0};

    Odo()
    {
        wmr_synth_spec spec{};
        spec.kind = WMR_SYNTH_LINE;
        spec.length_m = 1.0;
        spec.duration_s = 10.0;
        spec.accel_time_s = 1.0;
        spec.sample_count = 101;
        EXPECT_TRUE(sp.build(p, spec));
        wmr_step_config_defaults(&cfg, &p, &sp.plan);
        char err[256];
        EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
        counts_per_wheel_rad = p.drive.encoder_counts_per_rev * p.robot.gear_ratio / kTwoPi;
    }

    // One cycle with both wheels turning at the given wheel speeds.
    void cycle(double w0_rad_s, double w1_rad_s, bool drive_velocity = true, uint8_t fresh = 3)
    {
        const double w[2] = {w0_rad_s, w1_rad_s};
        wmr_step_inputs in{};
        for (int i = 0; i < 2; ++i) {
            motor_counts[i] += w[i] * dt * counts_per_wheel_rad;
            const int64_t c = static_cast<int64_t>(std::floor(motor_counts[i])) + offset[i];
            in.position_counts[i] = static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(c) & 0xffffffffu));
            in.velocity_counts_s[i] = static_cast<int32_t>(std::lround(w[i] * counts_per_wheel_rad));
        }
        in.velocity_valid = drive_velocity ? 1 : 0;
        in.fresh_mask = fresh;
        wmr_step(&st, &cfg, &in, dt, &out);
    }
};

const double kCountM = 0.18 * kTwoPi / (16384.0 * 4.0); // ground metres per motor count

TEST(Odometry, StraightLine)
{
    Odo o;
    o.cycle(0, 0); // baseline counts
    const double w = 2.0; // rad/s wheel -> 0.36 m/s
    for (int k = 0; k < 3000; ++k) {
        o.cycle(w, w);
    }
    const double d = 0.18 * w * 3.0;
    EXPECT_NEAR(o.out.est_pose_f[0], 0.0, 1e-9);
    EXPECT_NEAR(o.out.est_pose_f[1], d, 2 * kCountM);
    EXPECT_NEAR(o.out.est_pose_f[2], 0.0, 1e-9);
    EXPECT_NEAR(o.out.est_v_m_s, 0.18 * w, 1e-3);
    EXPECT_EQ(o.out.velocity_source, WMR_VEL_DRIVE);
    EXPECT_EQ(o.out.run_state, WMR_RUN_IDLE); // odometry runs before START
}

TEST(Odometry, ArcMatchesCircle)
{
    Odo o;
    o.cycle(0, 0);
    const double R = 0.18, la = 0.8;
    const double v = 0.5, wz = 0.25; // radius 2 m, left turn
    const double w0 = (v + la * wz) / R, w1 = (v - la * wz) / R; // (2-7)
    const double T = 6.0;
    for (int k = 0; k < 6000; ++k) {
        o.cycle(w0, w1);
    }
    const double th = wz * T, rad = v / wz;
    // centre of the circle at (-rad, 0) for a left turn from theta = 0 heading +y
    const double x = -rad + rad * std::cos(th), y = rad * std::sin(th);
    EXPECT_NEAR(o.out.est_pose_f[2], th, 1e-4);
    EXPECT_NEAR(o.out.est_pose_f[0], x, 1e-4);
    EXPECT_NEAR(o.out.est_pose_f[1], y, 1e-4);
    EXPECT_NEAR(o.out.est_w_rad_s, wz, 1e-3);
    // the same as H1's exact arc integration of the same increments
    const double zero[3] = {0, 0, 0};
    double pose[3];
    wmr_kin_integrate_arc(zero, v * T, th, pose);
    EXPECT_NEAR(o.out.est_pose_f[0], pose[0], 1e-4);
    EXPECT_NEAR(o.out.est_pose_f[1], pose[1], 1e-4);
}

TEST(Odometry, TurnOnTheSpot)
{
    Odo o;
    o.cycle(0, 0);
    const double w = 1.0;
    for (int k = 0; k < 4000; ++k) {
        o.cycle(w, -w);
    }
    const double th = 0.18 * w / 0.8 * 4.0; // (2-11): R (w1 - w2) / (2 l_a)
    EXPECT_NEAR(o.out.est_pose_f[2], th, 1e-4);
    // the centre may wander by the quantisation of one count on either wheel
    EXPECT_NEAR(o.out.est_pose_f[0], 0.0, kCountM);
    EXPECT_NEAR(o.out.est_pose_f[1], 0.0, kCountM);
    EXPECT_NEAR(o.out.est_v_m_s, 0.0, 1e-6);
}

TEST(Odometry, EncoderWrapAroundChangesNothing)
{
    Odo a, b;
    b.offset[0] = INT32_MAX - 2000; // wraps forward within the first metres
    b.offset[1] = INT32_MIN + 1500; // and backwards: wheel 1 turns backwards here
    a.cycle(0, 0);
    b.cycle(0, 0);
    for (int k = 0; k < 2000; ++k) {
        a.cycle(3.0, -1.0);
        b.cycle(3.0, -1.0);
    }
    for (int i = 0; i < 3; ++i) {
        EXPECT_DOUBLE_EQ(a.out.est_pose_f[i], b.out.est_pose_f[i]) << i;
    }
    EXPECT_EQ(a.out.wheel_counts[0], b.out.wheel_counts[0]);
    EXPECT_EQ(b.out.fault_code, WMR_FAULT_NONE);
    EXPECT_GT(b.out.wheel_counts[0], 2000); // it did cross the wrap
}

TEST(Odometry, VelocityFromDifferencesAndPrediction)
{
    Odo o;
    o.cycle(0, 0, false);
    for (int k = 0; k < 100; ++k) {
        o.cycle(2.0, 2.0, false);
    }
    EXPECT_EQ(o.out.velocity_source, WMR_VEL_DIFFERENCE);
    EXPECT_NEAR(o.out.wheel_speed_rad_s[0], 2.0, 0.2); // one count per cycle of quantisation
    // drive 1's data missing for 5 cycles: predicted, then corrected
    const double y_before = o.out.est_pose_f[1];
    for (int k = 0; k < 5; ++k) {
        o.cycle(2.0, 2.0, false, 1);
        EXPECT_EQ(o.out.velocity_source, WMR_VEL_PREDICTED);
    }
    for (int k = 0; k < 5; ++k) {
        o.cycle(2.0, 2.0, false);
    }
    EXPECT_NEAR(o.out.est_pose_f[1] - y_before, 0.18 * 2.0 * 10 * 1e-3, 3 * kCountM);
    EXPECT_NEAR(o.out.est_pose_f[2], 0.0, 1e-4);
}

TEST(Odometry, RandomWheelSpeedsMatchReferenceIntegration)
{
    std::mt19937_64 rng(wmr_test_seed(20261213));
    std::uniform_real_distribution<double> U(-8.0, 8.0);
    Odo o;
    o.cycle(0, 0);
    double pose[3] = {0, 0, 0};
    const double R = 0.18, la = 0.8;
    for (int seg = 0; seg < 20; ++seg) {
        const double w0 = U(rng), w1 = U(rng);
        for (int k = 0; k < 200; ++k) {
            o.cycle(w0, w1);
        }
        double next[3];
        wmr_kin_integrate_arc(pose, R * (w0 + w1) / 2 * 0.2, R * (w0 - w1) / (2 * la) * 0.2, next);
        for (int i = 0; i < 3; ++i) {
            pose[i] = next[i];
        }
    }
    EXPECT_NEAR(o.out.est_pose_f[0], pose[0], 2e-4);
    EXPECT_NEAR(o.out.est_pose_f[1], pose[1], 2e-4);
    EXPECT_NEAR(o.out.est_pose_f[2], pose[2], 2e-4);
}

} // namespace
