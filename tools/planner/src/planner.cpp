/* The offline planner (docs/planner.md). */
#include "wmr/planner/planner.hpp"

#include "wmr/json.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "wmr/step.h"

#include "wmr/topp.hpp"

namespace wmr {
namespace planner {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string gnum(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

std::string fnum(double v, int prec)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", prec, v);
    return buf;
}

/* Smallest positive root of A x^2 + C x + E = 0; +inf if none. */
double smallest_positive_root(double A, double C, double E)
{
    double best = kInf;
    if (!(std::fabs(A) > 0.0)) {
        if (std::fabs(C) > 0.0) {
            const double x = -E / C;
            if (x > 0.0) {
                best = x;
            }
        }
        return best;
    }
    const double disc = C * C - 4.0 * A * E;
    if (disc < 0.0) {
        return best;
    }
    const double sq = std::sqrt(disc);
    const double q = -0.5 * (C + ((C >= 0.0) ? sq : -sq));
    const double r1 = q / A;
    const double r2 = (std::fabs(q) > 0.0) ? E / q : r1;
    if (r1 > 0.0) {
        best = std::fmin(best, r1);
    }
    if (r2 > 0.0) {
        best = std::fmin(best, r2);
    }
    return best;
}

/* Whether g(x) = q x^2 + p x + d with d < 0 surely has no root in (0, t):
 * convex (or linear) with g(t) <= 0; concave and falling at 0; concave with
 * its largest value on [0, t] below -1e-9 |d| (a margin far above the
 * rounding, so that a root the solver would find is never skipped). A row
 * that cannot bind before the best bound so far is skipped (its root would
 * lose the strict comparison anyway). */
bool no_root_below(double q, double p, double d, double t)
{
    if (!(d < 0.0)) {
        return false;
    }
    if (q >= 0.0) {
        return (q * t + p) * t + d <= 0.0;
    }
    if (p <= 0.0) {
        return true;
    }
    const double vertex = -p / (2.0 * q), x = (vertex < t) ? vertex : t;
    return (q * x + p) * x + d <= 1e-9 * d;
}

bool finite_pose(const Pose2 &p)
{
    return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.theta_rad);
}

bool pose_in_bounds(const Pose2 &p)
{
    return std::fabs(p.x_m) <= kMaxPoseCoordinateM && std::fabs(p.y_m) <= kMaxPoseCoordinateM;
}

/* The fastest the robot can go [m/s]: the firmware's wheel-speed limit
 * (wmr_step_config_defaults, the encoder-jump and velocity checks) at the rim. */
double wheel_speed_limit_m_s(const wmr_params &params, double *max_wheel_speed_rad_s)
{
    wmr_step_config cfg;
    wmr_step_config_defaults(&cfg, &params, nullptr);
    *max_wheel_speed_rad_s = cfg.max_wheel_speed_rad_s;
    return cfg.max_wheel_speed_rad_s * params.robot.wheel_radius_m;
}

/* The geometry and speed of the nominal law against the robot (limits.hpp):
 * 0 or -ERANGE with the reason. */
int check_scale(const wmr_params &params, const PlanRequest &req, unsigned n, double length_m, double cruise_m_s,
                std::string *msg)
{
    double wheel_rad_s = 0.0;
    const double v_max = wheel_speed_limit_m_s(params, &wheel_rad_s);
    const double ds_m = length_m / static_cast<double>(n - 1u);
    const double ds_max_m = kMaxSampleSpacingCycles * v_max / params.loop.rate_hz;
    const std::string limit = "the wheel-speed limit " + gnum(v_max) + " m/s (max_wheel_speed_rad_s " +
                              gnum(wheel_rad_s) + " x wheel_radius_m " + gnum(params.robot.wheel_radius_m) + ")";
    if (!(ds_m <= ds_max_m)) {
        *msg = "samples = " + std::to_string(n) + " (--samples / --dt-sampling): sample spacing " + gnum(ds_m) +
               " m on a path of " + gnum(length_m) + " m exceeds " + gnum(ds_max_m) + " m, " +
               gnum(kMaxSampleSpacingCycles) + " control cycles ([loop] rate_hz " + gnum(params.loop.rate_hz) +
               ") at " + limit + ": give more samples or a shorter path (docs/planner.md)";
        return -ERANGE;
    }
    if (!(cruise_m_s <= v_max)) {
        *msg = "cruise speed " + gnum(cruise_m_s) + " m/s of the nominal law (a path of " + gnum(length_m) +
               " m in --duration " + gnum(req.duration_s) + " s with --ramp " + gnum(req.ramp_s) + " s) exceeds " +
               limit + ": give a longer --duration or a shorter path (docs/planner.md)";
        return -ERANGE;
    }
    return 0;
}

} // namespace

double sample_torque_nm(const wmr_plan_sample &s, unsigned wheel, double sdot_m_s, double sddot_m_s2)
{
    return s.a_nm_s2_m[wheel] * sddot_m_s2 + s.b_nm_s2_m2[wheel] * sdot_m_s * sdot_m_s + s.c_nm_s_m[wheel] * sdot_m_s +
           s.d_nm[wheel];
}

namespace {

/* The paper's bound on eta^2 from one torque (4-7): the available torque at
 * the motor's speed over the torque; +inf when the torque is 0. */
double paper_eta2_bound(const wmr_robot &r, unsigned i, double kappa_1_m, double sdot_m_s, double tau_nm)
{
    double lo = 0.0, hi = 0.0;
    wmr_motor_torque_range(&r, motor_speed_per_sdot(r, static_cast<int>(i), kappa_1_m) * sdot_m_s, &lo, &hi);
    if (tau_nm > 0.0) {
        return hi / tau_nm;
    }
    return (tau_nm < 0.0) ? lo / tau_nm : kInf;
}

/* The largest eta keeping row g(eta) = A eta^2 + C eta + D <= 0 from 0 on
 * (4-4: acceleration and sdot^2 terms scale with eta^2, sdot terms with
 * eta, the constant not at all); +inf when it is surely not below t. */
double row_eta(const LimitRow &row, const wmr_plan_sample &s, double t)
{
    const double A = row.a * s.sddot_nominal_m_s2 + row.b * s.sdot_nominal_m_s * s.sdot_nominal_m_s;
    const double C = row.c * s.sdot_nominal_m_s;
    return no_root_below(A, C, row.d, t) ? kInf : smallest_positive_root(A, C, row.d);
}

/* (4-7) once, then again on the scaled trajectory's torques until every one
 * is inside (sec. 4.2): friction does not shrink with eta^2, so one pass can
 * still ask more than the limit (docs/model.md). Returns eta^2. */
double paper_eta2_passes(const std::vector<wmr_plan_sample> &samples, const wmr_robot &r, double eta2, unsigned *passes)
{
    for (*passes = 1; *passes < 100; ++*passes) {
        const double eta_now = std::sqrt(eta2);
        double factor = kInf;
        for (const wmr_plan_sample &s : samples) {
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                const double v = eta_now * s.sdot_nominal_m_s;
                const double tau = sample_torque_nm(s, i, v, eta2 * s.sddot_nominal_m_s2);
                factor = std::fmin(factor, paper_eta2_bound(r, i, s.dtheta_ds_1_m, v, tau));
            }
        }
        if (!(factor < 1.0)) {
            break; /* feasible: every scaled torque is inside */
        }
        /* tighten by a hair more than the bound so the pass sequence ends */
        eta2 *= factor * (1.0 - 1e-12);
    }
    return eta2;
}

/* The caps of [control] on the nominal law's peaks. */
void eta_caps(const std::vector<wmr_plan_sample> &samples, const wmr_params &params, EtaResult *e)
{
    double max_sdot = 0.0, max_sddot = 0.0;
    for (const wmr_plan_sample &s : samples) {
        max_sdot = std::fmax(max_sdot, s.sdot_nominal_m_s);
        max_sddot = std::fmax(max_sddot, std::fabs(s.sddot_nominal_m_s2));
    }
    e->eta_cap_speed = (max_sdot > 0.0) ? params.control.max_speed_m_s / max_sdot : kInf;
    e->eta_cap_accel = (max_sddot > 0.0) ? std::sqrt(params.control.max_accel_m_s2 / max_sddot) : kInf;
}

/* The exact eta of every row: the drives' and the contacts' apart, and the
 * row and sample that bind the smaller. */
void eta_rows(const std::vector<wmr_plan_sample> &samples, const std::vector<SampleRows> &rows, EtaResult *e)
{
    e->eta_torque_exact = e->eta_contact_exact = kInf;
    double best = kInf;
    for (std::size_t k = 0; k < samples.size(); ++k) {
        for (int j = 0; j < kRows; ++j) {
            double &kind = contact_row(j) ? e->eta_contact_exact : e->eta_torque_exact;
            /* best <= kind: a row not below its kind's bound changes nothing */
            const double eta = row_eta(rows[k][static_cast<std::size_t>(j)], samples[k], kind);
            kind = (eta < kind) ? eta : kind; /* fmin: eta is never NaN */
            if (eta < best) {
                best = eta;
                e->exact_binding_sample = static_cast<unsigned>(k);
                e->exact_binding_row = j;
            }
        }
    }
}

} // namespace

EtaResult compute_eta(const std::vector<wmr_plan_sample> &samples, const std::vector<SampleRows> &rows,
                      const wmr_params &params)
{
    const wmr_robot &r = params.robot;
    EtaResult e;
    eta_caps(samples, params, &e);
    eta_rows(samples, rows, &e);
    double eta2 = kInf;
    int paper_row = -1;
    for (std::size_t k = 0; k < samples.size(); ++k) {
        const wmr_plan_sample &s = samples[k];
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double tau = sample_torque_nm(s, i, s.sdot_nominal_m_s, s.sddot_nominal_m_s2);
            const double bound = paper_eta2_bound(r, i, s.dtheta_ds_1_m, s.sdot_nominal_m_s, tau);
            if (bound < eta2) {
                eta2 = bound;
                e.paper_binding_sample = static_cast<unsigned>(k);
                paper_row = static_cast<int>(2u * i) + (tau < 0.0 ? 1 : 0);
            }
        }
    }
    e.eta2_torque_paper = eta2;
    const double cap = std::fmin(e.eta_cap_speed, e.eta_cap_accel);
    e.eta_paper_one_pass = std::fmin(std::sqrt(eta2), cap);
    const double eta_rule = std::sqrt(paper_eta2_passes(samples, r, std::fmin(eta2, cap * cap), &e.paper_passes));
    /* the rule knows the drives only: the floor and the contacts bound it too */
    e.eta_paper = std::fmin(eta_rule, e.eta_contact_exact);
    e.paper_binding_row = (eta_rule >= cap) ? -1 : paper_row;
    if (e.eta_contact_exact < eta_rule) {
        e.paper_binding_row = e.exact_binding_row;
        e.paper_binding_sample = e.exact_binding_sample;
    }
    const double eta_x = std::fmin(e.eta_torque_exact, e.eta_contact_exact);
    e.eta_exact = std::fmin(eta_x, cap);
    if (cap <= eta_x) {
        e.exact_binding_row = -1;
    }
    return e;
}

double scaled_row_excess(const std::vector<wmr_plan_sample> &samples, const std::vector<SampleRows> &rows, double eta,
                         int *worst_row)
{
    double worst = -kInf;
    for (std::size_t k = 0; k < samples.size(); ++k) {
        const wmr_plan_sample &s = samples[k];
        for (int j = 0; j < kRows; ++j) {
            const double g =
                rows[k][static_cast<std::size_t>(j)].value(eta * s.sdot_nominal_m_s, eta * eta * s.sddot_nominal_m_s2);
            if (g > worst) {
                worst = g;
                if (worst_row != nullptr) {
                    *worst_row = j;
                }
            }
        }
    }
    return worst;
}

double scaled_excess_nm(const std::vector<wmr_plan_sample> &samples, const wmr_robot &robot, double eta,
                        double *peak_nm)
{
    double worst = 0.0, peak = 0.0;
    for (const wmr_plan_sample &s : samples) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            /* (4-4): sdot -> eta sdot, sddot -> eta^2 sddot at the same s */
            const double tau = sample_torque_nm(s, i, eta * s.sdot_nominal_m_s, eta * eta * s.sddot_nominal_m_s2);
            peak = std::fmax(peak, std::fabs(tau));
            worst = std::fmax(worst, std::fmax(tau - robot.tau_max_nm, robot.tau_min_nm - tau));
        }
    }
    if (peak_nm != nullptr) {
        *peak_nm = peak;
    }
    return worst;
}

namespace {

/* The request's checks; on success *n is the sample count. 0, or -EINVAL with
 * the reason in *msg. */
int check_request(const PlanRequest &req, unsigned *n, std::string *msg)
{
    if (!finite_pose(req.start)) {
        *msg = "start pose: not finite";
        return -EINVAL;
    }
    if (!finite_pose(req.goal)) {
        *msg = "goal pose: not finite";
        return -EINVAL;
    }
    if (!pose_in_bounds(req.start) || !pose_in_bounds(req.goal)) {
        const Pose2 &p = pose_in_bounds(req.start) ? req.goal : req.start;
        *msg = std::string(pose_in_bounds(req.start) ? "goal" : "start") + " pose (" + gnum(p.x_m) + ", " +
               gnum(p.y_m) + "): coordinates beyond +-" + gnum(kMaxPoseCoordinateM) + " m (docs/planner.md)";
        return -EINVAL;
    }
    if (std::hypot(req.goal.x_m - req.start.x_m, req.goal.y_m - req.start.y_m) < 1e-3) {
        *msg = "goal: within 1 mm of the start; a path needs distance";
        return -EINVAL;
    }
    if (!(req.ramp_s > 0.0) || !std::isfinite(req.ramp_s)) {
        *msg = "ramp = " + gnum(req.ramp_s) + " s: must be finite and > 0";
        return -EINVAL;
    }
    if (!(req.duration_s > 2.0 * req.ramp_s) || !std::isfinite(req.duration_s)) {
        *msg = "duration = " + gnum(req.duration_s) + " s: must be finite and longer than two ramps (" +
               gnum(2.0 * req.ramp_s) + " s)";
        return -EINVAL;
    }
    double n_d = static_cast<double>(req.samples);
    if (req.samples == 0u) {
        if (!(req.dt_sampling_s > 0.0) || !std::isfinite(req.dt_sampling_s)) {
            *msg = "dt-sampling = " + gnum(req.dt_sampling_s) + " s: must be finite and > 0";
            return -EINVAL;
        }
        n_d = std::round(req.duration_s / req.dt_sampling_s) + 1.0;
    }
    if (!(n_d >= WMR_PLAN_MIN_SAMPLES && n_d <= WMR_PLAN_MAX_SAMPLES)) {
        *msg = "samples = " + fnum(n_d, 0) + ": must be in [" + std::to_string(WMR_PLAN_MIN_SAMPLES) + ", " +
               std::to_string(WMR_PLAN_MAX_SAMPLES) + "]";
        return -EINVAL;
    }
    *n = static_cast<unsigned>(n_d);
    return 0;
}

/* The sampled path must be smooth: heading steps small, and it arrives with
 * the goal heading (a cusp would flip it by pi). 0, or -ERANGE (said in *msg). */
int check_smooth(const std::vector<PathSample> &ps, const PlanRequest &req, std::string *msg)
{
    double worst_step = 0.0;
    for (size_t k = 1; k < ps.size(); ++k) {
        worst_step = std::fmax(worst_step, std::fabs(ps[k].theta_rad - ps[k - 1u].theta_rad));
    }
    const double two_pi = 6.283185307179586;
    const double d_end = ps.back().theta_rad - req.goal.theta_rad;
    const double miss = std::fabs(d_end - two_pi * std::round(d_end / two_pi));
    if (worst_step > 0.2 || miss > 1e-6) {
        *msg = "path from (" + gnum(req.start.x_m) + ", " + gnum(req.start.y_m) + ") to (" + gnum(req.goal.x_m) + ", " +
               gnum(req.goal.y_m) + "): no smooth quintic found (heading step " + gnum(worst_step) +
               " rad, goal heading missed by " + gnum(miss) +
               " rad): the quintic family cannot join these poses (docs/path.md)";
        return -ERANGE;
    }
    return 0;
}

/* Sample k of the plan: the path's geometry, the nominal time law and the
 * inverse-dynamics tables tau = a sddot + b sdot^2 + c sdot + d (the
 * paper's method, section 3), the tables of every unknown and the limit rows
 * made of them; the peak torques and the contact demand of the nominal law. */
void fill_sample(const Model &model, const wmr_robot &robot, const TrapezoidProfile &prof, const PlanRequest &req,
                 const PathSample &p, bool last, std::size_t k, Plan *plan)
{
    wmr_plan_sample *s = &plan->samples[k];
    PlanSummary *sum = &plan->summary;
    *s = wmr_plan_sample{};
    s->s_m = p.s_m;
    s->x_m = p.x_m;
    s->y_m = p.y_m;
    s->theta_rad = p.theta_rad;
    s->dx_ds = p.dx_ds;
    s->dy_ds = p.dy_ds;
    s->dtheta_ds_1_m = p.kappa_1_m;
    s->d2x_ds2_1_m = p.d2x_ds2_1_m;
    s->d2y_ds2_1_m = p.d2y_ds2_1_m;
    s->d2theta_ds2_1_m2 = p.dkappa_ds_1_m2;
    s->t_nominal_s = last ? req.duration_s : prof.t_at(p.s_m);
    s->sdot_nominal_m_s = last ? 0.0 : prof.sdot_at(p.s_m);
    s->sddot_nominal_m_s2 = prof.sddot_at(p.s_m);
    const PathTables &tab = plan->tables[k] = model.path_tables(p.kappa_1_m, p.dkappa_ds_1_m2);
    sample_rows(tab, p.kappa_1_m, robot, &plan->rows[k]);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const int row = static_cast<int>(i);
        s->a_nm_s2_m[i] = tab(row, 0);
        s->b_nm_s2_m2[i] = tab(row, 1);
        s->c_nm_s_m[i] = tab(row, 2);
        s->d_nm[i] = tab(row, 3);
        const double tau = sample_torque_nm(*s, i, s->sdot_nominal_m_s, s->sddot_nominal_m_s2);
        if (std::fabs(tau) > sum->peak_torque_nm[i]) {
            sum->peak_torque_nm[i] = std::fabs(tau);
            sum->peak_torque_signed_nm[i] = tau;
        }
    }
    sum->max_abs_kappa_1_m = std::fmax(sum->max_abs_kappa_1_m, std::fabs(p.kappa_1_m));
}

/* Every sample must be feasible at rest: every row's constant inside.
 * Sample k (asked as it is filled, while its rows are in the cache): 0, or
 * -ERANGE naming the row. */
int check_at_rest(const Plan &plan, size_t k, std::string *msg)
{
    for (int j = 0; j < kRows; ++j) {
        const double d = plan.rows[k][static_cast<std::size_t>(j)].d;
        if (!(d < 0.0)) {
            *msg = "sample " + std::to_string(k) + " (s = " + fnum(plan.samples[k].s_m, 4) + " m): " + row_name(j) +
                   " is exceeded by " + gnum(d) + " at rest: no speed keeps it (docs/planner.md)";
            return -ERANGE;
        }
    }
    return 0;
}

/* The worst contact demand of the samples scaled by each of eta[0..count):
 * the friction the driven wheels need and the least normal force, as
 * contact_demand gives them, in one pass over the tables. hypot only where
 * the plain sqrt(f_x^2 + f_y^2) (within 1e-15 of it) comes within 1e-9 of the
 * worst so far: the same maxima. */
void scaled_demands(const Plan &plan, const double *eta, int count, ContactDemand *worst)
{
    constexpr int fx[WMR_WHEELS] = {kFx0, kFx1}, fy[WMR_WHEELS] = {kFy0, kFy1}, fz[WMR_WHEELS] = {kFz0, kFz1};
    constexpr int normal[4] = {kFz0, kFz1, kNormalFront, kNormalRear};
    for (int e = 0; e < count; ++e) {
        worst[e] = ContactDemand{};
        worst[e].min_normal_n = kInf;
    }
    for (size_t k = 0; k < plan.samples.size(); ++k) {
        const wmr_plan_sample &s = plan.samples[k];
        for (int e = 0; e < count; ++e) {
            const double sdot = eta[e] * s.sdot_nominal_m_s, sddot = eta[e] * eta[e] * s.sddot_nominal_m_s2;
            const VecX x = plan.tables[k] * Eigen::Vector4d(sddot, sdot * sdot, sdot, 1.0);
            ContactDemand &w = worst[e];
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                const double f_x = x(fx[i]), f_y = x(fy[i]), f_z = x(fz[i]);
                if (!(f_z > 0.0)) {
                    w.friction_needed[i] = kInf;
                } else if (!(std::sqrt(f_x * f_x + f_y * f_y) / f_z < w.friction_needed[i] * (1.0 - 1e-9))) {
                    w.friction_needed[i] = std::fmax(w.friction_needed[i], std::hypot(f_x, f_y) / f_z);
                }
            }
            for (const int j : normal) {
                w.min_normal_n = std::fmin(w.min_normal_n, x(j));
            }
        }
    }
}

double max_friction(const ContactDemand &c)
{
    return std::fmax(c.friction_needed[0], c.friction_needed[1]);
}

/* The eta scalers (section 4) and what they give: durations, peaks, the
 * contact demand at each eta. 0, or -ERANGE when the smaller eta is below
 * the floor kMinEta (an absurd plan: docs/planner.md). */
int scale_plan(Plan *plan, const wmr_params &params, const PlanRequest &req, std::string *msg)
{
    PlanSummary &sum = plan->summary;
    sum.eta = compute_eta(plan->samples, plan->rows, params);
    const bool exact_low = sum.eta.eta_exact < sum.eta.eta_paper;
    const double eta = exact_low ? sum.eta.eta_exact : sum.eta.eta_paper;
    if (!(eta >= kMinEta)) {
        const int row = exact_low ? sum.eta.exact_binding_row : sum.eta.paper_binding_row;
        *msg = std::string(exact_low ? "eta (exact) " : "eta (paper rule) ") + gnum(eta) + " is below the floor " +
               gnum(kMinEta) + ", bound by " + row_name(row) + ": the scaled run would take " +
               gnum(req.duration_s / eta) + " s for --duration " + gnum(req.duration_s) + " s (nominal peak torque " +
               gnum(std::fmax(sum.peak_torque_nm[0], sum.peak_torque_nm[1])) + " N m, limits " +
               gnum(params.robot.tau_min_nm) + " .. " + gnum(params.robot.tau_max_nm) +
               " N m): give a longer --duration or --ramp (docs/planner.md)";
        return -ERANGE;
    }
    sum.duration_paper_s = req.duration_s / sum.eta.eta_paper;
    sum.duration_exact_s = req.duration_s / sum.eta.eta_exact;
    sum.paper_excess_nm = scaled_excess_nm(plan->samples, params.robot, sum.eta.eta_paper, &sum.peak_paper_nm);
    sum.paper_one_pass_excess_nm = scaled_excess_nm(plan->samples, params.robot, sum.eta.eta_paper_one_pass, nullptr);
    (void)scaled_excess_nm(plan->samples, params.robot, sum.eta.eta_exact, &sum.peak_exact_nm);
    const double etas[3] = {1.0, sum.eta.eta_paper, sum.eta.eta_exact};
    ContactDemand demand[3];
    scaled_demands(*plan, etas, 3, demand);
    const ContactDemand &nominal = demand[0], &paper = demand[1], &exact = demand[2];
    sum.min_normal_force_n = nominal.min_normal_n;
    sum.friction_needed_n = max_friction(nominal);
    sum.min_normal_force_paper_n = paper.min_normal_n;
    sum.friction_needed_paper = max_friction(paper);
    sum.min_normal_force_exact_n = exact.min_normal_n;
    sum.friction_needed_exact = max_friction(exact);
    return 0;
}

} // namespace

LimitRow controller_reserve(int row, const LimitRow &r, const wmr_params &params)
{
    /* the rows bulge between the samples by second order in ds: 1e-4 of the
     * row's constant covers it at ds = 1 cm and finer (docs/time-optimal.md) */
    constexpr double kBetweenSamples = 1e-4;
    const bool contact = contact_row(row);
    const double fall = (r.a < 0.0) ? -r.a * params.control.rate_decel_1_s : 0.0;
    const double margin = contact ? 0.0 : params.control.feedback_margin_nm;
    return LimitRow{r.a, r.b, r.c + fall, r.d + margin + kBetweenSamples * std::fabs(r.d)};
}

topp::Problem time_optimal_problem(const Plan &plan, const wmr_params &params)
{
    topp::Problem pr;
    pr.ds_m = plan.summary.ds_m;
    pr.rows_per_sample = kRows;
    pr.rows.reserve(plan.rows.size() * static_cast<std::size_t>(kRows));
    for (const SampleRows &rows : plan.rows) {
        for (int j = 0; j < kRows; ++j) {
            const LimitRow r = controller_reserve(j, rows[static_cast<std::size_t>(j)], params);
            pr.rows.push_back(topp::Row{r.a, r.b, r.c, r.d});
        }
    }
    for (int j = 0; j < kRows; ++j) {
        pr.row_names.emplace_back(row_name(j));
    }
    pr.sdot_max_m_s = params.control.max_speed_m_s;
    pr.sddot_max_m_s2 = params.control.max_accel_m_s2;
    pr.collocation = topp::Collocation::kBothEnds;
    return pr;
}

namespace {

/* The plan's code of a stage's binding constraint (topp::Result::binding). */
double optimal_limit_code(int binding)
{
    std::size_t code = WMR_LIMIT_CODE(WMR_LIMIT_AHEAD, 0u);
    if (binding >= 0) {
        code = row_limit_code(binding);
    } else if (binding == topp::kBindSpeedCap) {
        code = WMR_LIMIT_CODE(WMR_LIMIT_SPEED_CAP, 0u);
    } else if (binding == topp::kBindAccelCap) {
        code = WMR_LIMIT_CODE(WMR_LIMIT_ACCEL_CAP, 0u);
    }
    return static_cast<double>(code);
}

/* The time-optimal profile (tools/topp, docs/time-optimal.md) under every
 * limit row into the samples' sdot_opt_m_s and limit_optimal; the header
 * flag it earns (0 when not made, with the reason in the summary's
 * optimal_note). */
uint32_t add_time_optimal(Plan *plan, const wmr_params &params, const PlanRequest &req)
{
    PlanSummary &sum = plan->summary;
    if (!req.time_optimal) {
        sum.optimal_note = "not requested (--no-optimal)";
        return 0u;
    }
    const size_t n = plan->samples.size();
    const topp::Problem pr = time_optimal_problem(*plan, params);
    topp::Result res;
    std::string terr;
    const int rc = topp::solve(pr, &res, &terr);
    if (rc != 0 || res.sdot_m_s.size() != n) {
        sum.optimal_note = "time-optimal solver failed (" + std::to_string(rc) + "): " + terr;
        return 0u;
    }
    double peak = 0.0;
    for (size_t k = 0; k < n; ++k) {
        wmr_plan_sample &s = plan->samples[k];
        s.sdot_opt_m_s = res.sdot_m_s[k];
        if (k + 1u == n) {
            s.limit_optimal = 0.0;
            continue;
        }
        s.limit_optimal = optimal_limit_code(res.binding[k]);
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            peak = std::fmax(peak, std::fabs(sample_torque_nm(s, i, res.sdot_m_s[k], res.sddot_m_s2[k])));
        }
    }
    sum.has_optimal = true;
    sum.duration_optimal_s = res.duration_s;
    sum.peak_optimal_nm = peak;
    sum.optimal_violation_nm = res.max_row_violation;
    return WMR_PLAN_FLAG_HAS_OPTIMAL;
}

/* Row r's bound on the progress rate at speed v and the accelerations acc
 * (rate constant and falling at the slope g); +inf when it is surely not
 * below t (no_root_below). */
double row_rate(const LimitRow &r, double v, const double *acc, unsigned na, double g, double t)
{
    double lam = kInf;
    for (unsigned a = 0; a < na; ++a) {
        const double q = r.a * acc[a] + r.b * v * v, p0 = r.c * v, p1 = (r.c - r.a * g) * v;
        if (no_root_below(q, p0, r.d, t) && no_root_below(q, p1, r.d, t)) {
            continue;
        }
        /* fmin without the library call: the roots are never NaN */
        const double r0 = smallest_positive_root(q, p0, r.d), r1 = smallest_positive_root(q, p1, r.d);
        const double m = (r1 < r0) ? r1 : r0;
        lam = (m < lam) ? m : lam;
    }
    return lam;
}

/* The largest progress rate the rows [first, last) allow at sample k of a
 * profile (V, its accelerations), with the rate constant and falling at the
 * slope g (sddot gains -g lambda V); *row the one that binds (-1: none; the
 * first row of equal ones). The row hint (the previous sample's, or -1) is
 * tried first: its bound lets most rows be skipped; a row before the one
 * found is skipped only when it is above by 1e-6 (so it cannot tie, whatever
 * the rounding), one after when it cannot be below. */
double rows_rate(const Plan &plan, const wmr_plan &view, bool optimal, std::size_t k, int first, int last, double g,
                 int hint, int *row)
{
    const SampleRows &rows = plan.rows[k];
    const uint32_t j0 = static_cast<uint32_t>(k);
    const double v = wmr_profile_speed_m_s(&view, optimal, j0);
    double acc[2];
    const unsigned na = wmr_profile_accels(&view, optimal, j0, acc); /* as the firmware's preview reads them */
    double best = WMR_PLAN_RATE_CAP;
    *row = -1;
    if (hint >= first && hint < last) {
        const double lam = row_rate(rows[static_cast<std::size_t>(hint)], v, acc, na, g, best);
        if (lam < best) {
            best = lam;
            *row = hint;
        }
    }
    for (int j = first; j < last; ++j) {
        if (j == *row) {
            continue;
        }
        const bool before = j < *row;
        const double lam =
            row_rate(rows[static_cast<std::size_t>(j)], v, acc, na, g, before ? best * (1.0 + 1e-6) : best);
        if (lam < best || (before && lam <= best)) {
            best = lam;
            *row = j;
        }
    }
    return best;
}

/* The caps' bound on the rate at sample k of the nominal law, and which. */
double caps_rate(const wmr_plan_sample &s, const wmr_params &params, std::size_t *code)
{
    double best = WMR_PLAN_RATE_CAP;
    *code = WMR_LIMIT_CODE(WMR_LIMIT_NONE, 0u);
    if (s.sdot_nominal_m_s > 0.0 && params.control.max_speed_m_s / s.sdot_nominal_m_s < best) {
        best = params.control.max_speed_m_s / s.sdot_nominal_m_s;
        *code = WMR_LIMIT_CODE(WMR_LIMIT_SPEED_CAP, 0u);
    }
    if (std::fabs(s.sddot_nominal_m_s2) > 0.0) {
        const double r = std::sqrt(params.control.max_accel_m_s2 / std::fabs(s.sddot_nominal_m_s2));
        if (r < best) {
            best = r;
            *code = WMR_LIMIT_CODE(WMR_LIMIT_ACCEL_CAP, 0u);
        }
    }
    return best;
}

/* Per sample: the contacts' bound on the progress rate of both profiles (the
 * firmware's preview takes it as it is) and which limit binds
 * (docs/plan-format.md). */
void add_contact_fields(Plan *plan, const wmr_params &params)
{
    const double g = params.control.rate_decel_1_s;
    const int contacts = kFirstContactRow;
    /* the samples as the firmware sees them (the header is filled later) */
    wmr_plan view{};
    view.header.ds_m = plan->summary.ds_m;
    view.header.sample_count = static_cast<uint32_t>(plan->samples.size());
    view.samples = plan->samples.data();
    int row = -1, drive_row = -1, opt_row = -1; /* the previous sample's: the hints */
    for (std::size_t k = 0; k < plan->samples.size(); ++k) {
        wmr_plan_sample &s = plan->samples[k];
        s.contact_rate_nominal = rows_rate(*plan, view, false, k, contacts, kRows, g, row, &row);
        /* every row on the nominal law: the drives' rows, then the contacts' (first row wins a tie) */
        const double drives = rows_rate(*plan, view, false, k, 0, contacts, g, drive_row, &drive_row);
        const double all = (s.contact_rate_nominal < drives) ? s.contact_rate_nominal : drives;
        const int all_row = (s.contact_rate_nominal < drives) ? row : drive_row;
        s.contact_rate_optimal = plan->summary.has_optimal
                                     ? rows_rate(*plan, view, true, k, contacts, kRows, g, opt_row, &opt_row)
                                     : WMR_PLAN_RATE_CAP;
        std::size_t code = 0;
        const double cap = caps_rate(s, params, &code);
        s.limit_nominal = static_cast<double>((all < cap && all_row >= 0) ? row_limit_code(all_row) : code);
    }
}

/* The plan file's header (wmr/plan.h). */
void fill_header(Plan *plan, const wmr_params &params, const PlanRequest &req, uint32_t flags)
{
    const PlanSummary &sum = plan->summary;
    wmr_plan_header &h = plan->header;
    wmr_plan_header_init(&h);
    h.flags = flags;
    h.model_hash = wmr_model_hash(&params.robot, &params.weights);
    h.sample_count = sum.samples;
    h.ds_m = sum.ds_m;
    h.length_m = static_cast<double>(sum.samples - 1u) * sum.ds_m;
    h.duration_nominal_s = req.duration_s;
    h.eta_paper = sum.eta.eta_paper;
    h.eta_exact = sum.eta.eta_exact;
    h.duration_optimal_s = sum.has_optimal ? sum.duration_optimal_s : 0.0;
    h.tau_max_nm = params.robot.tau_max_nm;
    h.tau_min_nm = params.robot.tau_min_nm;
    h.contact_decel_1_s = params.control.rate_decel_1_s;
    h.start_pose[0] = req.start.x_m;
    h.start_pose[1] = req.start.y_m;
    h.start_pose[2] = req.start.theta_rad;
    h.goal_pose[0] = req.goal.x_m;
    h.goal_pose[1] = req.goal.y_m;
    h.goal_pose[2] = req.goal.theta_rad;
}

/* An empty plan with the storage of *out's vectors, *out left empty:
 * planning again into the same Plan reuses its pages (33 MB at 17,001
 * samples) instead of faulting in fresh ones each time (docs/planner.md,
 * "Benchmark"). */
Plan recycled(Plan *out)
{
    Plan plan;
    plan.samples.swap(out->samples);
    plan.tables.swap(out->tables);
    plan.rows.swap(out->rows);
    plan.samples.clear();
    plan.tables.clear();
    plan.rows.clear();
    *out = Plan{};
    return plan;
}

} // namespace

int make_plan(const wmr_params &params, const PlanRequest &req, Plan *out, std::string *err)
{
    const auto t0 = std::chrono::steady_clock::now();
    Plan plan = recycled(out);
    std::string msg;
    const auto fail = [&](int code) {
        if (err != nullptr) {
            *err = msg;
        }
        return code;
    };
    unsigned n = 0;
    int rc = check_request(req, &n, &msg);
    if (rc != 0) {
        return fail(rc);
    }
    const Model model(params.robot, params.weights);
    const PathShape shape = QuinticPath::best_shape(req.start, req.goal);
    const QuinticPath path(req.start, req.goal, shape);
    {
        const TrapezoidProfile nominal(path.length_m(), req.duration_s, req.ramp_s);
        if (check_scale(params, req, n, path.length_m(), nominal.cruise_speed_m_s(), &msg) != 0) {
            return fail(-ERANGE);
        }
    }
    const std::vector<PathSample> ps = path.resample(n);
    rc = check_smooth(ps, req, &msg);
    if (rc != 0) {
        return fail(rc);
    }
    const double length = path.length_m();
    const TrapezoidProfile prof(length, req.duration_s, req.ramp_s);
    PlanSummary &sum = plan.summary;
    plan.samples.resize(n);
    plan.tables.resize(n);
    plan.rows.reserve(n); /* filled sample by sample: no zeroing pass over the rows first */
    int rest_rc = 0;
    std::string rest_msg;
    for (unsigned k = 0; k < n; ++k) {
        plan.rows.emplace_back();
        fill_sample(model, params.robot, prof, req, ps[k], k + 1u == n, k, &plan);
        if (rest_rc == 0) {
            rest_rc = check_at_rest(plan, k, &rest_msg); /* the first sample that fails */
        }
    }
    sum.wheel_reverses = params.robot.half_width_m * sum.max_abs_kappa_1_m >= 1.0;
    sum.length_m = length;
    sum.duration_nominal_s = req.duration_s;
    sum.cruise_speed_m_s = prof.cruise_speed_m_s();
    sum.accel_m_s2 = prof.accel_m_s2();
    sum.shape = shape;
    sum.max_abs_dkappa_1_m2 = path.max_abs_dkappa_1_m2();
    sum.samples = n;
    sum.ds_m = length / static_cast<double>(n - 1u);
    rc = rest_rc;
    msg = rest_msg;
    if (rc == 0) {
        rc = scale_plan(&plan, params, req, &msg);
    }
    if (rc != 0) {
        return fail(rc);
    }
    const uint32_t flags = add_time_optimal(&plan, params, req);
    add_contact_fields(&plan, params);
    fill_header(&plan, params, req, flags);
    sum.plan_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    *out = std::move(plan);
    return 0;
}

namespace {

constexpr double kRadToDeg = 57.295779513082320876798;

/* A binding row's name, or the caps (-1). */
const char *binding_name(int row)
{
    return (row < 0) ? "the speed or acceleration cap" : row_name(row);
}

} // namespace

std::string summary_json(const Plan &plan, const wmr_params &params, const PlanRequest &req)
{
    const PlanSummary &s = plan.summary;
    json::Object j(10);
    char hash[24];
    std::snprintf(hash, sizeof hash, "0x%016llx", static_cast<unsigned long long>(plan.header.model_hash));
    j.str("model_hash", hash);
    j.nums("start", {req.start.x_m, req.start.y_m, req.start.theta_rad * kRadToDeg});
    j.nums("goal", {req.goal.x_m, req.goal.y_m, req.goal.theta_rad * kRadToDeg});
    j.num("load_mass_kg", params.robot.load_mass_kg);
    j.count("samples", s.samples);
    j.num("ds_m", s.ds_m);
    j.num("path_length_m", s.length_m);
    j.nums("path_shape_m", {s.shape.l0_m, s.shape.l1_m, s.shape.m0_m, s.shape.m1_m});
    j.num("max_abs_dkappa_ds_1_m2", s.max_abs_dkappa_1_m2);
    j.num("max_abs_curvature_1_m", s.max_abs_kappa_1_m);
    j.boolean("wheel_reverses", s.wheel_reverses);
    j.num("ramp_s", req.ramp_s);
    j.num("duration_nominal_s", s.duration_nominal_s);
    j.num("cruise_speed_m_s", s.cruise_speed_m_s);
    j.num("ramp_accel_m_s2", s.accel_m_s2);
    j.nums("peak_torque_nm", {s.peak_torque_nm[0], s.peak_torque_nm[1]});
    j.nums("peak_torque_signed_nm", {s.peak_torque_signed_nm[0], s.peak_torque_signed_nm[1]});
    j.num("tau_max_nm", params.robot.tau_max_nm);
    j.num("tau_min_nm", params.robot.tau_min_nm);
    j.num("min_normal_force_n", s.min_normal_force_n);
    j.num("min_normal_force_paper_eta_n", s.min_normal_force_paper_n);
    j.num("min_normal_force_exact_eta_n", s.min_normal_force_exact_n);
    j.num("friction_needed", s.friction_needed_n);
    j.num("friction_needed_paper_eta", s.friction_needed_paper);
    j.num("friction_needed_exact_eta", s.friction_needed_exact);
    j.num("friction_coeff", params.robot.friction_coeff);
    j.num("friction_margin", params.robot.friction_margin);
    j.num("friction_feedback_share", params.robot.friction_feedback_share);
    j.num("plan_friction", wmr_plan_friction(&params.robot));
    j.num("min_normal_force_allowed_n", params.robot.min_normal_force_n);
    j.num("eta_paper", s.eta.eta_paper);
    j.num("eta2_paper_torque", s.eta.eta2_torque_paper);
    j.num("eta_exact", s.eta.eta_exact);
    j.num("eta_exact_torque", s.eta.eta_torque_exact);
    j.num("eta_exact_contact", s.eta.eta_contact_exact);
    j.str("eta_paper_binding", binding_name(s.eta.paper_binding_row));
    j.num("eta_paper_binding_s_m", plan.samples[s.eta.paper_binding_sample].s_m);
    j.str("eta_exact_binding", binding_name(s.eta.exact_binding_row));
    j.num("eta_exact_binding_s_m", plan.samples[s.eta.exact_binding_sample].s_m);
    j.num("eta_cap_speed", s.eta.eta_cap_speed);
    j.num("eta_cap_accel", s.eta.eta_cap_accel);
    j.num("duration_paper_s", s.duration_paper_s);
    j.num("duration_exact_s", s.duration_exact_s);
    j.num("peak_torque_paper_nm", s.peak_paper_nm);
    j.num("peak_torque_exact_nm", s.peak_exact_nm);
    j.num("paper_eta_excess_nm", s.paper_excess_nm);
    j.num("eta_paper_one_pass", s.eta.eta_paper_one_pass);
    j.num("paper_one_pass_excess_nm", s.paper_one_pass_excess_nm);
    j.num("paper_passes", static_cast<double>(s.eta.paper_passes));
    j.boolean("has_optimal", s.has_optimal);
    if (s.has_optimal) {
        j.num("duration_optimal_s", s.duration_optimal_s);
        j.num("peak_torque_optimal_nm", s.peak_optimal_nm);
        j.num("optimal_violation_nm", s.optimal_violation_nm);
    } else {
        j.null("duration_optimal_s").null("peak_torque_optimal_nm").null("optimal_violation_nm");
    }
    j.str("optimal_note", s.optimal_note);
    j.num("plan_time_s", s.plan_time_s);
    return j.text();
}

std::string summary_text(const Plan &plan, const wmr_params &params)
{
    const PlanSummary &s = plan.summary;
    std::string t;
    char line[256];
#define add(...)                                                                                                       \
    do {                                                                                                               \
        std::snprintf(line, sizeof line, __VA_ARGS__);                                                                 \
        t += line;                                                                                                     \
    } while (0)
    add("path length            %.4f m (%u samples, ds %.6f m)\n", s.length_m, s.samples, s.ds_m);
    add("path shape             max |curvature| %.4f 1/m, max |dcurvature/ds| %.4f 1/m^2%s\n", s.max_abs_kappa_1_m,
        s.max_abs_dkappa_1_m2, s.wheel_reverses ? ", A WHEEL REVERSES" : ", no wheel reverses");
    add("nominal duration       %.3f s (cruise %.4f m/s, ramps %.4f m/s^2)\n", s.duration_nominal_s, s.cruise_speed_m_s,
        s.accel_m_s2);
    add("peak torque            right %.4f N m, left %.4f N m (limits %.1f .. %.1f N m)\n", s.peak_torque_signed_nm[0],
        s.peak_torque_signed_nm[1], params.robot.tau_min_nm, params.robot.tau_max_nm);
    add("min normal force       %.2f N nominal, %.2f N at paper eta, %.2f N at exact eta (allowed >= %.1f N)%s\n",
        s.min_normal_force_n, s.min_normal_force_paper_n, s.min_normal_force_exact_n, params.robot.min_normal_force_n,
        (s.min_normal_force_n < 0.0) ? " (nominal negative: a contact would lift)" : "");
    add("friction needed        %.4f nominal, %.4f at paper eta, %.4f at exact eta (floor %.2f, margin %.2f, "
        "feedback share %.2f: the plan may ask %.4f)\n",
        s.friction_needed_n, s.friction_needed_paper, s.friction_needed_exact, params.robot.friction_coeff,
        params.robot.friction_margin, params.robot.friction_feedback_share, wmr_plan_friction(&params.robot));
    add("eta (paper rule)       %.4f (eta^2 from torque %.4f; caps: speed %.4f, accel %.4f; %u pass%s of (4-7)); "
        "bound by %s at s = %.3f m\n",
        s.eta.eta_paper, s.eta.eta2_torque_paper, s.eta.eta_cap_speed, s.eta.eta_cap_accel, s.eta.paper_passes,
        s.eta.paper_passes == 1u ? "" : "es", binding_name(s.eta.paper_binding_row),
        plan.samples[s.eta.paper_binding_sample].s_m);
    add("eta (exact)            %.4f (drives %.4f, contacts %.4f); bound by %s at s = %.3f m\n", s.eta.eta_exact,
        s.eta.eta_torque_exact, s.eta.eta_contact_exact, binding_name(s.eta.exact_binding_row),
        plan.samples[s.eta.exact_binding_sample].s_m);
    add("duration, paper eta    %.3f s (peak %.4f N m%s)\n", s.duration_paper_s, s.peak_paper_nm,
        s.paper_excess_nm > 0.0 ? ", OUTSIDE the limits" : "");
    if (s.paper_one_pass_excess_nm > 0.0) {
        add("                       one pass of (4-7) alone: eta %.4f, %.4f N m over the limit (friction\n"
            "                       does not scale with eta^2), hence the repeated passes\n",
            s.eta.eta_paper_one_pass, s.paper_one_pass_excess_nm);
    }
    add("duration, exact eta    %.3f s (peak %.4f N m)\n", s.duration_exact_s, s.peak_exact_nm);
    if (s.has_optimal) {
        add("duration, time-optimal %.3f s (peak %.4f N m)\n", s.duration_optimal_s, s.peak_optimal_nm);
    } else {
        add("duration, time-optimal n/a (%s)\n", s.optimal_note.c_str());
    }
#undef add
    return t;
}

} // namespace planner
} // namespace wmr
