// The planner's output (docs/path.md, docs/planner.md): the path, the time law,
// the a/b/c/d tables against the direct inverse dynamics, and both eta.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/planner/planner.hpp"
#include "topp_reference.hpp"
#include "wmr_test_seed.h"

namespace {

using namespace wmr::planner;

constexpr double kDeg = 0.017453292519943295769;

wmr_params load_config(const char *name)
{
    wmr_params p;
    char err[WMR_ERR_LEN];
    const std::string path = std::string(WMR_CONFIG_DIR) + "/" + name;
    EXPECT_EQ(wmr_config_load(path.c_str(), &p, err, sizeof err), 0) << err;
    return p;
}

PlanRequest paper_request(double duration_s, unsigned samples)
{
    PlanRequest req;
    req.start = Pose2{0.0, 0.0, 0.0};
    req.goal = Pose2{1.5, 7.0, 90.0 * kDeg};
    req.ramp_s = 0.5;
    req.duration_s = duration_s;
    req.samples = samples;
    req.time_optimal = false;
    return req;
}

Plan plan_or_die(const wmr_params &p, const PlanRequest &req)
{
    Plan plan;
    std::string err;
    const int rc = make_plan(p, req, &plan, &err);
    EXPECT_EQ(rc, 0) << err;
    return plan;
}

// The torque-bound variant of docs/path.md: the paper's path in 3.6 s.
constexpr double kTorqueBoundDuration = 3.6;

TEST(PlannerPlan, PathJoinsStartAndGoalSmoothlyOnAUniformArcLengthGrid)
{
    const wmr_params p = load_config("default.ini");
    const Plan plan = plan_or_die(p, paper_request(17.0, 4001));
    const auto &s = plan.samples;
    ASSERT_EQ(s.size(), 4001u);
    EXPECT_NEAR(s.front().x_m, 0.0, 1e-12);
    EXPECT_NEAR(s.front().y_m, 0.0, 1e-12);
    EXPECT_NEAR(s.front().theta_rad, 0.0, 1e-9);
    EXPECT_NEAR(s.back().x_m, 1.5, 1e-9);
    EXPECT_NEAR(s.back().y_m, 7.0, 1e-9);
    EXPECT_NEAR(s.back().theta_rad, 90.0 * kDeg, 1e-9);
    EXPECT_NEAR(s.front().dtheta_ds_1_m, 0.0, 1e-9); // curvature 0 at both ends
    EXPECT_NEAR(s.back().dtheta_ds_1_m, 0.0, 1e-9);
    const double ds = plan.header.ds_m;
    double max_kappa = 0.0;
    for (std::size_t k = 0; k < s.size(); ++k) {
        EXPECT_NEAR(s[k].s_m, static_cast<double>(k) * ds, 1e-12 * (1.0 + s[k].s_m));
        EXPECT_NEAR(std::hypot(s[k].dx_ds, s[k].dy_ds), 1.0, 1e-12);
        EXPECT_NEAR(s[k].dx_ds, -std::sin(s[k].theta_rad), 1e-12);
        EXPECT_NEAR(s[k].dy_ds, std::cos(s[k].theta_rad), 1e-12);
        max_kappa = std::fmax(max_kappa, std::fabs(s[k].dtheta_ds_1_m));
        if (k > 0) {
            // the grid is uniform in arc length: neighbours are ds apart (chord ~ arc)
            const double chord = std::hypot(s[k].x_m - s[k - 1].x_m, s[k].y_m - s[k - 1].y_m);
            EXPECT_NEAR(chord, ds, 1e-6 * ds) << k;
            // derivatives agree with central differences
            if (k + 1 < s.size()) {
                const double dth = (s[k + 1].theta_rad - s[k - 1].theta_rad) / (2.0 * ds);
                EXPECT_NEAR(dth, s[k].dtheta_ds_1_m, 1e-4) << k;
                const double dk = (s[k + 1].dtheta_ds_1_m - s[k - 1].dtheta_ds_1_m) / (2.0 * ds);
                EXPECT_NEAR(dk, s[k].d2theta_ds2_1_m2, 1e-3) << k;
                const double d2x = (s[k + 1].dx_ds - s[k - 1].dx_ds) / (2.0 * ds);
                EXPECT_NEAR(d2x, s[k].d2x_ds2_1_m, 1e-4) << k;
            }
        }
    }
    // a two-wheeled robot follows it without reversing a wheel: l_a |kappa| < 1
    std::printf("path length %.4f m, max |kappa| %.4f 1/m\n", plan.summary.length_m, max_kappa);
    EXPECT_LT(p.robot.half_width_m * max_kappa, 1.0);
    EXPECT_FALSE(plan.summary.wheel_reverses);
}

TEST(PlannerPlan, TimeLawIsStrictlyIncreasingAndMatchesTheRamps)
{
    const wmr_params p = load_config("default.ini");
    const Plan plan = plan_or_die(p, paper_request(17.0, 0));
    const auto &s = plan.samples;
    EXPECT_EQ(s.size(), 17001u); // 1 ms sampling: round(T / dt) + 1
    EXPECT_DOUBLE_EQ(s.front().t_nominal_s, 0.0);
    EXPECT_DOUBLE_EQ(s.back().t_nominal_s, 17.0);
    EXPECT_DOUBLE_EQ(s.front().sdot_nominal_m_s, 0.0);
    EXPECT_DOUBLE_EQ(s.back().sdot_nominal_m_s, 0.0);
    const double vc = plan.summary.cruise_speed_m_s;
    EXPECT_NEAR(vc * (17.0 - 0.5), plan.summary.length_m, 1e-9);
    double t_sum = 0.0;
    for (std::size_t k = 1; k < s.size(); ++k) {
        EXPECT_GT(s[k].t_nominal_s, s[k - 1].t_nominal_s) << k;
        EXPECT_LE(s[k].sdot_nominal_m_s, vc * (1.0 + 1e-12));
        t_sum += 2.0 * plan.header.ds_m / (s[k].sdot_nominal_m_s + s[k - 1].sdot_nominal_m_s);
    }
    // the speeds integrate to the duration (exact on constant-acceleration stages)
    EXPECT_NEAR(t_sum, 17.0, 1e-4);
}

// tau = a sddot + b sdot^2 + c sdot + d equals the direct inverse dynamics.
TEST(PlannerPlan, TablesReproduceTheDirectInverseDynamics)
{
    std::mt19937_64 rng(wmr_test_seed(424242));
    for (const char *cfg : {"default.ini", "load20.ini"}) {
        const wmr_params p = load_config(cfg);
        const Model model(p.robot, p.weights);
        const Plan plan = plan_or_die(p, paper_request(17.0, 2001));
        std::uniform_int_distribution<std::size_t> pick(0, plan.samples.size() - 1);
        std::uniform_real_distribution<double> sdot(1e-3, 4.0), sddot(-8.0, 8.0);
        double worst = 0.0;
        for (int trial = 0; trial < 2000; ++trial) {
            const wmr_plan_sample &s = plan.samples[pick(rng)];
            const double v = sdot(rng), a = sddot(rng);
            const Solution sol = model.solve(path_motion(s.dtheta_ds_1_m, s.d2theta_ds2_1_m2, v, a));
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                const double table = sample_torque_nm(s, i, v, a);
                const double scale = std::fabs(s.a_nm_s2_m[i] * a) + std::fabs(s.b_nm_s2_m2[i] * v * v) +
                                     std::fabs(s.c_nm_s_m[i] * v) + std::fabs(s.d_nm[i]);
                const double rel = std::fabs(table - sol.torque_nm[i]) / scale;
                worst = std::fmax(worst, rel);
                ASSERT_LE(rel, 1e-9) << cfg << " s = " << s.s_m << " sdot = " << v << " sddot = " << a << " wheel " << i
                                     << ": table " << table << " direct " << sol.torque_nm[i];
            }
        }
        std::printf("%s: worst relative table error %.3g\n", cfg, worst);
    }
}

void expect_scaled_inside(const Plan &plan, const wmr_params &p, const Model &model, double eta, const char *what)
{
    // every sample, through the tables
    double peak = 0.0;
    EXPECT_LE(scaled_excess_nm(plan.samples, p.robot, eta, &peak), 1e-9 * p.robot.tau_max_nm) << what;
    // and through the direct inverse dynamics at every 50th sample
    for (std::size_t k = 0; k < plan.samples.size(); k += 50) {
        const wmr_plan_sample &s = plan.samples[k];
        const Solution sol = model.solve(path_motion(s.dtheta_ds_1_m, s.d2theta_ds2_1_m2, eta * s.sdot_nominal_m_s,
                                                     eta * eta * s.sddot_nominal_m_s2),
                                         MotionDirection{1.0, s.dtheta_ds_1_m});
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            EXPECT_LE(sol.torque_nm[i], p.robot.tau_max_nm * (1.0 + 1e-9)) << what << " k " << k;
            EXPECT_GE(sol.torque_nm[i], p.robot.tau_min_nm * (1.0 + 1e-9)) << what << " k " << k;
        }
    }
    // the scaled time law s(eta t) takes T / eta
    double t = 0.0;
    for (std::size_t k = 1; k < plan.samples.size(); ++k) {
        t += 2.0 * plan.header.ds_m / (eta * (plan.samples[k].sdot_nominal_m_s + plan.samples[k - 1].sdot_nominal_m_s));
    }
    EXPECT_NEAR(t, plan.header.duration_nominal_s / eta, 1e-5 * t) << what;
}

TEST(PlannerPlan, PaperScenarioBothEtaKeepTheLimitsAndDivideTheDuration)
{
    for (const char *cfg : {"default.ini", "load20.ini"}) {
        const wmr_params p = load_config(cfg);
        const Model model(p.robot, p.weights);
        const Plan plan = plan_or_die(p, paper_request(17.0, 0));
        const PlanSummary &s = plan.summary;
        std::printf("%s: peak %.4f / %.4f N m, eta paper %.4f, exact %.4f (torque %.4f), T/eta %.3f / %.3f s\n", cfg,
                    s.peak_torque_nm[0], s.peak_torque_nm[1], s.eta.eta_paper, s.eta.eta_exact, s.eta.eta_torque_exact,
                    s.duration_paper_s, s.duration_exact_s);
        EXPECT_GT(s.eta.eta_paper, 1.0); // the limits leave room: faster than nominal
        EXPECT_DOUBLE_EQ(plan.header.eta_paper, s.eta.eta_paper);
        EXPECT_DOUBLE_EQ(plan.header.eta_exact, s.eta.eta_exact);
        EXPECT_DOUBLE_EQ(s.duration_paper_s, 17.0 / s.eta.eta_paper);
        EXPECT_DOUBLE_EQ(s.duration_exact_s, 17.0 / s.eta.eta_exact);
        // the caps: eta never takes the speed or acceleration past [control]
        EXPECT_LE(s.eta.eta_exact * s.cruise_speed_m_s, p.control.max_speed_m_s * (1.0 + 1e-12));
        EXPECT_LE(s.eta.eta_exact * s.eta.eta_exact * s.accel_m_s2, p.control.max_accel_m_s2 * (1.0 + 1e-12));
        expect_scaled_inside(plan, p, model, s.eta.eta_paper, "paper eta");
        expect_scaled_inside(plan, p, model, s.eta.eta_exact, "exact eta");
    }
}

// Where the drives' torque binds (eta < 1: the weak-motor robot,
// config/weak.ini, on the paper's 17 s run), the exact eta is the largest that
// keeps the limits. One pass of the paper's rule, eta^2 = tau_max / tau_peak,
// ignores that friction does not shrink with eta^2 and overshoots; the rule
// applied again to the scaled trajectory's torques (the feasibility check of
// sec. 4.2) ends inside the limits.
TEST(PlannerPlan, WeakMotorsBothEtasKeepTheLimitsAndOnePassOfThePaperRuleDoesNot)
{
    const wmr_params p = load_config("weak.ini");
    const Model model(p.robot, p.weights);
    const Plan plan = plan_or_die(p, paper_request(17.0, 0));
    const PlanSummary &s = plan.summary;
    const double peak = std::fmax(s.peak_torque_nm[0], s.peak_torque_nm[1]);
    std::printf("weak motors, T = 17 s: peak %.3f N m (%.3f x limit), eta paper %.4f (one pass %.4f, eta^2 %.4f, %u "
                "passes), exact %.4f (contacts %.4f), caps %.4f / %.4f\n",
                peak, peak / p.robot.tau_max_nm, s.eta.eta_paper, s.eta.eta_paper_one_pass, s.eta.eta2_torque_paper,
                s.eta.paper_passes, s.eta.eta_exact, s.eta.eta_contact_exact, s.eta.eta_cap_speed, s.eta.eta_cap_accel);
    EXPECT_GT(peak, 1.1 * p.robot.tau_max_nm);
    EXPECT_LT(peak, 1.3 * p.robot.tau_max_nm);
    ASSERT_LT(s.eta.eta_exact, std::fmin(s.eta.eta_cap_speed, s.eta.eta_cap_accel)); // not a cap
    ASSERT_LT(s.eta.eta_torque_exact, s.eta.eta_contact_exact);                      // the drives, not the floor
    EXPECT_EQ(row_limit(s.eta.exact_binding_row), Limit::kCurrent);
    EXPECT_GE(s.eta.eta2_torque_paper, 0.80); // the paper's Fig. 7 and 9 regime
    EXPECT_LE(s.eta.eta2_torque_paper, 0.88);
    expect_scaled_inside(plan, p, model, s.eta.eta_exact, "exact eta");
    // largest: a little more and some sample leaves the limits
    EXPECT_GT(scaled_excess_nm(plan.samples, p.robot, s.eta.eta_exact * (1.0 + 1e-6), nullptr), 0.0);
    // one pass of the paper's rule: eta^2 = tau_max / tau_peak, outside the limits
    EXPECT_NEAR(s.eta.eta_paper_one_pass * s.eta.eta_paper_one_pass, p.robot.tau_max_nm / peak, 1e-12);
    const double one_pass_excess = scaled_excess_nm(plan.samples, p.robot, s.eta.eta_paper_one_pass, nullptr);
    std::printf("paper rule, one pass: scaled peak exceeds the limit by %.4f N m\n", one_pass_excess);
    EXPECT_GT(one_pass_excess, 0.0);
    EXPECT_NEAR(s.paper_one_pass_excess_nm, one_pass_excess, 1e-12);
    // repeated passes: feasible, slower than one pass, and no faster than the exact eta
    EXPECT_GT(s.eta.paper_passes, 1u);
    EXPECT_LT(s.eta.eta_paper, s.eta.eta_paper_one_pass);
    EXPECT_LE(s.eta.eta_paper, s.eta.eta_exact * (1.0 + 1e-9));
    expect_scaled_inside(plan, p, model, s.eta.eta_paper, "paper eta");
    EXPECT_EQ(0.0, s.paper_excess_nm);
    EXPECT_DOUBLE_EQ(plan.header.eta_paper, s.eta.eta_paper);
    EXPECT_DOUBLE_EQ(s.duration_paper_s, 17.0 / s.eta.eta_paper);
}

// On the robot of Table 1 the floor binds first: the torque-bound variant
// (3.6 s nominal, 1.47 x the drives' limit) is slowed by the grip of the
// driven wheels, and the scaled run keeps every row: the friction it needs
// is at most the floor's less the margin, every contact keeps its least
// normal force, and a little more eta breaks a contact row.
TEST(PlannerPlan, TheFloorBindsTheTorqueBoundVariantAndEveryRowHolds)
{
    const wmr_params p = load_config("default.ini");
    const Plan plan = plan_or_die(p, paper_request(kTorqueBoundDuration, 0));
    const PlanSummary &s = plan.summary;
    std::printf("torque-bound T = %.2f s: eta exact %.4f (drives %.4f, contacts %.4f) bound by %s; friction needed "
                "%.4f nominal, %.4f scaled; least normal force %.1f N nominal, %.1f N scaled\n",
                kTorqueBoundDuration, s.eta.eta_exact, s.eta.eta_torque_exact, s.eta.eta_contact_exact,
                row_name(s.eta.exact_binding_row), s.friction_needed_n, s.friction_needed_exact, s.min_normal_force_n,
                s.min_normal_force_exact_n);
    EXPECT_LT(s.eta.eta_contact_exact, s.eta.eta_torque_exact);
    EXPECT_EQ(s.eta.eta_exact, s.eta.eta_contact_exact);
    EXPECT_EQ(s.eta.eta_paper, s.eta.eta_exact);
    const Limit binding = row_limit(s.eta.exact_binding_row);
    EXPECT_TRUE(binding == Limit::kGrip || binding == Limit::kNormal) << row_name(s.eta.exact_binding_row);
    const double mu = wmr_plan_friction(&p.robot);
    EXPECT_GT(s.friction_needed_n, mu); // the nominal run asks more than the floor gives
    EXPECT_LE(s.friction_needed_exact, mu * (1.0 + 1e-9));
    EXPECT_GE(s.min_normal_force_exact_n, p.robot.min_normal_force_n * (1.0 - 1e-9));
    int worst = -1;
    EXPECT_LE(scaled_row_excess(plan.samples, plan.rows, s.eta.eta_exact, &worst), 1e-9) << row_name(worst);
    EXPECT_GT(scaled_row_excess(plan.samples, plan.rows, s.eta.eta_exact * (1.0 + 1e-6), &worst), 0.0);
    EXPECT_EQ(row_limit(worst), binding) << row_name(worst);
}

// The plan carries the time-optimal profile (tools/topp): inside
// the limits (with the stage accelerations), inside the caps, and faster than
// either constant eta.
TEST(PlannerPlan, TimeOptimalProfileIsStoredAndKeepsTheLimits)
{
    const wmr_params p = load_config("default.ini");
    PlanRequest req = paper_request(kTorqueBoundDuration, 3001);
    req.time_optimal = true;
    const Plan plan = plan_or_die(p, req);
    ASSERT_TRUE(plan.summary.has_optimal) << plan.summary.optimal_note;
    EXPECT_EQ(plan.header.flags & WMR_PLAN_FLAG_HAS_OPTIMAL, WMR_PLAN_FLAG_HAS_OPTIMAL);
    EXPECT_GT(plan.header.duration_optimal_s, 0.0);
    EXPECT_LT(plan.header.duration_optimal_s, plan.summary.duration_exact_s);
    const auto &s = plan.samples;
    EXPECT_DOUBLE_EQ(s.front().sdot_opt_m_s, 0.0);
    EXPECT_DOUBLE_EQ(s.back().sdot_opt_m_s, 0.0);
    double t = 0.0;
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
        const double v0 = s[k].sdot_opt_m_s, v1 = s[k + 1].sdot_opt_m_s;
        EXPECT_LE(v0, p.control.max_speed_m_s * (1.0 + 1e-9));
        const double u = (v1 * v1 - v0 * v0) / (2.0 * plan.header.ds_m);
        EXPECT_LE(std::fabs(u), p.control.max_accel_m_s2 * (1.0 + 1e-6)) << k;
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double tau = sample_torque_nm(s[k], i, v0, u);
            EXPECT_LE(tau, p.robot.tau_max_nm + 1e-6) << k;
            EXPECT_GE(tau, p.robot.tau_min_nm - 1e-6) << k;
        }
        t += 2.0 * plan.header.ds_m / (v0 + v1);
    }
    EXPECT_NEAR(t, plan.header.duration_optimal_s, 1e-6 * t);
    std::printf("time-optimal %.4f s vs exact eta %.4f s vs paper eta %.4f s (nominal %.2f s)\n",
                plan.header.duration_optimal_s, plan.summary.duration_exact_s, plan.summary.duration_paper_s,
                kTorqueBoundDuration);
}

TEST(PlannerPlan, HeaderAndSerialisationRoundTrip)
{
    const wmr_params p = load_config("default.ini");
    const Plan plan = plan_or_die(p, paper_request(17.0, 1001));
    const std::size_t size = wmr_plan_file_size(plan.header.sample_count);
    std::vector<uint8_t> bytes(size);
    const long n = wmr_plan_serialize(&plan.header, plan.samples.data(), bytes.data(), bytes.size());
    ASSERT_EQ(n, static_cast<long>(size));
    std::vector<wmr_plan_sample> storage(plan.samples.size());
    wmr_plan out;
    char err[512];
    ASSERT_EQ(wmr_plan_parse(bytes.data(), size, &p, "t.bin", storage.data(), storage.size(), &out, err, sizeof err), 0)
        << err;
    EXPECT_EQ(out.header.model_hash, wmr_model_hash(&p.robot, &p.weights));
    EXPECT_DOUBLE_EQ(out.samples[500].a_nm_s2_m[1], plan.samples[500].a_nm_s2_m[1]);
    EXPECT_DOUBLE_EQ(out.header.goal_pose[2], 90.0 * kDeg);
    // the plan is for this configuration only
    const wmr_params other = load_config("load20.ini");
    EXPECT_EQ(
        wmr_plan_parse(bytes.data(), size, &other, "t.bin", storage.data(), storage.size(), &out, err, sizeof err),
        -ESTALE);
}

TEST(PlannerPlan, BadRequestsAreRejectedWithTheFieldAndValue)
{
    const wmr_params p = load_config("default.ini");
    Plan plan;
    std::string err;
    PlanRequest r = paper_request(0.9, 100);
    EXPECT_EQ(make_plan(p, r, &plan, &err), -EINVAL);
    EXPECT_NE(err.find("duration = 0.9"), std::string::npos) << err;
    r = paper_request(17.0, 1);
    EXPECT_EQ(make_plan(p, r, &plan, &err), -EINVAL);
    EXPECT_NE(err.find("samples = 1"), std::string::npos) << err;
    r = paper_request(17.0, 100);
    r.goal = r.start;
    EXPECT_EQ(make_plan(p, r, &plan, &err), -EINVAL);
    EXPECT_NE(err.find("goal"), std::string::npos) << err;
    r = paper_request(17.0, 100);
    r.ramp_s = std::nan("");
    EXPECT_EQ(make_plan(p, r, &plan, &err), -EINVAL);
    EXPECT_NE(err.find("ramp"), std::string::npos) << err;
    // a Coulomb friction larger than the limit: infeasible even at rest
    wmr_params q = p;
    q.robot.coulomb_nm = 40.0;
    EXPECT_EQ(make_plan(q, paper_request(17.0, 100), &plan, &err), -ERANGE);
    EXPECT_NE(err.find("current max right is exceeded by"), std::string::npos) << err;
    EXPECT_NE(err.find("at rest"), std::string::npos) << err;
    // a floor too slippery for the rolling resistance at rest, and a normal
    // force floor above the robot's weight: named the same way
    q = p;
    q.robot.min_normal_force_n = 2000.0;
    EXPECT_EQ(make_plan(q, paper_request(17.0, 100), &plan, &err), -ERANGE);
    EXPECT_NE(err.find("normal right wheel is exceeded by"), std::string::npos) << err;
}

// A plan whose nominal torques are so far beyond the limits that the
// scaled run would take more than 1 / kMinEta times its nominal duration is
// refused (docs/planner.md, "Plans absurd for the robot"), naming eta and
// the time law; so are goals beyond the coordinate bound, and no "nan".
TEST(PlannerPlan, PlansAbsurdForTheRobotAreRefusedWithTheReason)
{
    const wmr_params p = load_config("default.ini");
    Plan plan;
    std::string err;
    wmr_params weak = p; /* a drive that can barely hold the constant friction */
    weak.robot.tau_max_nm = 0.045;
    weak.robot.tau_min_nm = -0.045;
    const int rc = make_plan(weak, paper_request(17.0, 2001), &plan, &err);
    std::printf("tau_max 0.045 N m: rc %d, eta_exact %g: %s\n", rc, plan.summary.eta.eta_exact, err.c_str());
    EXPECT_EQ(rc, -ERANGE) << err;
    EXPECT_NE(err.find("eta"), std::string::npos) << err;
    EXPECT_NE(err.find("duration"), std::string::npos) << err;

    PlanRequest far = paper_request(17.0, 2001);
    far.goal = Pose2{1e300, 0.0, 0.0};
    err.clear();
    EXPECT_EQ(make_plan(p, far, &plan, &err), -EINVAL) << err;
    std::printf("goal 1e300,0,0: %s\n", err.c_str());
    EXPECT_NE(err.find("goal"), std::string::npos) << err;
    EXPECT_NE(err.find("1e+300"), std::string::npos) << err;
    EXPECT_EQ(err.find("nan"), std::string::npos) << err;
}

} // namespace

namespace {

/* The rows of every point of a grid of fine_n points along the plan's path,
 * from the model evaluated there (not interpolated), with the controller's
 * reserves when reserved. */
std::vector<SampleRows> rows_on_grid(const Plan &plan, const wmr_params &p, const PlanRequest &req, unsigned fine_n,
                                     bool reserved)
{
    const Model model(p.robot, p.weights);
    const QuinticPath path(req.start, req.goal, plan.summary.shape);
    const std::vector<PathSample> ps = path.resample(fine_n);
    std::vector<SampleRows> rows(fine_n);
    for (unsigned j = 0; j < fine_n; ++j) {
        sample_rows(model.path_tables(ps[j].kappa_1_m, ps[j].dkappa_ds_1_m2), ps[j].kappa_1_m, p.robot, &rows[j]);
        for (int r = 0; r < kRows && reserved; ++r) {
            rows[j][static_cast<std::size_t>(r)] = controller_reserve(r, rows[j][static_cast<std::size_t>(r)], p);
        }
    }
    return rows;
}

/* The worst relative excess of the plan's time-optimal profile over the
 * model's rows at `refine` points per stage (x = sdot^2 linear in s, u
 * constant: what the firmware's interpolation drives). */
double worst_between_samples(const Plan &plan, const std::vector<SampleRows> &fine, unsigned refine, int *worst_row)
{
    const std::vector<wmr_plan_sample> &s = plan.samples;
    const double ds = plan.summary.ds_m;
    double worst = -1.0;
    for (std::size_t k = 0; k + 1u < s.size(); ++k) {
        const double x0 = s[k].sdot_opt_m_s * s[k].sdot_opt_m_s, x1 = s[k + 1u].sdot_opt_m_s * s[k + 1u].sdot_opt_m_s;
        const double u = (x1 - x0) / (2.0 * ds);
        for (unsigned m = 0; m <= refine; ++m) {
            const double y = std::sqrt(std::fmax(0.0, x0 + (x1 - x0) * m / refine));
            for (int r = 0; r < kRows; ++r) {
                const LimitRow &row = fine[k * refine + m][static_cast<std::size_t>(r)];
                const double scale =
                    std::fabs(row.a * u) + std::fabs(row.b * y * y) + std::fabs(row.c * y) + std::fabs(row.d);
                const double rel = row.value(y, u) / scale;
                if (rel > worst) {
                    worst = rel;
                    *worst_row = r;
                }
            }
        }
    }
    return worst;
}

} // namespace

// The time-optimal profile under every limit row, on a grip-bound run (the
// robot of Table 1, the paper's path in 3.6 s) and a torque-bound one (the
// weak motors, 17 s): within 1 % of the brute-force reference of tests/topp
// integrated on a grid 20x finer with the model evaluated there, and on a
// grid 10x finer no physical row is exceeded anywhere between the samples.
TEST(PlannerPlan, TimeOptimalUnderEveryLimitMatchesTheReferenceAndHoldsBetweenSamples)
{
    const struct {
        const char *cfg;
        double duration_s;
    } cases[] = {{"default.ini", kTorqueBoundDuration}, {"weak.ini", 17.0}};
    for (const auto &c : cases) {
        const wmr_params p = load_config(c.cfg);
        PlanRequest req = paper_request(c.duration_s, 1001);
        req.time_optimal = true;
        const Plan plan = plan_or_die(p, req);
        ASSERT_TRUE(plan.summary.has_optimal) << plan.summary.optimal_note;
        const unsigned n = plan.summary.samples, fine_n = 20u * (n - 1u) + 1u;
        const std::vector<SampleRows> fine = rows_on_grid(plan, p, req, fine_n, true);
        const reference::Limits lim{-1.0, 1.0, p.control.max_speed_m_s, p.control.max_accel_m_s2};
        const double h = plan.summary.length_m / static_cast<double>(fine_n - 1u);
        const auto no_drives = [](double) { return wmr::topp::testing::Coeffs{}; };
        const auto rows_at = [&](double s_m, std::vector<wmr::topp::Row> *out) {
            const SampleRows &r = fine[static_cast<std::size_t>(std::lround(s_m / h))];
            for (const LimitRow &l : r) {
                out->push_back(wmr::topp::Row{l.a, l.b, l.c, l.d});
            }
        };
        const reference::Profile ref =
            reference::solve(no_drives, plan.summary.length_m, fine_n, lim, 0.0, 0.0, rows_at);
        const double rel = plan.summary.duration_optimal_s / ref.duration_s - 1.0;
        const std::vector<SampleRows> physical = rows_on_grid(plan, p, req, 10u * (n - 1u) + 1u, false);
        int row = -1;
        const double excess = worst_between_samples(plan, physical, 10u, &row);
        std::printf("%s, T = %.1f s: time-optimal %.4f s, reference %.4f s (%+.3f %%); worst row between samples "
                    "(10x finer) %.3g of its scale (%s)\n",
                    c.cfg, c.duration_s, plan.summary.duration_optimal_s, ref.duration_s, 100.0 * rel, excess,
                    row_name(row));
        EXPECT_LE(std::fabs(rel), 0.01) << c.cfg;
        EXPECT_LE(excess, 0.0) << c.cfg << ": " << row_name(row);
    }
}
