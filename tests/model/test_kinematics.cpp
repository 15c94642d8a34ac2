/* Kinematics (firmware/src/core/kinematics.c): inverse/forward round trips on
 * random inputs (seed printed), the v_x column of (2-7), frame signs, the
 * controlled point (2-13) and its decoupling inverse, arc integration vs. a
 * fine Euler integration. */
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <random>

#include "wmr_test_seed.h"

extern "C" {
#include "wmr/config.h"
#include "wmr/kinematics.h"
}

namespace {

class Kinematics : public ::testing::Test {
protected:
    void SetUp() override
    {
        wmr_config_defaults(&p_);
        rng_.seed(wmr_test_seed(0x2007u));
    }
    double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
    wmr_params p_{};
    std::mt19937_64 rng_;
};

} // namespace

TEST_F(Kinematics, ForwardOfInverseIsIdentityForNonholonomicVelocities)
{
    for (int i = 0; i < 10000; ++i) {
        const double v[3] = {0.0, uni(-3.0, 3.0), uni(-4.0, 4.0)};
        double w[2];
        double back[3];
        wmr_kin_inverse(&p_.robot, v, w);
        wmr_kin_forward(&p_.robot, w, back);
        EXPECT_NEAR(back[0], 0.0, 1e-12);
        EXPECT_NEAR(back[1], v[1], 1e-12);
        EXPECT_NEAR(back[2], v[2], 1e-12);
    }
}

TEST_F(Kinematics, InverseOfForwardIsIdentity)
{
    for (int i = 0; i < 10000; ++i) {
        const double w[2] = {uni(-40.0, 40.0), uni(-40.0, 40.0)};
        double v[3];
        double back[2];
        wmr_kin_forward(&p_.robot, w, v);
        EXPECT_EQ(v[0], 0.0);
        wmr_kin_inverse(&p_.robot, v, back);
        EXPECT_NEAR(back[0], w[0], 1e-12 * 40.0);
        EXPECT_NEAR(back[1], w[1], 1e-12 * 40.0);
    }
}

TEST_F(Kinematics, PrintedVxColumnReadsAsYawRate)
{
    /* (2-7) as printed maps v_x to +1/R on wheel 0 and -1/R on wheel 1: a
     * lateral velocity, which the wheels cannot produce, comes back through
     * (2-11) as an extra yaw rate v_x / l_a, and v_x itself is lost. */
    const double la = p_.robot.half_width_m;
    const double r = p_.robot.wheel_radius_m;
    for (int i = 0; i < 1000; ++i) {
        const double v[3] = {uni(-1.0, 1.0), uni(-2.0, 2.0), uni(-2.0, 2.0)};
        double w[2];
        double back[3];
        wmr_kin_inverse(&p_.robot, v, w);
        EXPECT_NEAR(w[0], (v[0] + v[1] + la * v[2]) / r, 1e-12);
        EXPECT_NEAR(w[1], (-v[0] + v[1] - la * v[2]) / r, 1e-12);
        wmr_kin_forward(&p_.robot, w, back);
        EXPECT_EQ(back[0], 0.0);
        EXPECT_NEAR(back[1], v[1], 1e-12);
        EXPECT_NEAR(back[2], v[2] + v[0] / la, 1e-12);
    }
}

TEST_F(Kinematics, FrameSigns)
{
    /* forward at theta = 0 moves along +y of F */
    double vf[3];
    const double fwd[3] = {0.0, 1.0, 0.0};
    wmr_kin_body_to_f(0.0, fwd, vf);
    EXPECT_NEAR(vf[0], 0.0, 1e-15);
    EXPECT_NEAR(vf[1], 1.0, 1e-15);
    /* at theta = 90 deg (CCW) forward is -x of F: direction (-sin th, cos th) */
    wmr_kin_body_to_f(M_PI / 2.0, fwd, vf);
    EXPECT_NEAR(vf[0], -1.0, 1e-15);
    EXPECT_NEAR(vf[1], 0.0, 1e-15);
    /* body x is to the right: at theta = 0 it is +x of F */
    const double right[3] = {1.0, 0.0, 0.0};
    wmr_kin_body_to_f(0.0, right, vf);
    EXPECT_NEAR(vf[0], 1.0, 1e-15);
    /* a left turn (w_z > 0) spins the right wheel (index 0) faster */
    const double turn[3] = {0.0, 0.5, 0.3};
    double w[2];
    wmr_kin_inverse(&p_.robot, turn, w);
    EXPECT_GT(w[0], w[1]);
    /* B <-> F round trip, any velocity */
    for (int i = 0; i < 1000; ++i) {
        const double th = uni(-10.0, 10.0);
        const double vb[3] = {uni(-1, 1), uni(-1, 1), uni(-1, 1)};
        double f[3];
        double b[3];
        wmr_kin_body_to_f(th, vb, f);
        wmr_kin_f_to_body(th, f, b);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(b[k], vb[k], 1e-14);
        /* (2-12) with v_x = 0 */
        const double vb0[3] = {0.0, vb[1], vb[2]};
        wmr_kin_body_to_f(th, vb0, f);
        EXPECT_NEAR(f[0], -std::sin(th) * vb[1], 1e-15);
        EXPECT_NEAR(f[1], std::cos(th) * vb[1], 1e-15);
        EXPECT_EQ(f[2], vb[2]);
    }
}

TEST_F(Kinematics, InputFieldsAtCentreAreThePrintedTwoTwelve)
{
    const double r = p_.robot.wheel_radius_m;
    const double la = p_.robot.half_width_m;
    for (int i = 0; i < 100; ++i) {
        const double th = uni(-4.0, 4.0);
        double f1[3];
        double f2[3];
        wmr_kin_input_fields(&p_.robot, 0.0, th, f1, f2);
        const double k = r / (2.0 * la);
        EXPECT_NEAR(f1[0], -k * la * std::sin(th), 1e-15);
        EXPECT_NEAR(f1[1], k * la * std::cos(th), 1e-15);
        EXPECT_NEAR(f1[2], k, 1e-15);
        EXPECT_NEAR(f2[0], -k * la * std::sin(th), 1e-15);
        EXPECT_NEAR(f2[1], k * la * std::cos(th), 1e-15);
        EXPECT_NEAR(f2[2], -k, 1e-15);
        /* and f1 w0 + f2 w1 equals FK then B->F */
        const double w[2] = {uni(-5, 5), uni(-5, 5)};
        double vb[3];
        double vf[3];
        wmr_kin_forward(&p_.robot, w, vb);
        wmr_kin_body_to_f(th, vb, vf);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(f1[c] * w[0] + f2[c] * w[1], vf[c], 1e-13);
        /* for l_b > 0 the fields move the point: f1 w0 + f2 w1 = (pdot, thdot) */
        const double lb = uni(0.1, 1.5);
        wmr_kin_input_fields(&p_.robot, lb, th, f1, f2);
        double pd[2];
        wmr_kin_point_velocity(lb, th, vb[1], vb[2], pd);
        EXPECT_NEAR(f1[0] * w[0] + f2[0] * w[1], pd[0], 1e-13);
        EXPECT_NEAR(f1[1] * w[0] + f2[1] * w[1], pd[1], 1e-13);
        EXPECT_NEAR(f1[2] * w[0] + f2[2] * w[1], vb[2], 1e-13);
    }
}

TEST_F(Kinematics, PointVelocityAndAccelerationAreTimeDerivatives)
{
    const double h = 1e-5;
    for (int i = 0; i < 500; ++i) {
        const double lb = uni(0.05, 1.5);
        const double pose[3] = {uni(-5, 5), uni(-5, 5), uni(-4, 4)};
        const double v = uni(-2, 2);
        const double w = uni(-2, 2);
        const double vd = uni(-3, 3);
        const double wd = uni(-3, 3);
        /* d/dt p(pose(t)), pose' = (-sin th v, cos th v, w) */
        const double pd_pose[3] = {-std::sin(pose[2]) * v, std::cos(pose[2]) * v, w};
        double pp[3];
        double pm[3];
        for (int k = 0; k < 3; ++k) {
            pp[k] = pose[k] + h * pd_pose[k];
            pm[k] = pose[k] - h * pd_pose[k];
        }
        double a[2];
        double b[2];
        wmr_kin_point_position(lb, pp, a);
        wmr_kin_point_position(lb, pm, b);
        double pdot[2];
        wmr_kin_point_velocity(lb, pose[2], v, w, pdot);
        EXPECT_NEAR((a[0] - b[0]) / (2 * h), pdot[0], 1e-8);
        EXPECT_NEAR((a[1] - b[1]) / (2 * h), pdot[1], 1e-8);
        /* d/dt pdot(theta(t), v(t), w(t)) */
        wmr_kin_point_velocity(lb, pose[2] + h * w, v + h * vd, w + h * wd, a);
        wmr_kin_point_velocity(lb, pose[2] - h * w, v - h * vd, w - h * wd, b);
        double pdd[2];
        wmr_kin_point_acceleration(lb, pose[2], v, w, vd, wd, pdd);
        EXPECT_NEAR((a[0] - b[0]) / (2 * h), pdd[0], 1e-7);
        EXPECT_NEAR((a[1] - b[1]) / (2 * h), pdd[1], 1e-7);
        /* the decoupling inverse gives the body accelerations back */
        double vd2 = 0.0;
        double wd2 = 0.0;
        ASSERT_EQ(wmr_kin_point_accel_to_body(lb, pose[2], v, w, pdd, &vd2, &wd2), 0);
        EXPECT_NEAR(vd2, vd, 1e-12);
        EXPECT_NEAR(wd2, wd, 1e-11);
        double v2 = 0.0;
        double w2 = 0.0;
        ASSERT_EQ(wmr_kin_point_vel_to_body(lb, pose[2], pdot, &v2, &w2), 0);
        EXPECT_NEAR(v2, v, 1e-12);
        EXPECT_NEAR(w2, w, 1e-11);
        /* det A = l_b */
        double m[2][2];
        wmr_kin_decoupling_matrix(lb, pose[2], m);
        EXPECT_NEAR(m[0][0] * m[1][1] - m[0][1] * m[1][0], lb, 1e-14);
    }
}

TEST_F(Kinematics, PointWheelJacobian)
{
    const double r = p_.robot.wheel_radius_m;
    const double la = p_.robot.half_width_m;
    for (int i = 0; i < 200; ++i) {
        const double lb = uni(0.0, 1.5);
        const double th = uni(-4, 4);
        double j[2][2];
        wmr_kin_point_wheel_jacobian(&p_.robot, lb, th, j);
        EXPECT_NEAR(j[0][0] * j[1][1] - j[0][1] * j[1][0], -lb * r * r / (2.0 * la), 1e-14);
        const double w[2] = {uni(-5, 5), uni(-5, 5)};
        double vb[3];
        double pd[2];
        wmr_kin_forward(&p_.robot, w, vb);
        wmr_kin_point_velocity(lb, th, vb[1], vb[2], pd);
        EXPECT_NEAR(j[0][0] * w[0] + j[0][1] * w[1], pd[0], 1e-13);
        EXPECT_NEAR(j[1][0] * w[0] + j[1][1] * w[1], pd[1], 1e-13);
    }
}

TEST_F(Kinematics, NoDecouplingInverseAtTheCentre)
{
    const double pdd[2] = {0.1, 0.2};
    double vd = 123.0;
    double wd = 456.0;
    EXPECT_EQ(wmr_kin_point_accel_to_body(0.0, 0.3, 1.0, 0.2, pdd, &vd, &wd), -EDOM);
    EXPECT_EQ(wmr_kin_point_accel_to_body(-0.5, 0.3, 1.0, 0.2, pdd, &vd, &wd), -EDOM);
    EXPECT_EQ(wmr_kin_point_accel_to_body(NAN, 0.3, 1.0, 0.2, pdd, &vd, &wd), -EDOM);
    EXPECT_EQ(wmr_kin_point_vel_to_body(0.0, 0.3, pdd, &vd, &wd), -EDOM);
    EXPECT_EQ(vd, 123.0);
    EXPECT_EQ(wd, 456.0);
}

TEST_F(Kinematics, ArcIntegrationMatchesFineEuler)
{
    const int steps = 200000;
    for (int i = 0; i < 40; ++i) {
        const double pose[3] = {uni(-3, 3), uni(-3, 3), uni(-4, 4)};
        const double ds = uni(-2.0, 2.0);
        double dth = uni(-3.0, 3.0);
        if (i == 0)
            dth = 0.0;
        if (i == 1)
            dth = 1e-12;
        if (i == 2)
            dth = -1e-7;
        double exact[3];
        wmr_kin_integrate_arc(pose, ds, dth, exact);
        double e[3] = {pose[0], pose[1], pose[2]};
        const double hs = ds / steps;
        const double ht = dth / steps;
        for (int k = 0; k < steps; ++k) { /* explicit Euler, first order */
            e[0] += -std::sin(e[2]) * hs;
            e[1] += std::cos(e[2]) * hs;
            e[2] += ht;
        }
        /* Euler's error is ~ |ds| |dth| / (2 steps) */
        const double tol = 1e-10 + std::fabs(ds) * std::fabs(dth) / steps; /* + rounding of 2e5 sums */
        EXPECT_NEAR(exact[0], e[0], tol) << "ds " << ds << " dth " << dth;
        EXPECT_NEAR(exact[1], e[1], tol) << "ds " << ds << " dth " << dth;
        EXPECT_NEAR(exact[2], pose[2] + dth, 1e-15);
    }
}

TEST_F(Kinematics, ArcStraightLimitAndFullCircle)
{
    const double pose[3] = {1.0, 2.0, 0.7};
    double straight[3];
    double nearly[3];
    wmr_kin_integrate_arc(pose, 1.5, 0.0, straight);
    EXPECT_NEAR(straight[0], 1.0 - 1.5 * std::sin(0.7), 1e-15);
    EXPECT_NEAR(straight[1], 2.0 + 1.5 * std::cos(0.7), 1e-15);
    wmr_kin_integrate_arc(pose, 1.5, 1e-300, nearly); /* no division by (almost) zero */
    EXPECT_NEAR(nearly[0], straight[0], 1e-15);
    EXPECT_NEAR(nearly[1], straight[1], 1e-15);
    /* the series and the quotient agree across the switch at |dth/2| = 1e-3 */
    double below[3];
    double above[3];
    wmr_kin_integrate_arc(pose, 1.5, 2e-3 * (1.0 - 1e-12), below);
    wmr_kin_integrate_arc(pose, 1.5, 2e-3 * (1.0 + 1e-12), above);
    EXPECT_NEAR(below[0], above[0], 1e-14);
    EXPECT_NEAR(below[1], above[1], 1e-14);
    /* a full circle returns to the start */
    double full[3];
    wmr_kin_integrate_arc(pose, 2.0 * M_PI * 0.9, 2.0 * M_PI, full);
    EXPECT_NEAR(full[0], pose[0], 1e-14);
    EXPECT_NEAR(full[1], pose[1], 1e-14);
    /* in place */
    double q[3] = {pose[0], pose[1], pose[2]};
    wmr_kin_integrate_arc(q, 1.5, 0.0, q);
    EXPECT_EQ(q[0], straight[0]);
    EXPECT_EQ(q[1], straight[1]);
}

TEST_F(Kinematics, DeadReckoningOfConstantWheelRates)
{
    /* 1000 steps of constant wheel increments = one arc of the summed increments */
    const double dphi[2] = {0.021, 0.013};
    double pose[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < 1000; ++k)
        wmr_kin_dead_reckon(&p_.robot, pose, dphi, pose);
    const double total[2] = {1000 * dphi[0], 1000 * dphi[1]};
    double once[3];
    const double start[3] = {0.0, 0.0, 0.0};
    wmr_kin_dead_reckon(&p_.robot, start, total, once);
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(pose[c], once[c], 1e-12);
    /* a left turn: theta grows, x goes negative */
    EXPECT_GT(once[2], 0.0);
    EXPECT_LT(once[0], 0.0);
    EXPECT_GT(once[1], 0.0);
}

TEST_F(Kinematics, WrapPi)
{
    EXPECT_NEAR(wmr_kin_wrap_pi(3.0 * M_PI), M_PI, 1e-12);
    EXPECT_NEAR(wmr_kin_wrap_pi(-M_PI), M_PI, 1e-15);
    EXPECT_NEAR(wmr_kin_wrap_pi(0.5), 0.5, 1e-15);
    EXPECT_NEAR(wmr_kin_wrap_pi(-7.0), -7.0 + 2.0 * M_PI, 1e-14);
    for (int i = 0; i < 1000; ++i) {
        const double a = uni(-100, 100);
        const double w = wmr_kin_wrap_pi(a);
        EXPECT_GT(w, -M_PI);
        EXPECT_LE(w, M_PI);
        EXPECT_NEAR(std::remainder(a - w, 2.0 * M_PI), 0.0, 1e-12);
    }
    EXPECT_TRUE(std::isnan(wmr_kin_wrap_pi(NAN)));
}
