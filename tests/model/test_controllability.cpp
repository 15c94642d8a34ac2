/* Controllability check (firmware/src/core/controllability.c): what the
 * numerical Lie-bracket check finds at the body centre and at the controlled
 * point, compared with the paper's section 2.3 (docs/kinematics.md). */
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <random>

#include "wmr_test_seed.h"

extern "C" {
#include "wmr/config.h"
#include "wmr/controllability.h"
#include "wmr/kinematics.h"
}

namespace {

wmr_robot table1()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p.robot;
}

/* The columns of (2-13) exactly as printed: both columns carry
 * (l_b cos th - l_a sin th, l_b sin th + l_a cos th) in rows 1-2. */
struct printed_ctx {
    double r, la, lb;
    int column;
};

void printed_2_13(const void *ctx, const double q[3], double out[3])
{
    const printed_ctx *c = static_cast<const printed_ctx *>(ctx);
    const double k = c->r / (2.0 * c->la);
    const double th = q[2];
    out[0] = k * (c->lb * std::cos(th) - c->la * std::sin(th));
    out[1] = k * (c->lb * std::sin(th) + c->la * std::cos(th));
    out[2] = (c->column == 0) ? k : -k;
}

} // namespace

TEST(Controllability, BodyCentreIsControllableButNotDecoupled)
{
    const wmr_robot r = table1();
    const double R = r.wheel_radius_m;
    const double la = r.half_width_m;
    for (double th : {0.0, 0.4, M_PI / 2.0, 2.5, -1.9}) {
        wmr_controllability c;
        ASSERT_EQ(wmr_controllability_check(&r, 0.0, th, &c), 0);
        std::printf("l_b = 0, theta = %+.3f: [f1,f2] = (%+.12f, %+.12f, %+.3g), lie rank %d "
                    "(measure %.3f), decoupling rank %d (det %.3g)\n",
                    th, c.bracket[0], c.bracket[1], c.bracket[2], c.lie_rank, c.lie_measure, c.decoupling_rank,
                    c.decoupling_det);
        /* the paper prints [f1, f2] = 0 and rank 2 here; the check finds: */
        const double k = R * R / (2.0 * la);
        EXPECT_NEAR(c.bracket[0], -k * std::cos(th), 1e-9);
        EXPECT_NEAR(c.bracket[1], -k * std::sin(th), 1e-9);
        EXPECT_NEAR(c.bracket[2], 0.0, 1e-9);
        EXPECT_EQ(c.fields_rank, 2);
        EXPECT_EQ(c.lie_rank, 3) << "the body centre is controllable (the paper says rank 2)";
        EXPECT_GT(c.lie_measure, 0.1);
        EXPECT_EQ(c.decoupling_rank, 1) << "the centre cannot be driven sideways";
        EXPECT_NEAR(c.decoupling_det, 0.0, 1e-15);
    }
}

TEST(Controllability, ControlledPointIsControllableAndDecoupled)
{
    const wmr_robot r = table1();
    const double R = r.wheel_radius_m;
    const double la = r.half_width_m;
    std::mt19937_64 rng(wmr_test_seed(0x2013u));
    std::uniform_real_distribution<double> lbs(0.01, 2.0);
    std::uniform_real_distribution<double> ths(-M_PI, M_PI);
    for (int i = 0; i < 200; ++i) {
        const double lb = (i == 0) ? r.half_length_m : lbs(rng); /* Table 1: l_b = 0.8 m */
        const double th = ths(rng);
        wmr_controllability c;
        ASSERT_EQ(wmr_controllability_check(&r, lb, th, &c), 0);
        if (i == 0) {
            std::printf("l_b = %.2f, theta = %+.3f: [f1,f2] = (%+.12f, %+.12f, %+.3g), lie rank "
                        "%d, decoupling rank %d (det %.6f)\n",
                        lb, th, c.bracket[0], c.bracket[1], c.bracket[2], c.lie_rank, c.decoupling_rank,
                        c.decoupling_det);
        }
        /* the same bracket as at the centre: the l_b terms cancel */
        const double k = R * R / (2.0 * la);
        EXPECT_NEAR(c.bracket[0], -k * std::cos(th), 1e-9);
        EXPECT_NEAR(c.bracket[1], -k * std::sin(th), 1e-9);
        EXPECT_NEAR(c.bracket[2], 0.0, 1e-9);
        EXPECT_EQ(c.lie_rank, 3);
        EXPECT_EQ(c.decoupling_rank, 2);
        EXPECT_NEAR(c.decoupling_det, -lb * R * R / (2.0 * la), 1e-14);
    }
}

TEST(Controllability, PaperPrintedTwoThirteenBracket)
{
    /* The printed (2-13) columns, bracketed numerically, give
     * 2 k^2 [-l_b sin th - l_a cos th, l_b cos th - l_a sin th, 0], k = R/(2 l_a):
     * at l_b = 0 that is k^2 times the paper's printed [-2 l_a cos, -2 l_a sin, 0],
     * i.e. the paper's value is the body-centre bracket without the factor k^2. */
    const wmr_robot r = table1();
    const double R = r.wheel_radius_m;
    const double la = r.half_width_m;
    const double k = R / (2.0 * la);
    for (double lb : {0.0, 0.8}) {
        for (double th : {0.0, 1.0, -2.0}) {
            const printed_ctx c1{R, la, lb, 0};
            const printed_ctx c2{R, la, lb, 1};
            const double q[3] = {0.0, 0.0, th};
            double b[3];
            ASSERT_EQ(wmr_lie_bracket(printed_2_13, &c1, printed_2_13, &c2, q, 1e-5, b), 0);
            EXPECT_NEAR(b[0], 2 * k * k * (-lb * std::sin(th) - la * std::cos(th)), 1e-9);
            EXPECT_NEAR(b[1], 2 * k * k * (lb * std::cos(th) - la * std::sin(th)), 1e-9);
            EXPECT_NEAR(b[2], 0.0, 1e-9);
            if (lb < 0.5) { /* the l_b = 0 case */
                EXPECT_NEAR(b[0] / (k * k), -2.0 * la * std::cos(th), 1e-7);
                EXPECT_NEAR(b[1] / (k * k), -2.0 * la * std::sin(th), 1e-7);
            }
        }
    }
}

TEST(Controllability, RankHelpersAreScaleAware)
{
    const double e0[3] = {1, 0, 0};
    const double e1[3] = {0, 1, 0};
    const double e2[3] = {0, 0, 1};
    const double dep[3] = {1, 1, 0};
    const double zero[3] = {0, 0, 0};
    double m = -1.0;
    EXPECT_EQ(wmr_rank3(e0, e1, e2, 1e-6, &m), 3);
    EXPECT_NEAR(m, 1.0, 1e-15);
    EXPECT_EQ(wmr_rank3(e0, e1, dep, 1e-6, &m), 2);
    EXPECT_EQ(wmr_rank3(e0, zero, e0, 1e-6, &m), 1);
    EXPECT_EQ(wmr_rank3(zero, zero, zero, 1e-6, &m), 0);
    /* tiny but independent columns keep rank 3: the test is relative */
    const double t0[3] = {1e-9, 0, 0};
    const double t1[3] = {0, 1e-9, 0};
    const double t2[3] = {0, 0, 1e-9};
    EXPECT_EQ(wmr_rank3(t0, t1, t2, 1e-6, &m), 3);
    /* a column 1e-12 of the others counts as zero */
    const double big0[3] = {1, 0, 0};
    const double big1[3] = {0, 1, 0};
    EXPECT_EQ(wmr_rank3(big0, big1, t2, 1e-2, &m), 2);
    const double a[4] = {1, 2, 2, 4};
    const double b[4] = {1e-8, 0, 0, 1e-8};
    EXPECT_EQ(wmr_rank2x2(a, 1e-6, &m), 1);
    EXPECT_EQ(wmr_rank2x2(b, 1e-6, &m), 2);
    const double z[4] = {0, 0, 0, 0};
    EXPECT_EQ(wmr_rank2x2(z, 1e-6, &m), 0);
}

TEST(Controllability, RejectsBadInput)
{
    wmr_robot r = table1();
    wmr_controllability c;
    c.lie_rank = -7;
    EXPECT_EQ(wmr_controllability_check(&r, -0.1, 0.0, &c), -EINVAL);
    EXPECT_EQ(wmr_controllability_check(&r, NAN, 0.0, &c), -EINVAL);
    r.half_width_m = 0.0;
    EXPECT_EQ(wmr_controllability_check(&r, 0.5, 0.0, &c), -EINVAL);
    EXPECT_EQ(c.lie_rank, -7);
    double out[3] = {9, 9, 9};
    const double q[3] = {0, 0, 0};
    EXPECT_EQ(wmr_lie_bracket(printed_2_13, nullptr, printed_2_13, nullptr, q, 0.0, out), -EINVAL);
    EXPECT_EQ(out[0], 9.0);
}
