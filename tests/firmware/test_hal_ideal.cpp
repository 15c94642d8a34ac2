// The in-process ideal plant behind the HAL ops: Newton's law with the
// effective inertia, encoder counts and drive velocity consistent with the
// motion, wrap-around, quick stop, fault injection.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_loop.hpp"

namespace {

wmr_params frictionless()
{
    wmr_params p = default_params();
    p.robot.coulomb_nm = 0.0;
    p.robot.viscous_kg_s = 0.0;
    p.robot.rolling_coeff = 0.0;
    return p;
}

TEST(HalIdeal, EqualTorquesAccelerateAsFEqualsMa)
{
    const wmr_params p = frictionless();
    const double pose[3] = {0, 0, 0};
    wmr_hal_ideal h;
    wmr_hal_ideal_init(&h, &p, pose, 1e-3);
    const wmr_hal_ops *ops = wmr_hal_ideal_ops();
    ASSERT_EQ(ops->start(&h, &p), 0);
    const wmr_hal_command cmd = {{2.0, 2.0}, 0};
    wmr_hal_feedback fb;
    for (int k = 0; k <= 1000; ++k) { // 1000 advances of 1 ms
        ASSERT_EQ(ops->read(&h, &fb, 0), 2);
        ASSERT_EQ(ops->write(&h, &cmd), 0);
    }
    const double a = 2.0 * p.robot.gear_ratio * 2.0 / p.robot.wheel_radius_m / h.model.m_eff_kg;
    EXPECT_NEAR(h.v_m_s, a * 1.0, 1e-9);
    EXPECT_NEAR(h.pose_f[1], 0.5 * a, 1e-4);
    EXPECT_NEAR(h.pose_f[0], 0.0, 1e-12);
    EXPECT_NEAR(h.w_rad_s, 0.0, 1e-12);
    // counts: distance / R x gear x counts per rev / 2 pi
    const double counts =
        0.5 * a / p.robot.wheel_radius_m * p.robot.gear_ratio * p.drive.encoder_counts_per_rev / (2.0 * M_PI);
    ops->read(&h, &fb, 0);
    EXPECT_NEAR(fb.position_counts[0], counts, 0.02 * counts);
    EXPECT_EQ(fb.fresh_mask, 3);
    EXPECT_EQ(fb.velocity_valid, 1);
}

TEST(HalIdeal, OppositeTorquesTurnOnTheSpot)
{
    const wmr_params p = frictionless();
    const double pose[3] = {0, 0, 0};
    wmr_hal_ideal h;
    wmr_hal_ideal_init(&h, &p, pose, 1e-3);
    const wmr_hal_ops *ops = wmr_hal_ideal_ops();
    ops->start(&h, &p);
    const wmr_hal_command cmd = {{1.0, -1.0}, 0};
    wmr_hal_feedback fb;
    for (int k = 0; k <= 500; ++k) {
        ops->read(&h, &fb, 0);
        ops->write(&h, &cmd);
    }
    const double wdot =
        p.robot.half_width_m * 2.0 * p.robot.gear_ratio * 1.0 / p.robot.wheel_radius_m / h.model.i_eff_kgm2;
    EXPECT_NEAR(h.w_rad_s, wdot * 0.5, 1e-9);
    EXPECT_NEAR(h.v_m_s, 0.0, 1e-12);
    EXPECT_GT(h.pose_f[2], 0.0); // wheel 0 (right) forward: left turn
}

TEST(HalIdeal, QuickStopBrakesToRestAndFaultsAreReported)
{
    const wmr_params p = default_params();
    const double pose[3] = {0, 0, 0};
    wmr_hal_ideal h;
    wmr_hal_ideal_init(&h, &p, pose, 1e-3);
    const wmr_hal_ops *ops = wmr_hal_ideal_ops();
    ops->start(&h, &p);
    h.v_m_s = 1.0;
    const wmr_hal_command qs = {{10.0, 10.0}, 1};
    wmr_hal_feedback fb;
    for (int k = 0; k < 3000; ++k) {
        ops->read(&h, &fb, 0);
        ops->write(&h, &qs);
    }
    EXPECT_NEAR(h.v_m_s, 0.0, 1e-3);
    EXPECT_EQ(fb.statusword[0] & 0x6fu, 0x07u); // quick stop active
    h.fault_flags = 0x1u;
    h.drop_mask = 0x2u;
    EXPECT_EQ(ops->read(&h, &fb, 0), 1);
    EXPECT_EQ(fb.fault_flags, 0x1u);
    EXPECT_EQ(fb.fresh_mask, 0x1u);
}

TEST(HalIdeal, CountsWrapAroundInt32)
{
    const wmr_params p = default_params();
    const double pose[3] = {0, 0, 0};
    wmr_hal_ideal h;
    wmr_hal_ideal_init(&h, &p, pose, 1e-3);
    h.count_offset[0] = INT32_MAX;
    wmr_hal_feedback fb;
    h.motor_rad[0] = 2.0 * M_PI; // one motor revolution past the offset
    wmr_hal_ideal_feedback(&h, &fb);
    EXPECT_EQ(fb.position_counts[0], static_cast<int32_t>(static_cast<uint32_t>(INT32_MAX) + 16384u));
    EXPECT_LT(fb.position_counts[0], 0);
}

} // namespace
