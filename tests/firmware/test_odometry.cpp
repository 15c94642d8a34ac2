// Dead-reckoning (Fig. 4) as its own unit, without a plan (wmr/odometry.h):
// straight lines, arcs, turns on the spot, encoder wrap-around, the velocity
// sources and the jump and velocity checks. The step's use of it (its faults)
// is in test_safety.cpp; one test here runs it through the step as well.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <random>

#include "sim_loop.hpp"
#include "wmr_test_seed.h"

extern "C" {
#include "wmr/kinematics.h"
#include "wmr/odometry.h"
}

namespace {

constexpr double kTwoPi = 6.283185307179586;

struct Odo {
    wmr_params p = default_params();
    wmr_odometry_config cfg{};
    wmr_odometry od{};
    wmr_odometry_fault last = WMR_ODOMETRY_OK;
    double dt = 1e-3;
    double counts_per_wheel_rad = 0.0;
    // Motor counts kept as exact doubles, reported rounded and wrapped.
    double motor_counts[2] = {0, 0};
    int64_t offset[2] = {0, 0};

    Odo()
    {
        counts_per_wheel_rad = p.drive.encoder_counts_per_rev * p.robot.gear_ratio / kTwoPi;
        cfg.wheel_radius_m = p.robot.wheel_radius_m;
        cfg.half_width_m = p.robot.half_width_m;
        cfg.rad_per_count = 1.0 / counts_per_wheel_rad;
        cfg.max_wheel_speed_rad_s = 20.0;
        const double zero[3] = {0, 0, 0};
        EXPECT_EQ(wmr_odometry_init(&od, zero), 0);
    }

    wmr_odometry_input input(double w0_rad_s, double w1_rad_s, bool drive_velocity, uint8_t fresh)
    {
        const double w[2] = {w0_rad_s, w1_rad_s};
        wmr_odometry_input in{};
        for (int i = 0; i < 2; ++i) {
            motor_counts[i] += w[i] * dt * counts_per_wheel_rad;
            const int64_t c = static_cast<int64_t>(std::floor(motor_counts[i])) + offset[i];
            in.position_counts[i] = static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(c) & 0xffffffffu));
            in.velocity_counts_s[i] = static_cast<int32_t>(std::lround(w[i] * counts_per_wheel_rad));
        }
        in.velocity_valid = drive_velocity ? 1 : 0;
        in.fresh_mask = fresh;
        return in;
    }

    // One update with both wheels turning at the given wheel speeds.
    void cycle(double w0_rad_s, double w1_rad_s, bool drive_velocity = true, uint8_t fresh = 3)
    {
        const wmr_odometry_input in = input(w0_rad_s, w1_rad_s, drive_velocity, fresh);
        last = wmr_odometry_update(&od, &cfg, &in, dt);
    }
};

const double kCountM = 0.18 * kTwoPi / (16384.0 * 4.0); // ground metres per motor count

TEST(Odometry, StraightLine)
{
    Odo o;
    o.cycle(0, 0);        // baseline counts
    const double w = 2.0; // rad/s wheel -> 0.36 m/s
    for (int k = 0; k < 3000; ++k) {
        o.cycle(w, w);
    }
    const double d = 0.18 * w * 3.0;
    EXPECT_NEAR(o.od.pose[0], 0.0, 1e-9);
    EXPECT_NEAR(o.od.pose[1], d, 2 * kCountM);
    EXPECT_NEAR(o.od.pose[2], 0.0, 1e-9);
    EXPECT_NEAR(o.od.v_m_s, 0.18 * w, 1e-3);
    EXPECT_EQ(o.od.vel_source, WMR_VEL_DRIVE);
}

TEST(Odometry, ArcMatchesCircle)
{
    Odo o;
    o.cycle(0, 0);
    const double R = 0.18, la = 0.8;
    const double v = 0.5, wz = 0.25;                             // radius 2 m, left turn
    const double w0 = (v + la * wz) / R, w1 = (v - la * wz) / R; // (2-7)
    const double T = 6.0;
    for (int k = 0; k < 6000; ++k) {
        o.cycle(w0, w1);
    }
    const double th = wz * T, rad = v / wz;
    // centre of the circle at (-rad, 0) for a left turn from theta = 0 heading +y
    const double x = -rad + rad * std::cos(th), y = rad * std::sin(th);
    EXPECT_NEAR(o.od.pose[2], th, 1e-4);
    EXPECT_NEAR(o.od.pose[0], x, 1e-4);
    EXPECT_NEAR(o.od.pose[1], y, 1e-4);
    EXPECT_NEAR(o.od.w_rad_s, wz, 1e-3);
    // the same as wmr_kin_integrate_arc's exact arc integration of the same increments
    const double zero[3] = {0, 0, 0};
    double pose[3];
    wmr_kin_integrate_arc(zero, v * T, th, pose);
    EXPECT_NEAR(o.od.pose[0], pose[0], 1e-4);
    EXPECT_NEAR(o.od.pose[1], pose[1], 1e-4);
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
    EXPECT_NEAR(o.od.pose[2], th, 1e-4);
    // the centre may wander by the quantisation of one count on either wheel
    EXPECT_NEAR(o.od.pose[0], 0.0, kCountM);
    EXPECT_NEAR(o.od.pose[1], 0.0, kCountM);
    EXPECT_NEAR(o.od.v_m_s, 0.0, 1e-6);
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
        EXPECT_DOUBLE_EQ(a.od.pose[i], b.od.pose[i]) << i;
    }
    EXPECT_EQ(a.od.wheel_counts[0], b.od.wheel_counts[0]);
    EXPECT_EQ(b.last, WMR_ODOMETRY_OK);
    EXPECT_GT(b.od.wheel_counts[0], 2000); // it did cross the wrap
}

TEST(Odometry, VelocityFromDifferencesAndPrediction)
{
    Odo o;
    o.cycle(0, 0, false);
    for (int k = 0; k < 100; ++k) {
        o.cycle(2.0, 2.0, false);
    }
    EXPECT_EQ(o.od.vel_source, WMR_VEL_DIFFERENCE);
    EXPECT_NEAR(o.od.wheel_speed_rad_s[0], 2.0, 0.2); // one count per cycle of quantisation
    // drive 1's data missing for 5 cycles: predicted, then corrected
    const double y_before = o.od.pose[1];
    for (int k = 0; k < 5; ++k) {
        o.cycle(2.0, 2.0, false, 1);
        EXPECT_EQ(o.od.vel_source, WMR_VEL_PREDICTED);
    }
    for (int k = 0; k < 5; ++k) {
        o.cycle(2.0, 2.0, false);
    }
    EXPECT_NEAR(o.od.pose[1] - y_before, 0.18 * 2.0 * 10 * 1e-3, 3 * kCountM);
    EXPECT_NEAR(o.od.pose[2], 0.0, 1e-4);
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
    EXPECT_NEAR(o.od.pose[0], pose[0], 2e-4);
    EXPECT_NEAR(o.od.pose[1], pose[1], 2e-4);
    EXPECT_NEAR(o.od.pose[2], pose[2], 2e-4);
}

TEST(Odometry, FirstUpdateOnlyAnchorsTheCounts)
{
    Odo o;
    o.offset[0] = 123456; // whatever the drives' counts are at boot
    o.offset[1] = -98765;
    o.cycle(0, 0, true, 1); // only wheel 0: not yet anchored
    EXPECT_EQ(o.od.have_counts, 0);
    EXPECT_EQ(o.od.vel_source, WMR_VEL_NONE);
    o.cycle(0, 0);
    EXPECT_EQ(o.od.have_counts, 1);
    EXPECT_EQ(o.od.pose[1], 0.0);
    o.cycle(2.0, 2.0);
    EXPECT_GT(o.od.pose[1], 0.0);
    EXPECT_LT(o.od.pose[1], 0.18 * 2.0 * 2e-3); // one update's travel, not the boot offset
}

TEST(Odometry, EncoderJumpIsReportedAndNotIntegrated)
{
    Odo o;
    o.cycle(0, 0);
    o.cycle(1.0, 1.0);
    const double y = o.od.pose[1];
    const int64_t counts = o.od.wheel_counts[0];
    o.offset[0] += 100000; // no wheel turns this far in 1 ms at 20 rad/s (about 21 counts)
    o.cycle(1.0, 1.0);
    EXPECT_EQ(o.last, WMR_ODOMETRY_ENCODER_JUMP);
    EXPECT_EQ(o.od.wheel_counts[0], counts);
    EXPECT_LT(std::fabs(o.od.pose[1] - y), 0.18 * 1.0 * 2e-3); // at most the other wheel's half
    o.cycle(1.0, 1.0);                                         // from the new count on, it integrates again
    EXPECT_EQ(o.last, WMR_ODOMETRY_OK);
}

TEST(Odometry, MeasuredVelocityBeyondTheLimitIsReportedAndNotUsed)
{
    Odo o;
    o.cycle(0, 0);
    o.cycle(1.0, 1.0);
    wmr_odometry_input in = o.input(1.0, 1.0, true, 3);
    in.velocity_counts_s[1] = static_cast<int32_t>(std::lround(25.0 * o.counts_per_wheel_rad));
    EXPECT_EQ(wmr_odometry_update(&o.od, &o.cfg, &in, o.dt), WMR_ODOMETRY_VELOCITY_RANGE);
    EXPECT_NEAR(o.od.wheel_speed_rad_s[1], 1.0, 1e-3); // the last good speed is kept
}

TEST(Odometry, SetPoseMovesThePoseOnlyAndRefusesNonFinite)
{
    Odo o;
    o.cycle(0, 0);
    const double at[3] = {1.0, -2.0, 0.5};
    EXPECT_EQ(wmr_odometry_set_pose(&o.od, at), 0);
    o.cycle(2.0, 2.0);
    EXPECT_NEAR(o.od.pose[0], 1.0 - std::sin(0.5) * 0.18 * 2.0 * 1e-3, 2 * 0.18 * kTwoPi / (16384.0 * 4.0));
    const double bad[3] = {NAN, 0.0, 0.0};
    EXPECT_EQ(wmr_odometry_set_pose(&o.od, bad), -EINVAL);
    EXPECT_EQ(o.od.pose[2], 0.5);
}

// The step runs the same estimator, before START too.
TEST(Odometry, StepRunsItBeforeStart)
{
    wmr_params p = default_params();
    const wmr_synth_spec spec = line_spec(1.0, 10.0, 1.0, 101);
    SynthPlan sp;
    ASSERT_TRUE(sp.build(p, spec));
    wmr_step_config cfg{};
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    wmr_step_state st{};
    char err[256];
    ASSERT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
    Odo o;
    o.cfg = st.odo_cfg;
    wmr_step_outputs out{};
    for (int k = 0; k < 500; ++k) {
        wmr_step_inputs in{};
        const wmr_odometry_input e = o.input(k ? 2.0 : 0.0, k ? 1.5 : 0.0, true, 3);
        for (int i = 0; i < 2; ++i) {
            in.position_counts[i] = e.position_counts[i];
            in.velocity_counts_s[i] = e.velocity_counts_s[i];
        }
        in.velocity_valid = 1;
        in.fresh_mask = 3;
        wmr_step(&st, &cfg, &in, o.dt, &out);
        (void)wmr_odometry_update(&o.od, &o.cfg, &e, o.dt);
    }
    EXPECT_EQ(out.run_state, WMR_RUN_IDLE);
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(out.est_pose_f[i], o.od.pose[i]) << i;
    }
    EXPECT_GT(out.est_pose_f[1], 0.1);
}

} // namespace
