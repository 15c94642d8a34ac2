/* Tests of the time-optimal path parameterisation (tools/topp).
 * Optimality is checked against the brute-force reference of
 * topp_reference.hpp on a 20x finer grid; feasibility by recomputing every
 * torque from the table here, not through the library. */
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "topp_paths.hpp"
#include "topp_reference.hpp"
#include "wmr/topp.hpp"
#include "wmr_test_seed.h"

namespace tp = wmr::topp;
namespace tt = wmr::topp::testing;

namespace {

constexpr double kTau = 4.0;   /* torque-bound variant of the paper's +-30 N m */
constexpr double kSdot = 2.0;  /* m/s */
constexpr double kSddot = 3.0; /* m/s^2 */

/* Worst excess over [lo, hi] of the profile's torques at samples 0..n-2,
 * computed from the table (independent of the library). */
double worst_excess_nm(const tp::Problem &p, const tp::Result &r)
{
    const bool both = p.collocation == tp::Collocation::kBothEnds;
    const double lo = p.tau_min_nm + p.margin_nm, hi = p.tau_max_nm - p.margin_nm;
    double worst = 0.0;
    for (std::size_t k = 0; k + 1 < r.sdot_m_s.size(); ++k) {
        const double y = r.sdot_m_s[k], y1 = r.sdot_m_s[k + 1];
        const double u = (y1 * y1 - y * y) / (2.0 * p.ds_m);
        for (std::size_t i = 0; i < tp::kDrives; ++i) {
            const double tau = p.a_nm_s2_m[k][i] * u + p.b_nm_s2_m2[k][i] * y * y + p.c_nm_s_m[k][i] * y + p.d_nm[k][i];
            worst = std::max(worst, std::max(tau - hi, lo - tau));
            if (both) {
                const double tau1 = p.a_nm_s2_m[k + 1][i] * u + p.b_nm_s2_m2[k + 1][i] * y1 * y1 +
                                    p.c_nm_s_m[k + 1][i] * y1 + p.d_nm[k + 1][i];
                worst = std::max(worst, std::max(tau1 - hi, lo - tau1));
            }
        }
    }
    return worst;
}

double peak_abs_tau_nm(const tp::Problem &p, const tp::Result &r)
{
    double peak = 0.0;
    for (std::size_t k = 0; k + 1 < r.sdot_m_s.size(); ++k) {
        for (std::size_t i = 0; i < tp::kDrives; ++i) {
            peak = std::max(peak, std::fabs(tp::torque_nm(p, k, i, r.sdot_m_s[k], r.sddot_m_s2[k])));
        }
    }
    return peak;
}

void expect_basic_shape(const tp::Problem &p, const tp::Result &r)
{
    const std::size_t n = p.a_nm_s2_m.size();
    ASSERT_EQ(r.sdot_m_s.size(), n);
    ASSERT_EQ(r.sddot_m_s2.size(), n - 1);
    ASSERT_EQ(r.t_s.size(), n);
    EXPECT_DOUBLE_EQ(r.sdot_m_s.front(), p.sdot_start_m_s);
    EXPECT_DOUBLE_EQ(r.sdot_m_s.back(), p.sdot_end_m_s);
    for (std::size_t k = 0; k < n; ++k) {
        EXPECT_GE(r.sdot_m_s[k], 0.0);
        EXPECT_LE(r.sdot_m_s[k], p.sdot_max_m_s * (1.0 + 1e-12));
        if (k + 1 < n) {
            EXPECT_GT(r.t_s[k + 1], r.t_s[k]);
            EXPECT_LE(std::fabs(r.sddot_m_s2[k]), p.sddot_max_m_s2 * (1.0 + 1e-9));
        }
    }
    EXPECT_NEAR(r.duration_s, tp::profile_duration_s(p.ds_m, r.sdot_m_s), 1e-9 * r.duration_s);
    EXPECT_DOUBLE_EQ(r.duration_s, r.t_s.back());
}

/* Solve on n samples and compare with the reference on a finer grid. */
void check_optimal(const tt::Path &path, const tt::Robot &robot, std::size_t n, std::size_t fine_factor, double tau_nm,
                   double margin_nm, bool expect_torque_binds, double tight_rel = 0.005,
                   tp::Collocation collocation = tp::Collocation::kStageStart, double *midstage_nm = nullptr)
{
    tp::Problem p = tt::make_problem(robot, path, n, tau_nm, kSdot, kSddot);
    p.margin_nm = margin_nm;
    p.collocation = collocation;
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    expect_basic_shape(p, r);

    const reference::Limits lim{p.tau_min_nm + margin_nm, p.tau_max_nm - margin_nm, kSdot, kSddot};
    const reference::Profile ref = reference::solve([&](double s) { return tt::coeffs_at(robot, path, s); },
                                                    path.length_m, fine_factor * (n - 1) + 1, lim, 0.0, 0.0);
    const double rel = (r.duration_s - ref.duration_s) / ref.duration_s;
    const double excess = worst_excess_nm(p, r);
    const double peak = peak_abs_tau_nm(p, r);
    /* informative: the continuous model at the middle of each stage (x linear
     * in s, u constant), i.e. what interpolation between samples sees */
    double mid_excess = 0.0;
    for (std::size_t k = 0; k + 1 < n; ++k) {
        const tt::Coeffs c = tt::coeffs_at(robot, path, (static_cast<double>(k) + 0.5) * p.ds_m);
        const double y = std::sqrt(0.5 * (r.sdot_m_s[k] * r.sdot_m_s[k] + r.sdot_m_s[k + 1] * r.sdot_m_s[k + 1]));
        for (std::size_t i = 0; i < tp::kDrives; ++i) {
            const double tau = c.a[i] * r.sddot_m_s2[k] + c.b[i] * y * y + c.c[i] * y + c.d[i];
            mid_excess = std::max(mid_excess, std::max(tau - lim.hi_nm, lim.lo_nm - tau));
        }
    }
    if (midstage_nm != nullptr)
        *midstage_nm = mid_excess;
    std::printf("%s", collocation == tp::Collocation::kBothEnds ? "[both ends] " : "");
    std::printf("%-28s n=%zu: topp %.5f s, reference (%zux) %.5f s, diff %+.4f %%, peak |tau| %.4f N m, "
                "worst excess %.3g N m (mid-stage %.3g N m), solve %.3f ms\n",
                path.name, n, r.duration_s, fine_factor, ref.duration_s, 100.0 * rel, peak, excess, mid_excess,
                1e3 * r.solve_time_s);
    EXPECT_LT(std::fabs(rel), 0.01) << path.name; /* acceptance */
    /* tighter, for the fixed paths: their discretisation error is <= 0.16 %;
     * a solver that gives away 3 % of its acceleration lands at +0.2..0.9 % */
    EXPECT_LT(std::fabs(rel), tight_rel) << path.name;
    EXPECT_LE(excess, 1e-3 * tau_nm) << path.name;
    EXPECT_NEAR(r.max_violation_nm, excess, 1e-12);
    if (expect_torque_binds) {
        EXPECT_GT(peak, 0.999 * (tau_nm - margin_nm)) << path.name << ": torque never binds";
    }
}

tp::Problem synthetic(std::size_t n, double length_m)
{
    tp::Problem p;
    p.ds_m = length_m / static_cast<double>(n - 1);
    p.a_nm_s2_m.assign(n, {1.0, 1.0});
    p.b_nm_s2_m2.assign(n, {0.0, 0.0});
    p.c_nm_s_m.assign(n, {0.0, 0.0});
    p.d_nm.assign(n, {0.0, 0.0});
    p.tau_min_nm = -2.0;
    p.tau_max_nm = 2.0;
    p.sdot_max_m_s = 10.0;
    p.sddot_max_m_s2 = 10.0;
    return p;
}

} // namespace

/* Acceptance: three paths (and the paper-like one) within 1 % of the
 * reference, torques inside the limits within 0.1 %. */
TEST(ToppOptimal, StraightLine)
{
    check_optimal(tt::straight_path(), tt::Robot{}, 1001, 20, kTau, 0.0, true);
}
TEST(ToppOptimal, Arc)
{
    check_optimal(tt::arc_path(), tt::Robot{}, 1001, 20, kTau, 0.0, true);
}
TEST(ToppOptimal, SCurveWithZeroInertiaCrossing)
{
    check_optimal(tt::s_curve_path(), tt::Robot{}, 1001, 20, kTau, 0.0, true);
}
TEST(ToppOptimal, PaperLikePath)
{
    check_optimal(tt::paper_like_path(), tt::Robot{}, 1001, 20, kTau, 0.0, true);
}
TEST(ToppOptimal, CoarseGridFiftyTimesFinerReference)
{
    check_optimal(tt::s_curve_path(), tt::Robot{}, 301, 50, kTau, 0.0, true);
}
TEST(ToppOptimal, PaperLimitsWithLoad)
{
    tt::Robot loaded;
    loaded.mass_kg += 20.0;
    check_optimal(tt::paper_like_path(), loaded, 1001, 20, 30.0, 0.0, false);
}

/* Both-ends collocation: still within 1 % of the reference (the reference
 * imposes the limits pointwise on a fine grid), inside the limits at both
 * ends of every stage, and with a much smaller excess between samples. */
TEST(ToppBothEnds, OptimalAndTighterBetweenSamples)
{
    const tt::Path paths[] = {tt::straight_path(), tt::arc_path(), tt::s_curve_path(), tt::paper_like_path()};
    for (const tt::Path &path : paths) {
        SCOPED_TRACE(path.name);
        double mid_start = 0.0, mid_both = 0.0;
        check_optimal(path, tt::Robot{}, 1001, 20, kTau, 0.0, true, 0.005, tp::Collocation::kStageStart, &mid_start);
        check_optimal(path, tt::Robot{}, 1001, 20, kTau, 0.0, true, 0.005, tp::Collocation::kBothEnds, &mid_both);
        EXPECT_LT(mid_both, 0.25 * mid_start);
        EXPECT_LT(mid_both, 1e-3 * kTau);
    }
}

/* The S-curve really has a sign change of a_i (zero-inertia points). */
TEST(ToppOptimal, SCurveHasZeroInertiaPoints)
{
    const tp::Problem p = tt::make_problem(tt::Robot{}, tt::s_curve_path(), 1001, kTau, kSdot, kSddot);
    int changes = 0;
    for (std::size_t k = 0; k + 1 < p.a_nm_s2_m.size(); ++k) {
        for (std::size_t i = 0; i < tp::kDrives; ++i) {
            if ((p.a_nm_s2_m[k][i] > 0.0) != (p.a_nm_s2_m[k + 1][i] > 0.0))
                ++changes;
        }
    }
    EXPECT_GE(changes, 2);
}

/* Random robots, paths and limits against the reference. */
TEST(ToppOptimal, RandomRobotsAgainstReference)
{
    std::mt19937_64 rng(wmr_test_seed(20261213u));
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const tt::Path paths[] = {tt::straight_path(), tt::arc_path(), tt::s_curve_path(), tt::paper_like_path()};
    for (int trial = 0; trial < 6; ++trial) {
        tt::Robot r;
        r.mass_kg *= 0.5 + unit(rng);
        r.izz_kgm2 *= 0.5 + unit(rng);
        r.viscous_kg_s *= 2.0 * unit(rng);
        r.coulomb_nm = 0.5 * unit(rng);
        const double tau = 2.0 + 6.0 * unit(rng);
        const tt::Path &path = paths[static_cast<std::size_t>(trial) % 4];
        SCOPED_TRACE(std::string(path.name) + " trial " + std::to_string(trial));
        check_optimal(path, r, 601, 20, tau, 0.0, false, 0.01);
    }
}

/* Edge case: a drive with zero inertia everywhere whose viscous torque caps
 * the speed: tau_0 = 1 * sdot <= 2 -> sdot <= 2 m/s; tau_1 = sddot, |.| <= 2.
 * Analytic optimum on 10 m: 1 s up, 8 m at 2 m/s (4 s), 1 s down = 6 s. */
class ToppCollocation : public ::testing::TestWithParam<tp::Collocation> {};
INSTANTIATE_TEST_SUITE_P(Both, ToppCollocation,
                         ::testing::Values(tp::Collocation::kStageStart, tp::Collocation::kBothEnds));

TEST_P(ToppCollocation, ZeroInertiaDriveIsAVelocityLimit)
{
    tp::Problem p = synthetic(2001, 10.0);
    p.collocation = GetParam();
    for (auto &a : p.a_nm_s2_m)
        a[0] = 0.0;
    for (auto &c : p.c_nm_s_m)
        c[0] = 1.0;
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    expect_basic_shape(p, r);
    std::printf("zero inertia: duration %.5f s (analytic 6 s), peak sdot %.6f m/s\n", r.duration_s,
                *std::max_element(r.sdot_m_s.begin(), r.sdot_m_s.end()));
    EXPECT_NEAR(r.duration_s, 6.0, 0.005 * 6.0);
    EXPECT_NEAR(*std::max_element(r.sdot_m_s.begin(), r.sdot_m_s.end()), 2.0, 1e-9);
    EXPECT_LE(worst_excess_nm(p, r), 1e-9);
}

/* Edge case: a_0 changes sign linearly along the path, exactly 0 at the middle
 * sample, with a speed-dependent term: compared with the reference. */
TEST_P(ToppCollocation, InertiaCrossingZeroAgainstReference)
{
    const double L = 8.0;
    auto coeffs = [L](double s) {
        tt::Coeffs c{};
        c.a = {0.5 * (s - 0.5 * L), 1.0};
        c.b = {0.3, 0.1};
        c.c = {0.2, 0.4};
        c.d = {0.1, -0.1};
        return c;
    };
    const std::size_t n = 801;
    tp::Problem p = synthetic(n, L);
    for (std::size_t k = 0; k < n; ++k) {
        const tt::Coeffs c = coeffs(static_cast<double>(k) * p.ds_m);
        p.a_nm_s2_m[k] = c.a;
        p.b_nm_s2_m2[k] = c.b;
        p.c_nm_s_m[k] = c.c;
        p.d_nm[k] = c.d;
    }
    /* exactly 0 at the middle sample: on x86-64 k ds - L / 2 rounds to 0 there; aarch64's fused
     * multiply-add leaves the product's rounding error (1e-17), so the sample is set */
    ASSERT_LT(std::fabs(p.a_nm_s2_m[400][0]), 1e-15);
    p.a_nm_s2_m[400][0] = 0.0;
    p.sddot_max_m_s2 = 3.0;
    p.collocation = GetParam();
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    expect_basic_shape(p, r);
    const reference::Profile ref =
        reference::solve(coeffs, L, 20 * (n - 1) + 1, reference::Limits{-2.0, 2.0, 10.0, 3.0}, 0.0, 0.0);
    std::printf("a crossing 0: topp %.5f s, reference %.5f s\n", r.duration_s, ref.duration_s);
    EXPECT_LT(std::fabs(r.duration_s - ref.duration_s) / ref.duration_s, 0.01);
    EXPECT_LE(worst_excess_nm(p, r), 2e-3);
}

/* Edge case: the speed cap binds (torque is plentiful, |sddot| <= 1):
 * T = 2 * 0.5 / 1 + (5 - 0.25) / 0.5 = 10.5 s. */
TEST(ToppEdge, SpeedLimitBinds)
{
    tp::Problem p = tt::make_problem(tt::Robot{}, tt::straight_path(), 1001, 30.0, 0.5, 1.0);
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    expect_basic_shape(p, r);
    const double peak = *std::max_element(r.sdot_m_s.begin(), r.sdot_m_s.end());
    EXPECT_NEAR(peak, 0.5, 1e-12);
    EXPECT_NEAR(r.sdot_m_s[500], 0.5, 1e-12);
    EXPECT_NEAR(r.duration_s, 10.5, 0.002 * 10.5);
    EXPECT_LT(peak_abs_tau_nm(p, r), 30.0);
}

/* Edge case: a margin keeps the torques inside [tau_min + m, tau_max - m]
 * and costs time; the result is still optimal for the narrower limits. */
TEST(ToppEdge, MarginShrinksTheLimits)
{
    const tt::Robot robot;
    tp::Problem p = tt::make_problem(robot, tt::paper_like_path(), 1001, kTau, kSdot, kSddot);
    tp::Result r0, r1;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r0, &err), 0) << err;
    p.margin_nm = 1.0;
    ASSERT_EQ(tp::solve(p, &r1, &err), 0) << err;
    EXPECT_GT(r1.duration_s, r0.duration_s * 1.01);
    EXPECT_GT(peak_abs_tau_nm(p, r0), 3.5);
    EXPECT_LE(peak_abs_tau_nm(p, r1), 3.0 * (1.0 + 1e-3));
    EXPECT_LE(worst_excess_nm(p, r1), 1e-3 * kTau);
    check_optimal(tt::paper_like_path(), robot, 1001, 20, kTau, 1.0, true);

    p.margin_nm = 4.0; /* leaves nothing */
    tp::Result r2;
    EXPECT_EQ(tp::solve(p, &r2, &err), -EINVAL);
    EXPECT_NE(err.find("margin_nm = 4"), std::string::npos) << err;
    EXPECT_TRUE(r2.sdot_m_s.empty());
}

/* Edge case: the limits cannot hold even at rest -> -ERANGE naming the sample,
 * the field and the value; *result untouched. */
TEST(ToppInfeasible, TorqueAtRestOutsideLimits)
{
    tp::Problem p = synthetic(101, 1.0);
    p.d_nm[37][1] = 40.0; /* |a| sddot_max = 10 cannot bring it under 2 */
    tp::Result r;
    r.duration_s = 123.0;
    std::string err;
    EXPECT_EQ(tp::solve(p, &r, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sample 37"), std::string::npos) << err;
    EXPECT_NE(err.find("drive 1"), std::string::npos) << err;
    EXPECT_NE(err.find("d_nm = 40"), std::string::npos) << err;
    EXPECT_NE(err.find("infeasible"), std::string::npos) << err;
    EXPECT_DOUBLE_EQ(r.duration_s, 123.0);
    EXPECT_TRUE(r.sdot_m_s.empty());
}

TEST(ToppInfeasible, DrivesNeedConflictingAccelerations)
{
    tp::Problem p = synthetic(101, 1.0);
    p.d_nm[10] = {1.5, -8.0}; /* drive 0: sddot <= 0.5; drive 1: sddot >= 6 */
    tp::Result r;
    std::string err;
    EXPECT_EQ(tp::solve(p, &r, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sample 10"), std::string::npos) << err;
    EXPECT_NE(err.find("conflicting"), std::string::npos) << err;
}

TEST(ToppInfeasible, CannotLeaveRest)
{
    tp::Problem p = synthetic(101, 1.0);
    for (auto &d : p.d_nm)
        d[0] = 2.0; /* tau_0 = sddot + 2 <= 2: no forward acceleration anywhere */
    tp::Result r;
    std::string err;
    EXPECT_EQ(tp::solve(p, &r, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("cannot leave rest"), std::string::npos) << err;
}

TEST_P(ToppCollocation, StartSpeedTooHighToStop)
{
    tp::Problem p = synthetic(101, 1.0); /* |sddot| <= 2 by torque: from 9 m/s needs 20 m */
    p.collocation = GetParam();
    p.sdot_start_m_s = 9.0;
    tp::Result r;
    std::string err;
    EXPECT_EQ(tp::solve(p, &r, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sdot_start_m_s = 9"), std::string::npos) << err;
}

TEST_P(ToppCollocation, NonZeroStartAndEndSpeeds)
{
    tp::Problem p = synthetic(1001, 10.0);
    p.collocation = GetParam();
    p.sdot_start_m_s = 1.0;
    p.sdot_end_m_s = 2.0;
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    expect_basic_shape(p, r);
    /* |sddot| <= 2: bang-bang. x = v^2: up from 1 (x=1) at +2, down to 4 at -2:
     * x_peak = (1 + 4)/2 + 2*10 = 22.5 < 100 (cap): T = (v_p - 1)/2 + (v_p - 2)/2. */
    const double vp = std::sqrt(22.5);
    EXPECT_NEAR(r.duration_s, (vp - 1.0) / 2.0 + (vp - 2.0) / 2.0, 1e-3);
}

TEST(ToppInvalid, MalformedInputIsRejected)
{
    tp::Result r;
    std::string err;
    tp::Problem p = synthetic(11, 1.0);
    p.ds_m = 0.0;
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("ds_m = 0"), std::string::npos) << err;

    p = synthetic(11, 1.0);
    p.c_nm_s_m.pop_back();
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("sample counts"), std::string::npos) << err;

    p = synthetic(11, 1.0);
    p.b_nm_s2_m2[4][1] = std::nan("");
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("sample 4"), std::string::npos) << err;
    EXPECT_NE(err.find("b_nm_s2_m2[1]"), std::string::npos) << err;

    p = synthetic(11, 1.0);
    p.tau_min_nm = 3.0;
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("tau_min_nm = 3"), std::string::npos) << err;

    p = synthetic(11, 1.0);
    p.sdot_max_m_s = std::numeric_limits<double>::infinity();
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("sdot_max_m_s"), std::string::npos) << err;

    p = synthetic(11, 1.0);
    p.sddot_max_m_s2 = -1.0;
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);

    p = synthetic(11, 1.0);
    p.sdot_end_m_s = 11.0;
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_NE(err.find("sdot_end_m_s = 11"), std::string::npos) << err;

    p = synthetic(1, 1.0);
    EXPECT_EQ(tp::solve(p, &r, &err), -EINVAL);
    EXPECT_EQ(tp::solve(synthetic(11, 1.0), nullptr, &err), -EINVAL);
    EXPECT_TRUE(r.sdot_m_s.empty());
}

TEST(ToppHelpers, StageTimeAndDuration)
{
    EXPECT_DOUBLE_EQ(tp::stage_time_s(0.1, 0.0, 1.0), 0.2);
    EXPECT_TRUE(std::isinf(tp::stage_time_s(0.1, 0.0, 0.0)));
    EXPECT_DOUBLE_EQ(tp::profile_duration_s(1.0, {0.0, 1.0, 1.0, 0.0}), 2.0 + 1.0 + 2.0);
}

/* ---- Rows (Problem::rows): grip faces, normal forces, torque-speed lines,
 * current limits of the synthetic row model (topp_paths.hpp). ---- */
namespace {

constexpr double kRowsTau = 30.0; /* the paper's drive limits: the rows bind, not these */

tp::Problem rows_problem(const tt::Path &path, const tt::Robot &robot, const tt::RowModel &model, std::size_t n,
                         tp::Collocation col)
{
    tp::Problem p = tt::make_problem(robot, path, n, kRowsTau, kSdot, kSddot);
    tt::add_model_rows(robot, model, path, &p);
    p.collocation = col;
    return p;
}

/* Worst relative excess of the rows where they are imposed, from the table
 * (independent of the library's row_excess). */
double worst_row_excess_rel(const tp::Problem &p, const tp::Result &r)
{
    const bool both = p.collocation == tp::Collocation::kBothEnds;
    double worst = 0.0;
    auto at = [&](const tp::Row &w, double y, double u) {
        const double v = w.a * u + w.b * y * y + w.c * y + w.d;
        const double scale = std::fabs(w.a * u) + std::fabs(w.b * y * y) + std::fabs(w.c * y) + std::fabs(w.d);
        worst = std::max(worst, v / scale);
    };
    for (std::size_t k = 0; k + 1 < r.sdot_m_s.size(); ++k) {
        const double y = r.sdot_m_s[k], y1 = r.sdot_m_s[k + 1], u = r.sddot_m_s2[k];
        for (std::size_t j = 0; j < p.rows_per_sample; ++j) {
            at(p.rows[k * p.rows_per_sample + j], y, u);
            if (both)
                at(p.rows[(k + 1) * p.rows_per_sample + j], y1, u);
        }
    }
    return worst;
}

/* Solve with the rows and compare with the reference (rows at the fine points). */
double check_rows_optimal(const tt::Path &path, const tt::Robot &robot, const tt::RowModel &model, std::size_t n,
                          tp::Collocation col, tp::Result *out = nullptr)
{
    const tp::Problem p = rows_problem(path, robot, model, n, col);
    tp::Result r;
    std::string err;
    EXPECT_EQ(tp::solve(p, &r, &err), 0) << err;
    if (r.sdot_m_s.size() != n)
        return 1.0;
    expect_basic_shape(p, r);
    const reference::Limits lim{-kRowsTau, kRowsTau, kSdot, kSddot};
    const reference::Profile ref = reference::solve([&](double s) { return tt::coeffs_at(robot, path, s); },
                                                    path.length_m, 20 * (n - 1) + 1, lim, 0.0, 0.0,
                                                    [&](double s, std::vector<tp::Row> *rows) {
                                                        rows->resize(tt::kModelRows);
                                                        tt::model_rows_at(robot, model, path, s, rows->data());
                                                    });
    const double rel = (r.duration_s - ref.duration_s) / ref.duration_s;
    const double excess = worst_row_excess_rel(p, r);
    const tp::RowExcess fine = tp::row_excess(p, r.sdot_m_s, 10);
    std::printf("%s[rows] %-28s n=%zu: topp %.5f s, reference (20x) %.5f s, diff %+.4f %%, worst row excess "
                "%.3g (relative %.3g), 10x finer grid %.3g (relative %.3g, %s), solve %.3f ms\n",
                col == tp::Collocation::kBothEnds ? "[both ends] " : "", path.name, n, r.duration_s, ref.duration_s,
                100.0 * rel, r.max_row_violation, excess, fine.excess, fine.relative,
                tp::binding_name(p, static_cast<int>(fine.row)).c_str(), 1e3 * r.solve_time_s);
    EXPECT_LT(std::fabs(rel), 0.01) << path.name; /* acceptance */
    EXPECT_LE(excess, 1e-9) << path.name;
    /* the same rows evaluated twice: equal to a few ulps of their scale (aarch64 fuses the
     * multiply-adds of the two differently) */
    EXPECT_NEAR(r.max_row_violation, tp::row_excess(p, r.sdot_m_s, 0).excess, 1e-13);
    if (out != nullptr)
        *out = r;
    return fine.relative;
}

} // namespace

/* Against the reference on the four paths, both collocations; with
 * kBothEnds no row is exceeded anywhere between the samples (10x finer
 * grid, coefficients linear between samples, x linear in s, u constant).
 * Inside a stage a row is f(t) = A(t) u + B(t) x(t) + C(t) sqrt(x(t)) + D(t)
 * with A..D and x linear in t; it is met at both ends, so its bulge above the
 * chord is at most (1/8) max |f''|, f'' = 2 dB dx + dC dx / sqrt(x) -
 * C dx^2 / (4 x^1.5): second order in ds, relative to the row about
 * (ds / l)^2 / 8 with l the length over which the row's coefficients change
 * by their own size. On the straight line, the arc and the paper-like path
 * (l >= ~1 m) at ds <= 7.6 mm that is below 1e-6 of the row's scale: the
 * tolerance. The S-curve (kappa = 2.5 sin: the yaw-rate row changes by 4 %
 * per stage) has its own test below. */
TEST(ToppRows, AgainstReferenceAndInsideBetweenSamples)
{
    const tt::Path paths[] = {tt::straight_path(), tt::arc_path(), tt::s_curve_path(), tt::paper_like_path()};
    for (const tt::Path &path : paths) {
        SCOPED_TRACE(path.name);
        const double fine_start =
            check_rows_optimal(path, tt::Robot{}, tt::RowModel{}, 1001, tp::Collocation::kStageStart);
        const double fine_both =
            check_rows_optimal(path, tt::Robot{}, tt::RowModel{}, 1001, tp::Collocation::kBothEnds);
        EXPECT_LE(fine_both, fine_start) << path.name;
        if (std::string(path.name).find("S-curve") == std::string::npos) {
            EXPECT_LE(fine_both, 1e-6) << path.name;
        }
    }
}

/* The S-curve's excess between samples is the second-order bulge: below
 * (1/8) (ds kappa' / kappa)^2 ~ 2e-4 at 1,001 samples where the yaw-rate row
 * binds, and it shrinks as ds^2 (4x the samples: about 1/16). */
TEST(ToppRows, BetweenSamplesExcessIsSecondOrder)
{
    const double e1 =
        check_rows_optimal(tt::s_curve_path(), tt::Robot{}, tt::RowModel{}, 1001, tp::Collocation::kBothEnds);
    const double e4 =
        check_rows_optimal(tt::s_curve_path(), tt::Robot{}, tt::RowModel{}, 4001, tp::Collocation::kBothEnds);
    std::printf("S-curve between samples (relative): %.3g at 1,001 samples, %.3g at 4,001 (ratio %.1f)\n", e1, e4,
                e1 / e4);
    EXPECT_LE(e1, 2e-4);
    EXPECT_LE(e4, e1 / 8.0);
}

/* The rows do bind: on the paper-like path grip, normal force, torque-speed
 * line and lateral acceleration each limit some stages. */
TEST(ToppRows, SeveralRowKindsBind)
{
    tp::Result r;
    check_rows_optimal(tt::paper_like_path(), tt::Robot{}, tt::RowModel{}, 1001, tp::Collocation::kBothEnds, &r);
    const tp::Problem p =
        rows_problem(tt::paper_like_path(), tt::Robot{}, tt::RowModel{}, 2, tp::Collocation::kBothEnds);
    ASSERT_EQ(r.binding.size(), 1000u);
    std::string seen;
    for (const char *kind : {"grip", "normal force", "torque-speed", "lateral acceleration"}) {
        const bool binds = std::any_of(r.binding.begin(), r.binding.end(),
                                       [&](int b) { return b >= 0 && tp::binding_name(p, b).find(kind) == 0; });
        EXPECT_TRUE(binds) << kind << " never binds";
    }
    for (int b : r.binding) {
        EXPECT_GE(b, tp::bind_torque_min(1));
        EXPECT_LT(b, static_cast<int>(tt::kModelRows));
        EXPECT_NE(b, tp::bind_torque_max(0)); /* +-30 N m never binds */
    }
}

/* Random robots and row models against the reference (seeded). */
TEST(ToppRows, RandomRowModelsAgainstReference)
{
    std::mt19937_64 rng(wmr_test_seed(20261215u));
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const tt::Path paths[] = {tt::straight_path(), tt::arc_path(), tt::s_curve_path(), tt::paper_like_path()};
    for (int trial = 0; trial < 4; ++trial) {
        tt::Robot r;
        r.mass_kg *= 0.7 + 0.6 * unit(rng);
        r.viscous_kg_s *= 2.0 * unit(rng);
        tt::RowModel m;
        m.mu = 0.2 + 0.3 * unit(rng);
        m.stall_nm = 6.0 + 4.0 * unit(rng);
        m.current_limit_nm = 3.0 + 3.0 * unit(rng);
        m.n_min_n = 150.0 * unit(rng);
        m.lat_max_m_s2 = 1.0 + 2.0 * unit(rng);
        const tt::Path &path = paths[static_cast<std::size_t>(trial) % 4];
        SCOPED_TRACE(std::string(path.name) + " trial " + std::to_string(trial));
        const tp::Collocation col = (trial % 2 == 0) ? tp::Collocation::kStageStart : tp::Collocation::kBothEnds;
        const double fine = check_rows_optimal(path, r, m, 601, col);
        if (col == tp::Collocation::kBothEnds) {
            EXPECT_LE(fine, 1e-6);
        }
    }
}

/* The torque limits given as four rows (no drive fields) give the same
 * profile as the drive fields. */
TEST_P(ToppCollocation, RowsOnlyEqualTorqueFields)
{
    tp::Problem fields = tt::make_problem(tt::Robot{}, tt::paper_like_path(), 1001, kTau, kSdot, kSddot);
    fields.collocation = GetParam();
    tp::Problem rows;
    rows.ds_m = fields.ds_m;
    rows.sdot_max_m_s = kSdot;
    rows.sddot_max_m_s2 = kSddot;
    rows.collocation = GetParam();
    rows.rows_per_sample = 4;
    rows.row_names = {"right max", "right min", "left max", "left min"};
    for (std::size_t k = 0; k < fields.a_nm_s2_m.size(); ++k) {
        for (std::size_t i = 0; i < tp::kDrives; ++i) {
            const double a = fields.a_nm_s2_m[k][i], b = fields.b_nm_s2_m2[k][i], c = fields.c_nm_s_m[k][i],
                         d = fields.d_nm[k][i];
            rows.rows.push_back(tp::Row{a, b, c, d - kTau});
            rows.rows.push_back(tp::Row{-a, -b, -c, -kTau - d});
        }
    }
    tp::Result rf, rr;
    std::string err;
    ASSERT_EQ(tp::solve(fields, &rf, &err), 0) << err;
    ASSERT_EQ(tp::solve(rows, &rr, &err), 0) << err;
    ASSERT_EQ(rr.sdot_m_s.size(), rf.sdot_m_s.size());
    double worst = 0.0;
    std::size_t same = 0;
    for (std::size_t k = 0; k < rf.sdot_m_s.size(); ++k) {
        worst = std::max(worst, std::fabs(rr.sdot_m_s[k] - rf.sdot_m_s[k]));
        same += (rr.sdot_m_s[k] < rf.sdot_m_s[k] || rf.sdot_m_s[k] < rr.sdot_m_s[k]) ? 0u : 1u;
    }
    std::printf("rows only vs torque fields: %zu of %zu speeds bitwise equal, worst difference %.3g m/s, "
                "durations %.9f / %.9f s\n",
                same, rf.sdot_m_s.size(), worst, rr.duration_s, rf.duration_s);
    EXPECT_LE(worst, 1e-12);
    EXPECT_NEAR(rr.duration_s, rf.duration_s, 1e-12 * rf.duration_s);
    EXPECT_LE(rr.max_row_violation, 1e-12);
    EXPECT_DOUBLE_EQ(rr.max_violation_nm, 0.0); /* no drive fields */
    /* the same stages bind, under the rows' codes */
    for (std::size_t k = 0; k < rf.binding.size(); ++k) {
        const int f = rf.binding[k], r = rr.binding[k];
        if (f == tp::bind_torque_max(0) && r >= 0) {
            EXPECT_EQ(r, 0) << k;
        }
    }
}

/* Rows that cannot bind anywhere in 0 <= sdot <= sdot_max, |sddot| <=
 * sddot_max are pruned: adding them changes nothing, bit for bit. */
TEST_P(ToppCollocation, RowsThatCannotBindChangeNothing)
{
    tp::Problem p = tt::make_problem(tt::Robot{}, tt::paper_like_path(), 1001, kTau, kSdot, kSddot);
    p.collocation = GetParam();
    tp::Result r0, r1;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r0, &err), 0) << err;
    p.rows_per_sample = 3;
    for (std::size_t k = 0; k < p.a_nm_s2_m.size(); ++k) {
        p.rows.push_back(tp::Row{1.0, 1.0, 1.0, -20.0});   /* <= 3 + 4 + 2 - 20 < 0 */
        p.rows.push_back(tp::Row{0.0, -1.0, 0.0, -0.5});   /* pure, always < 0 */
        p.rows.push_back(tp::Row{-2.0, 0.5, -1.0, -8.01}); /* <= 6 + 2 - 8.01 < 0 */
    }
    ASSERT_EQ(tp::solve(p, &r1, &err), 0) << err;
    EXPECT_EQ(r0.sdot_m_s, r1.sdot_m_s);
    EXPECT_EQ(r0.binding, r1.binding);
}

/* Binding codes: the straight-line cruise at the speed cap, the ramps at the
 * acceleration cap (torque plentiful); a pure row bound as a speed limit. */
TEST_P(ToppCollocation, BindingSpeedAndAccelCaps)
{
    tp::Problem p = tt::make_problem(tt::Robot{}, tt::straight_path(), 1001, 30.0, 0.5, 1.0);
    p.collocation = GetParam();
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    ASSERT_EQ(r.binding.size(), 1000u);
    EXPECT_EQ(r.binding[500], tp::kBindSpeedCap) << tp::binding_name(p, r.binding[500]);
    EXPECT_EQ(r.binding[10], tp::kBindAccelCap) << tp::binding_name(p, r.binding[10]);
    EXPECT_EQ(r.binding[990], tp::kBindAccelCap) << tp::binding_name(p, r.binding[990]);
    EXPECT_EQ(tp::binding_name(p, tp::kBindSpeedCap), "speed cap");
    EXPECT_EQ(tp::binding_name(p, tp::bind_torque_min(1)), "drive 1 tau_min");
    EXPECT_EQ(tp::binding_name(p, tp::kBindNone), "none");
}

TEST_P(ToppCollocation, BindingPureRowAndTorque)
{
    tp::Problem p = synthetic(2001, 10.0);
    p.collocation = GetParam();
    p.rows_per_sample = 1;
    p.row_names = {"speed row"};
    p.rows.assign(2001, tp::Row{0.0, 0.0, 1.0, -1.5}); /* sdot <= 1.5 */
    tp::Result r;
    std::string err;
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;
    EXPECT_NEAR(*std::max_element(r.sdot_m_s.begin(), r.sdot_m_s.end()), 1.5, 1e-9);
    EXPECT_EQ(r.binding[1000], 0) << tp::binding_name(p, r.binding[1000]);
    EXPECT_EQ(tp::binding_name(p, r.binding[1000]), "speed row");
    /* the ramps: tau = sddot <= 2 on both drives (drive 0 found first) */
    EXPECT_EQ(r.binding[5], tp::bind_torque_max(0)) << tp::binding_name(p, r.binding[5]);
    EXPECT_EQ(r.binding[1995], tp::bind_torque_min(0)) << tp::binding_name(p, r.binding[1995]);
}

TEST(ToppRows, MalformedRowsAreRejected)
{
    tp::Result r;
    std::string err;
    tp::Problem p = synthetic(11, 1.0);
    p.rows_per_sample = 2;
    p.row_names = {"grip right face 3", "normal force"};
    p.rows.assign(22, tp::Row{1.0, 0.0, 0.0, -1.0});
    ASSERT_EQ(tp::solve(p, &r, &err), 0) << err;

    tp::Problem q = p;
    q.rows[7 * 2 + 0].c = std::nan("");
    EXPECT_EQ(tp::solve(q, &r, &err), -EINVAL);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sample 7"), std::string::npos) << err;
    EXPECT_NE(err.find("grip right face 3"), std::string::npos) << err;
    EXPECT_NE(err.find("c = nan"), std::string::npos) << err;

    q = p;
    q.rows.pop_back();
    EXPECT_EQ(tp::solve(q, &r, &err), -EINVAL);
    EXPECT_NE(err.find("rows.size() = 21"), std::string::npos) << err;

    q = p;
    q.row_names.pop_back();
    EXPECT_EQ(tp::solve(q, &r, &err), -EINVAL);
    EXPECT_NE(err.find("row_names"), std::string::npos) << err;

    q = p;
    q.rows_per_sample = 0;
    EXPECT_EQ(tp::solve(q, &r, &err), -EINVAL);

    q = p;
    q.rows[3 * 2 + 1] = tp::Row{-0.5, 0.0, 2.0, 6.0}; /* 6 - 0.5 * 10 > 0 at rest */
    tp::Result untouched;
    untouched.duration_s = 123.0;
    EXPECT_EQ(tp::solve(q, &untouched, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sample 3"), std::string::npos) << err;
    EXPECT_NE(err.find("normal force"), std::string::npos) << err;
    EXPECT_NE(err.find("infeasible"), std::string::npos) << err;
    EXPECT_DOUBLE_EQ(untouched.duration_s, 123.0);

    q = p;
    q.rows[4 * 2 + 1] = tp::Row{-1.0, 0.0, 0.0, 5.0}; /* sddot >= 5, but drive: sddot <= 2 */
    EXPECT_EQ(tp::solve(q, &r, &err), -ERANGE);
    std::printf("message: %s\n", err.c_str());
    EXPECT_NE(err.find("sample 4"), std::string::npos) << err;
    EXPECT_NE(err.find("conflicting"), std::string::npos) << err;
    EXPECT_NE(err.find("normal force"), std::string::npos) << err;
}

/* The row checker itself: a profile whose stage bulges between samples. */
TEST(ToppRows, RowExcessFindsTheBulgeBetweenSamples)
{
    tp::Problem p;
    p.ds_m = 1.0;
    p.sdot_max_m_s = 10.0;
    p.sddot_max_m_s2 = 10.0;
    p.rows_per_sample = 1;
    /* row: sdot - 1 <= 0 at both samples of a stage from 1 down to 0... and
     * x linear: y(t) = sqrt(1 - t), fine at t = 0 (1 - 1 = 0) and t = 1 */
    p.rows = {tp::Row{0.0, 0.0, 1.0, -1.0}, tp::Row{0.0, 0.0, 3.0, -1.0}};
    p.collocation = tp::Collocation::kBothEnds;
    /* at t the row is (1 + 2t) sqrt(1 - t) - 1: 0 at both ends, > 0 inside */
    const tp::RowExcess at_samples = tp::row_excess(p, {1.0, 0.0}, 0);
    const tp::RowExcess fine = tp::row_excess(p, {1.0, 0.0}, 10);
    EXPECT_DOUBLE_EQ(at_samples.excess, 0.0);
    const double t = 0.5, expect = (1.0 + 2.0 * t) * std::sqrt(1.0 - t) - 1.0; /* max on the grid at t = 0.5 */
    EXPECT_NEAR(fine.excess, expect, 1e-12);
    EXPECT_NEAR(fine.t, 0.5, 1e-12);
    EXPECT_EQ(fine.stage, 0u);
}
