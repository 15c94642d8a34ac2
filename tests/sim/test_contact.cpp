/* The slipping plant's contact mechanics (sim/include/wmr/contact.hpp) alone:
 * the normal-force split, the friction solve's Coulomb conditions and the
 * least friction the axle needs, against their definitions. */
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>

#include "wmr/contact.hpp"
#include "wmr_test_seed.h"

namespace c = wmr::sim::contact;

namespace {

constexpr double kLa = 0.8, kLc = 0.8, kW = 1200.0;
const double kX[4] = {kLa, -kLa, 0.0, 0.0}, kY[4] = {0.0, 0.0, kLc, -kLc};

void expect_equilibrium(const c::Support &s, double roll, double pitch)
{
    double sum = 0.0, mx = 0.0, my = 0.0;
    for (int k = 0; k < 4; ++k) {
        EXPECT_GE(s.n[static_cast<size_t>(k)], 0.0) << "contact " << k;
        sum += s.n[static_cast<size_t>(k)];
        mx += kX[k] * s.n[static_cast<size_t>(k)];
        my += kY[k] * s.n[static_cast<size_t>(k)];
    }
    EXPECT_NEAR(sum, kW, 1e-9);
    EXPECT_NEAR(mx, roll, 1e-9);
    EXPECT_NEAR(my, pitch, 1e-9);
}

/* s = s_free + h D f */
void slip_after(double h, const c::Delassus &d, const double s_free[4], const double f[4], double s[4])
{
    s[0] = s_free[0] + h * d.d_lat * (f[0] + f[2]);
    s[2] = s_free[2] + h * d.d_lat * (f[0] + f[2]);
    s[1] = s_free[1] + h * (d.d_lon * f[1] + d.d_cross * f[3]);
    s[3] = s_free[3] + h * (d.d_cross * f[1] + d.d_lon * f[3]);
}

} /* namespace */

TEST(Contact, SupportSharesTheWeightAndCarriesTheMoments)
{
    const c::Support st = c::support(kW, 0.0, 0.0, kLa, kLc);
    for (double n : st.n) {
        EXPECT_DOUBLE_EQ(n, kW / 4.0);
    }
    EXPECT_EQ(st.lifted, -1);
    EXPECT_FALSE(st.tipped);
    const c::Support turn = c::support(kW, 150.0, -90.0, kLa, kLc);
    expect_equilibrium(turn, 150.0, -90.0);
    EXPECT_GT(turn.n[0], turn.n[1]); /* the roll moment loads the right wheel */
    EXPECT_GT(turn.n[3], turn.n[2]); /* a negative pitch moment the rear caster */
    EXPECT_EQ(turn.lifted, -1);
}

TEST(Contact, OneContactLiftsInsideTheRhombusAndTheRobotTipsOutside)
{
    /* the left wheel's four-contact share is 300 - 500 / 1.6 < 0 */
    const c::Support lift = c::support(kW, 500.0, 100.0, kLa, kLc);
    EXPECT_EQ(lift.lifted, 1);
    EXPECT_FALSE(lift.tipped);
    EXPECT_LT(lift.min_raw_n, 0.0);
    EXPECT_DOUBLE_EQ(lift.n[1], 0.0);
    expect_equilibrium(lift, 500.0, 100.0);
    const c::Support front = c::support(kW, -50.0, -600.0, kLa, kLc);
    EXPECT_EQ(front.lifted, 2);
    expect_equilibrium(front, -50.0, -600.0);
    /* |x| / l_a + |y| / l_c of the centre of pressure: (700 + 300) / 0.8 / 1200 > 1 */
    const c::Support tip = c::support(kW, 700.0, 300.0, kLa, kLc);
    EXPECT_TRUE(tip.tipped);
    const c::Support edge = c::support(kW, 0.5 * kW * kLa - 1e-6, 0.5 * kW * kLc - 1e-6, kLa, kLc);
    EXPECT_FALSE(edge.tipped);
}

TEST(Contact, FrictionSticksInsideTheCirclesAndSlidesAgainstTheSlipOnThem)
{
    const uint64_t seed = wmr_test_seed(20031208u);
    std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const c::Delassus d{1.0 / 124.0, 1.0 / 124.0 + 0.64 / 53.4 + 0.0324 / 0.0251, 1.0 / 124.0 - 0.64 / 53.4};
    const double h = 5e-4;
    int sticks = 0, slides = 0;
    for (int trial = 0; trial < 2000; ++trial) {
        const double s_free[4] = {0.003 * u(rng), 0.25 * u(rng), 0.0, 0.25 * u(rng)};
        double sf[4] = {s_free[0], s_free[1], s_free[0], s_free[3]}; /* both lateral slips are B's */
        const double lim[2] = {250.0 * (1.0 + 0.5 * u(rng)), 250.0 * (1.0 + 0.5 * u(rng))};
        double f[4] = {0.0, 0.0, 0.0, 0.0};
        const int sweeps = c::solve_friction(h, d, sf, lim, f);
        EXPECT_LT(sweeps, 60) << "trial " << trial << " did not converge";
        double s[4];
        slip_after(h, d, sf, f, s);
        for (unsigned i = 0; i < 2u; ++i) {
            const double fn = std::hypot(f[2 * i], f[2 * i + 1]), sn = std::hypot(s[2 * i], s[2 * i + 1]);
            ASSERT_LE(fn, lim[i] * (1.0 + 1e-12)) << "trial " << trial << " wheel " << i;
            if (sn > 1e-7) { /* sliding: on the circle, against the slip */
                ++slides;
                EXPECT_NEAR(fn, lim[i], 1e-9 * lim[i]) << "trial " << trial << " wheel " << i;
                EXPECT_NEAR((f[2 * i] * s[2 * i] + f[2 * i + 1] * s[2 * i + 1]) / (fn * sn), -1.0, 1e-6)
                    << "trial " << trial << " wheel " << i;
            } else {
                ++sticks;
            }
        }
    }
    std::printf("wheel-steps: %d stick, %d slide\n", sticks, slides);
    EXPECT_GT(sticks, 200);
    EXPECT_GT(slides, 200);
}

TEST(Contact, LeastFrictionUsedIsTheBestLateralSplit)
{
    const uint64_t seed = wmr_test_seed(42u);
    std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 500; ++trial) {
        const double fx = 200.0 * u(rng);
        const double f[4] = {fx * 0.5 * (1.0 + u(rng)), 150.0 * u(rng), 0.0, 150.0 * u(rng)};
        double g[4] = {f[0], f[1], fx - f[0], f[3]};
        const double n[2] = {300.0 + 200.0 * u(rng), 300.0 + 200.0 * u(rng)};
        const std::array<double, 2> best = c::least_friction_used(g, n);
        double brute = 1e300;
        for (int k = 0; k <= 20000; ++k) { /* every split on a fine grid */
            const double t = fx * k / 20000.0;
            brute = std::fmin(brute, std::fmax(std::hypot(t, f[1]) / n[0], std::hypot(fx - t, f[3]) / n[1]));
        }
        const double got = std::fmax(best[0], best[1]);
        EXPECT_LE(got, brute + 1e-12) << "trial " << trial;
        EXPECT_GE(got, brute - 2e-4 * brute) << "trial " << trial;
    }
    const double lone[4] = {30.0, 40.0, 50.0, 10.0};
    const double n_lone[2] = {0.0, 400.0};
    const std::array<double, 2> l = c::least_friction_used(lone, n_lone);
    EXPECT_DOUBLE_EQ(l[0], 0.0);
    EXPECT_NEAR(l[1], std::hypot(80.0, 10.0) / 400.0, 1e-15);
}
