/*
 * The pure step function: see wmr/step.h for the contract and
 * docs/control.md for the laws, the scaler and the safety cases.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wmr/odometry.h"
#include "wmr/preview.h"
#include "wmr/rigid_model.h"
#include "wmr/step.h"

#define TWO_PI          6.28318530717958647692
/* The rate may also fall as fast as a braking term lambda-dot V of at most
 * this size, and of at most half the feedback margin's worth of torque
 * (docs/control.md): fast_fall_m_s2 of the state. */
#define FAST_FALL_M_S2  0.5
/* Feed-forward torques below this fraction of the limit do not update the
 * mismatch estimate (the ratio is noise there). */
#define MISMATCH_MIN_FF 0.3

/* ---- names ------------------------------------------------------------------- */

const char *wmr_run_state_name(wmr_run_state s)
{
    switch (s) {
    case WMR_RUN_IDLE: return "IDLE";
    case WMR_RUN_RUNNING: return "RUNNING";
    case WMR_RUN_STOPPING: return "STOPPING";
    case WMR_RUN_DONE: return "DONE";
    case WMR_RUN_FAULT: return "FAULT";
    }
    return "unknown";
}

const char *wmr_fault_name(wmr_fault_code f)
{
    switch (f) {
    case WMR_FAULT_NONE: return "NONE";
    case WMR_FAULT_NONFINITE_INPUT: return "NONFINITE_INPUT";
    case WMR_FAULT_DT_RANGE: return "DT_RANGE";
    case WMR_FAULT_ENCODER_JUMP: return "ENCODER_JUMP";
    case WMR_FAULT_DRIVE: return "DRIVE";
    case WMR_FAULT_VELOCITY_RANGE: return "VELOCITY_RANGE";
    case WMR_FAULT_TRACKING: return "TRACKING";
    case WMR_FAULT_INFEASIBLE: return "INFEASIBLE";
    case WMR_FAULT_INTERNAL: return "INTERNAL";
    case WMR_FAULT_CYCLE_GAP: return "CYCLE_GAP";
    case WMR_FAULT_LATE_PERSISTENT: return "LATE_PERSISTENT";
    case WMR_FAULT_QUICK_STOP: return "QUICK_STOP";
    }
    return "unknown";
}

/* ---- configuration ----------------------------------------------------------- */

void wmr_step_config_defaults(wmr_step_config *cfg, const wmr_params *params, const wmr_plan *plan)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->params = *params;
    if (plan != NULL) {
        cfg->plan = *plan;
    }
    cfg->mode = params->control.scaling;
    cfg->paper_use_eta_exact = (uint8_t)(params->control.paper_eta_exact != 0);
    cfg->settle_s = params->control.settle_s;
    /* three times the wheel speed of the path-speed cap, and never below 20 rad/s */
    cfg->max_wheel_speed_rad_s = fmax(20.0, 3.0 * params->control.max_speed_m_s / params->robot.wheel_radius_m);
    cfg->max_tracking_error_m = params->control.max_tracking_error_m;
    cfg->rate_accel_1_s = params->control.rate_accel_1_s;
    cfg->rate_decel_1_s = params->control.rate_decel_1_s;
    cfg->min_rate = params->control.min_rate;
    cfg->feedback_filter_s = params->control.feedback_filter_s;
    cfg->max_cycle_gap_s = params->loop.max_cycle_gap_s;
    cfg->max_late_stalls = (params->loop.max_late_stalls > 0) ? (uint32_t)params->loop.max_late_stalls : 0u;
    cfg->late_window_s = params->loop.late_window_s;
}

static int bad(char *err, size_t err_len, const char *field, double value, const char *expected)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, "step config: %s = %.17g, expected %s", field, value, expected);
    }
    return -EINVAL;
}

/* Profile speed V_j of the mode's time law (wmr/preview.h). */
static double prof_v(const wmr_step_config *cfg, uint32_t j)
{
    return wmr_profile_speed_m_s(&cfg->plan, cfg->mode == WMR_SCALING_TIME_OPTIMAL, j);
}

/* Profile time from sample j to j + 1. */
static double prof_dt(const wmr_step_config *cfg, uint32_t j)
{
    return wmr_profile_dt_s(&cfg->plan, cfg->mode == WMR_SCALING_TIME_OPTIMAL, j);
}

/* online and time-optimal: the preview guards the rate */
static int guarded_mode(const wmr_step_config *cfg)
{
    return cfg->mode == WMR_SCALING_ONLINE || cfg->mode == WMR_SCALING_TIME_OPTIMAL;
}

/* The motor's line in the guard (docs/model.md, "Motor torque-speed
 * envelope"): the torque window narrows with the motor speed above the knee. */
static void line_config(const wmr_robot *r, double margin_nm, wmr_preview_config *g)
{
    g->line_hi_nm = r->motor_stall_torque_nm - margin_nm;
    g->line_lo_nm = -r->motor_stall_torque_nm + margin_nm;
    g->line_slope_nm_s = r->motor_stall_torque_nm / r->motor_no_load_speed_rad_s;
    const double knee_hi = (r->motor_stall_torque_nm - r->tau_max_nm) / g->line_slope_nm_s;
    const double knee_lo = (r->motor_stall_torque_nm + r->tau_min_nm) / g->line_slope_nm_s;
    g->line_knee_rad_s = fmax(0.0, fmin(knee_hi, knee_lo));
    g->wheel_gain_1_m = r->gear_ratio / r->wheel_radius_m;
    g->half_width_m = r->half_width_m;
}

/* What the guard keeps (derived at init): the torque window of the configured
 * margin only, so that the preview's entries (computed when they enter the
 * look-ahead) stay valid (the model mismatch measured by the feedback is
 * applied when the rate limit is used: guarded_rate), the speed and
 * acceleration caps, the slope. */
static void guard_config(const wmr_step_config *cfg, wmr_preview_config *g)
{
    const double m = cfg->params.control.feedback_margin_nm;
    g->time_optimal = cfg->mode == WMR_SCALING_TIME_OPTIMAL;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        g->hi_nm[i] = cfg->params.robot.tau_max_nm - m;
        g->lo_nm[i] = cfg->params.robot.tau_min_nm + m;
    }
    g->max_speed_m_s = cfg->params.control.max_speed_m_s;
    g->max_accel_m_s2 = cfg->params.control.max_accel_m_s2;
    g->decel_1_s = cfg->rate_decel_1_s;
    line_config(&cfg->params.robot, m, g);
}

int wmr_step_set_pose(wmr_step_state *st, const double pose_f[3])
{
    return wmr_odometry_set_pose(&st->odo, pose_f);
}

static void reset_progress(wmr_step_state *st, const wmr_step_config *cfg)
{
    st->s_m = 0.0;
    st->sdot_m_s = 0.0;
    st->sddot_m_s2 = 0.0;
    st->tau_s = 0.0;
    st->rate = (cfg->mode == WMR_SCALING_PAPER) ? st->paper_rate : 1.0;
    st->cursor = 0u;
    st->pcursor = 0u;
    st->ptau0 = 0.0;
    st->ptau1 = prof_dt(cfg, 0u);
    st->time_s = 0.0;
    st->done_time_s = 0.0;
    st->mismatch = 0.0;
    if (guarded_mode(cfg)) {
        /* the look-ahead of the start, before the run (docs/control.md, "Cost") */
        wmr_preview_fill(&st->preview, &st->guard, &cfg->plan, &st->visited);
    }
}

int wmr_step_init(wmr_step_state *st, const wmr_step_config *cfg, char *err, size_t err_len)
{
    const wmr_params *p = &cfg->params;
    const wmr_plan *plan = &cfg->plan;
    const uint32_t n = plan->header.sample_count;
    if (plan->samples == NULL) {
        return bad(err, err_len, "plan.samples", 0.0, "a loaded plan (NULL given)");
    }
    if (n < WMR_PLAN_MIN_SAMPLES) {
        return bad(err, err_len, "plan.header.sample_count", (double)n, ">= 2");
    }
    if (!(plan->header.ds_m > 0.0)) {
        return bad(err, err_len, "plan.header.ds_m", plan->header.ds_m, "> 0");
    }
    if (!(p->loop.rate_hz > 0.0) || !isfinite(p->loop.rate_hz)) {
        return bad(err, err_len, "loop.rate_hz", p->loop.rate_hz, "> 0");
    }
    if (!(p->control.control_point_m > 0.0)) {
        return bad(err, err_len, "control.control_point_m", p->control.control_point_m,
                   "> 0 (the decoupling matrix of (2-13) is singular at 0)");
    }
    if (!(p->robot.wheel_radius_m > 0.0) || !(p->robot.half_width_m > 0.0) || !(p->robot.gear_ratio > 0.0)) {
        return bad(err, err_len, "robot.wheel_radius_m", p->robot.wheel_radius_m,
                   "> 0, with half_width_m > 0 and gear_ratio > 0");
    }
    if (p->drive.encoder_counts_per_rev <= 0) {
        return bad(err, err_len, "drive.encoder_counts_per_rev", (double)p->drive.encoder_counts_per_rev, "> 0");
    }
    if (!(p->control.kp_1_s2 >= 0.0) || !(p->control.kd_1_s >= 0.0)) {
        return bad(err, err_len, "control.kp_1_s2", p->control.kp_1_s2, ">= 0 (and kd_1_s >= 0)");
    }
    if (!(p->robot.tau_min_nm < 0.0) || !(p->robot.tau_max_nm > 0.0)) {
        return bad(err, err_len, "robot.tau_max_nm", p->robot.tau_max_nm, "> 0 with tau_min_nm < 0");
    }
    if ((unsigned)cfg->mode > (unsigned)WMR_SCALING_TIME_OPTIMAL) {
        return bad(err, err_len, "mode", (double)cfg->mode, "off, paper, online or time-optimal");
    }
    if (!(cfg->max_wheel_speed_rad_s > 0.0) || !(cfg->rate_decel_1_s > 0.0) || !(cfg->rate_accel_1_s > 0.0) ||
        !(cfg->settle_s >= 0.0) || !(cfg->min_rate >= 0.0) || !(cfg->feedback_filter_s >= 0.0) ||
        !isfinite(cfg->max_tracking_error_m)) {
        return bad(err, err_len, "max_wheel_speed_rad_s", cfg->max_wheel_speed_rad_s,
                   "> 0, with rate_accel_1_s, rate_decel_1_s > 0 and settle_s, min_rate, "
                   "feedback_filter_s >= 0");
    }
    if (!(cfg->max_cycle_gap_s >= 0.0) || !isfinite(cfg->max_cycle_gap_s)) {
        return bad(err, err_len, "max_cycle_gap_s", cfg->max_cycle_gap_s, ">= 0 and finite");
    }
    if (cfg->max_late_stalls < 1u || !(cfg->late_window_s > 0.0) || !isfinite(cfg->late_window_s)) {
        return bad(err, err_len, "late_window_s", cfg->late_window_s, "> 0 and finite, with max_late_stalls >= 1");
    }
    if (cfg->mode == WMR_SCALING_TIME_OPTIMAL && (plan->header.flags & WMR_PLAN_FLAG_HAS_OPTIMAL) == 0u) {
        return bad(err, err_len, "plan.header.flags", (double)plan->header.flags, "HAS_OPTIMAL for mode time-optimal");
    }
    const double eta = cfg->paper_use_eta_exact ? plan->header.eta_exact : plan->header.eta_paper;
    if (cfg->mode == WMR_SCALING_PAPER && !(eta > 0.0 && isfinite(eta))) {
        return bad(err, err_len, cfg->paper_use_eta_exact ? "plan.header.eta_exact" : "plan.header.eta_paper", eta,
                   "> 0");
    }
    if (guarded_mode(cfg) && !(plan->header.contact_decel_1_s >= cfg->rate_decel_1_s)) {
        return bad(err, err_len, "plan.header.contact_decel_1_s", plan->header.contact_decel_1_s,
                   ">= rate_decel_1_s: the plan's contact rates reserve a smaller fall (plan with this "
                   "[control] rate_decel_1_s)");
    }
    double peak_v = 0.0, peak_a = 0.0;
    for (uint32_t j = 0; j < n; ++j) {
        const wmr_plan_sample *k = &plan->samples[j];
        peak_v = fmax(peak_v, k->sdot_nominal_m_s);
        peak_a = fmax(peak_a, fabs(k->sddot_nominal_m_s2));
        if (j + 1u < n) {
            const double dtn = plan->samples[j + 1u].t_nominal_s - k->t_nominal_s;
            if (!(dtn > 0.0)) {
                return bad(err, err_len, "plan.samples[].t_nominal_s", k->t_nominal_s, "strictly increasing");
            }
            if (cfg->mode == WMR_SCALING_TIME_OPTIMAL &&
                !(k->sdot_opt_m_s + plan->samples[j + 1u].sdot_opt_m_s > 0.0)) {
                return bad(err, err_len, "plan.samples[].sdot_opt_m_s", k->sdot_opt_m_s,
                           "no two neighbouring zeros (the profile would stop)");
            }
        }
    }

    wmr_step_state s;
    memset(&s, 0, sizeof s);
    wmr_rigid_model m;
    wmr_rigid_model_init(&p->robot, &m);
    s.m_eff_kg = m.m_eff_kg;
    /* the torque of a path deceleration D at each drive is about D m_eff R / (2 beta) */
    const double nm_per_m_s2 = m.m_eff_kg * p->robot.wheel_radius_m / (2.0 * p->robot.gear_ratio);
    s.fast_fall_m_s2 = fmin(FAST_FALL_M_S2, 0.5 * p->control.feedback_margin_nm / nm_per_m_s2);
    s.i_eff_kgm2 = m.i_eff_kgm2;
    s.odo_cfg.wheel_radius_m = p->robot.wheel_radius_m;
    s.odo_cfg.half_width_m = p->robot.half_width_m;
    s.odo_cfg.rad_per_count = TWO_PI / ((double)p->drive.encoder_counts_per_rev * p->robot.gear_ratio);
    s.odo_cfg.max_wheel_speed_rad_s = cfg->max_wheel_speed_rad_s;
    s.dt_nominal_s = 1.0 / p->loop.rate_hz;
    s.dt_tolerance_s = fmax(cfg->max_cycle_gap_s, 2.0 * s.dt_nominal_s);
    s.late_leak_1_s = (double)cfg->max_late_stalls / cfg->late_window_s;
    double rate = eta;
    if (peak_v > 0.0) {
        rate = fmin(rate, p->control.max_speed_m_s / peak_v);
    }
    if (peak_a > 0.0) {
        rate = fmin(rate, sqrt(p->control.max_accel_m_s2 / peak_a));
    }
    s.paper_rate = rate;
    {
        double vmax = 0.0; /* the profile's peak speed */
        for (uint32_t j = 0; j < n; ++j) {
            vmax = fmax(vmax, prof_v(cfg, j));
        }
        guard_config(cfg, &s.guard);
        wmr_preview_init(&s.preview, &s.guard, plan, vmax);
        /* a cycle visits the samples it passes (cursors, preview): refuse a plan
         * so dense that a nominal period passes more than the bound */
        const double rate_max = (cfg->mode == WMR_SCALING_PAPER) ? fmax(1.0, rate) : 1.0;
        const double per_period = rate_max * vmax * s.dt_nominal_s / plan->header.ds_m;
        if (per_period > (double)WMR_STEP_MAX_SAMPLES_PER_PERIOD) {
            if (err != NULL && err_len > 0u) {
                (void)snprintf(err, err_len,
                               "step config: plan.header.sample_count = %lu (ds_m = %.3g): at the "
                               "profile's peak speed %.3g m/s one %.3g s period passes %.0f samples, "
                               "at most %u (WMR_STEP_MAX_SAMPLES_PER_PERIOD): resample the plan to "
                               "at most %.0f samples",
                               (unsigned long)n, plan->header.ds_m, rate_max * vmax, s.dt_nominal_s, per_period,
                               WMR_STEP_MAX_SAMPLES_PER_PERIOD,
                               floor((double)(n - 1u) * (double)WMR_STEP_MAX_SAMPLES_PER_PERIOD / per_period) + 1.0);
            }
            return -EINVAL;
        }
    }
    s.run_state = WMR_RUN_IDLE;
    s.fault_code = WMR_FAULT_NONE;
    (void)wmr_step_set_pose(&s, plan->header.start_pose);
    reset_progress(&s, cfg);
    *st = s;
    return 0;
}

/* ---- scaler ------------------------------------------------------------------- */

/* Profile s(tau) on interval pcursor: cubic Hermite through (tau_j, s_j, V_j)
 * and (tau_j+1, s_j+1, V_j+1), exact for constant acceleration. Its
 * acceleration is not the Hermite's second derivative, which overshoots where
 * the law's acceleration jumps inside an interval (by a quarter at the end of
 * a ramp) and turns the rounding of the sample times into noise at cruise,
 * but the profile's own: the nominal law's sample accelerations interpolated
 * linearly, or the time-optimal interval's constant acceleration
 * (wmr_profile_interval_accel; docs/control.md, "Time scaling"). */
static void profile_eval(const wmr_step_state *st, const wmr_step_config *cfg, double *s, double *ds_dtau,
                         double *d2s_dtau2)
{
    const uint32_t j = st->pcursor;
    const double h = st->ptau1 - st->ptau0;
    const double u = fmin(1.0, fmax(0.0, (st->tau_s - st->ptau0) / h));
    const double s0 = cfg->plan.samples[j].s_m, s1 = cfg->plan.samples[j + 1u].s_m;
    const double v0 = prof_v(cfg, j) * h, v1 = prof_v(cfg, j + 1u) * h;
    const double u2 = u * u, u3 = u2 * u;
    *s = (2.0 * u3 - 3.0 * u2 + 1.0) * s0 + (u3 - 2.0 * u2 + u) * v0 + (-2.0 * u3 + 3.0 * u2) * s1 + (u3 - u2) * v1;
    *s = fmin(s1, fmax(s0, *s));
    *ds_dtau = ((6.0 * u2 - 6.0 * u) * (s0 - s1) + (3.0 * u2 - 4.0 * u + 1.0) * v0 + (3.0 * u2 - 2.0 * u) * v1) / h;
    *ds_dtau = fmax(0.0, *ds_dtau);
    if (cfg->mode == WMR_SCALING_TIME_OPTIMAL) {
        *d2s_dtau2 = wmr_profile_interval_accel(&cfg->plan, j);
    } else {
        const double a0 = cfg->plan.samples[j].sddot_nominal_m_s2, a1 = cfg->plan.samples[j + 1u].sddot_nominal_m_s2;
        *d2s_dtau2 = a0 + u * (a1 - a0);
    }
}

/* ---- reference at s ------------------------------------------------------------- */

typedef struct ref {
    double x, y, th, tx, ty, kappa, dkappa;
    double a[WMR_WHEELS], b[WMR_WHEELS], c[WMR_WHEELS], d[WMR_WHEELS];
} ref;

static void advance_cursor(wmr_step_state *st, const wmr_step_config *cfg)
{
    const uint32_t last = cfg->plan.header.sample_count - 2u; /* last interval */
    while (st->cursor < last && st->s_m >= cfg->plan.samples[st->cursor + 1u].s_m) {
        ++st->cursor;
        ++st->visited;
    }
}

static void reference_at(const wmr_step_state *st, const wmr_step_config *cfg, ref *r)
{
    const wmr_plan_sample *k = &cfg->plan.samples[st->cursor];
    const wmr_plan_sample *k1 = k + 1;
    const double dl = st->s_m - k->s_m;
    const double f = fmin(1.0, fmax(0.0, dl / cfg->plan.header.ds_m));
    r->x = k->x_m + dl * (k->dx_ds + 0.5 * dl * k->d2x_ds2_1_m);
    r->y = k->y_m + dl * (k->dy_ds + 0.5 * dl * k->d2y_ds2_1_m);
    r->th = k->theta_rad + dl * (k->dtheta_ds_1_m + 0.5 * dl * k->d2theta_ds2_1_m2);
    const double tx = k->dx_ds + dl * k->d2x_ds2_1_m;
    const double ty = k->dy_ds + dl * k->d2y_ds2_1_m;
    const double inv = 1.0 / sqrt(tx * tx + ty * ty);
    r->tx = tx * inv; /* -sin(theta_r) */
    r->ty = ty * inv; /*  cos(theta_r) */
    r->kappa = k->dtheta_ds_1_m + dl * k->d2theta_ds2_1_m2;
    r->dkappa = k->d2theta_ds2_1_m2;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        r->a[i] = k->a_nm_s2_m[i] + f * (k1->a_nm_s2_m[i] - k->a_nm_s2_m[i]);
        r->b[i] = k->b_nm_s2_m2[i] + f * (k1->b_nm_s2_m2[i] - k->b_nm_s2_m2[i]);
        r->c[i] = k->c_nm_s_m[i] + f * (k1->c_nm_s_m[i] - k->c_nm_s_m[i]);
        r->d[i] = k->d_nm[i] + f * (k1->d_nm[i] - k->d_nm[i]);
    }
}

/* The controlled point (2-13) at distance L ahead, its velocity and, for the
 * reference, acceleration: p = (x, y) + L t, t = (-sin th, cos th), n = (-cos th, -sin th). */
static void point_kin(double x, double y, double tx, double ty, double L, double v, double w, double p[2], double pd[2])
{
    p[0] = x + L * tx;
    p[1] = y + L * ty;
    pd[0] = v * tx - L * w * ty;
    pd[1] = v * ty + L * w * tx;
}

/* ---- the step: the phases of wmr/step.h's list, in order ----------------------------- */

/* What one cycle's phases hand on to the next. */
typedef struct cycle {
    double dt;                                     /* the dt the cycle integrates with (check_dt) */
    int guarded;                                   /* online or time-optimal: the preview guards the rate */
    double rate_limit;                             /* the guard's admissible rate (logged) */
    uint8_t limited;                               /* the guard held the rate below 1 */
    double s_prev, sdot_prev, tau_prev, rate_prev; /* restored on a non-finite progress */
    int active;                                    /* the control law drives the wheels this cycle */
    ref r;                                         /* the reference at s */
    double v_r, w_r;                               /* reference speed and turn rate */
    double pr[2], pdr[2], pe[2], pde[2];           /* controlled point: reference and estimate, F */
    double ff[WMR_WHEELS], fb[WMR_WHEELS], ff_plan[WMR_WHEELS];
    double err_m;          /* controlled-point error */
    double tq[WMR_WHEELS]; /* commanded torque */
    uint8_t sat;           /* saturated wheels */
} cycle;

static void enter_fault(wmr_step_state *st, wmr_fault_code f)
{
    if (st->run_state != WMR_RUN_FAULT) {
        st->fault_code = f;
    }
    st->run_state = WMR_RUN_FAULT;
}

static void advance_profile(wmr_step_state *st, const wmr_step_config *cfg)
{
    const uint32_t last = cfg->plan.header.sample_count - 2u;
    while (st->tau_s >= st->ptau1 && st->pcursor < last) {
        ++st->pcursor;
        ++st->visited;
        st->ptau0 = st->ptau1;
        st->ptau1 = st->ptau0 + prof_dt(cfg, st->pcursor);
    }
}

/* The dt checks (docs/control.md, "Late cycles"): non-finite or shorter than
 * half a period is a broken clock; longer than 2 periods is a late cycle, run
 * with its dt and counted, up to the tolerance (CYCLE_GAP beyond it) and up to
 * max_late_stalls worst-case stalls' drift per late_window_s (a leaky load, each
 * late cycle weighted by its drift, (dt / tolerance)^2: LATE_PERSISTENT beyond).
 * Returns the dt the cycle integrates with, inside [dt_nominal / 2, tolerance]. */
static double check_dt(wmr_step_state *st, const wmr_step_config *cfg, double dt_s)
{
    const double lo = 0.5 * st->dt_nominal_s, hi = st->dt_tolerance_s;
    if (!isfinite(dt_s)) {
        enter_fault(st, WMR_FAULT_NONFINITE_INPUT);
        return st->dt_nominal_s;
    }
    st->max_dt_s = fmax(st->max_dt_s, dt_s);
    if (dt_s < lo) {
        enter_fault(st, WMR_FAULT_DT_RANGE);
        return lo;
    }
    const double dt = fmin(dt_s, hi);
    st->late_load = fmax(0.0, st->late_load - dt * st->late_leak_1_s);
    if (dt_s > 2.0 * st->dt_nominal_s) {
        const double w = dt / hi; /* drift ~ dt^2: a stall of the tolerance weighs 1 */
        st->late_cycles++;
        st->late_load += w * w;
        if (dt_s > hi) {
            enter_fault(st, WMR_FAULT_CYCLE_GAP);
        } else if (st->late_load > (double)cfg->max_late_stalls) {
            enter_fault(st, WMR_FAULT_LATE_PERSISTENT);
        }
    }
    return dt;
}

/* 1. input checks: the clock, then the drives' fault flags. */
static double check_inputs(wmr_step_state *st, const wmr_step_config *cfg, const wmr_step_inputs *in, double dt_s)
{
    const double dt = check_dt(st, cfg, dt_s);
    if (in->fault_flags != 0u) {
        enter_fault(st, WMR_FAULT_DRIVE);
    }
    return dt;
}

/* 2. dead-reckoning (wmr/odometry.h); its findings are faults. */
static void dead_reckoning(wmr_step_state *st, const wmr_step_inputs *in, double dt)
{
    wmr_odometry_input e;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        e.position_counts[i] = in->position_counts[i];
        e.velocity_counts_s[i] = in->velocity_counts_s[i];
    }
    e.velocity_valid = in->velocity_valid;
    e.fresh_mask = in->fresh_mask;
    const wmr_odometry_fault f = wmr_odometry_update(&st->odo, &st->odo_cfg, &e, dt);
    if (f == WMR_ODOMETRY_ENCODER_JUMP) {
        enter_fault(st, WMR_FAULT_ENCODER_JUMP);
    } else if (f == WMR_ODOMETRY_VELOCITY_RANGE) {
        enter_fault(st, WMR_FAULT_VELOCITY_RANGE);
    }
}

/* 3a. the command, acted on once. */
static void apply_command(wmr_step_state *st, const wmr_step_config *cfg, wmr_step_command cmd)
{
    switch (cmd) {
    case WMR_CMD_START:
        if (st->run_state == WMR_RUN_IDLE) {
            st->run_state = WMR_RUN_RUNNING;
        }
        break;
    case WMR_CMD_STOP:
        if (st->run_state == WMR_RUN_RUNNING) {
            st->run_state = WMR_RUN_STOPPING;
        } else if (st->run_state == WMR_RUN_IDLE) {
            st->run_state = WMR_RUN_DONE;
            st->done_time_s = st->time_s;
        }
        break;
    case WMR_CMD_RESET:
        if (st->run_state == WMR_RUN_FAULT || st->run_state == WMR_RUN_DONE) {
            st->run_state = WMR_RUN_IDLE;
            st->fault_code = WMR_FAULT_NONE;
            reset_progress(st, cfg);
        }
        break;
    case WMR_CMD_QUICK_STOP: enter_fault(st, WMR_FAULT_QUICK_STOP); break;
    case WMR_CMD_NONE:
    default: break;
    }
}

/* 3b. the guarded rate (online, time-optimal): the preview's admissible rate,
 * reduced for the model mismatch and capped by the speed limit; the rate
 * moves toward it within the slopes the preview reserved (docs/control.md,
 * "Time scaling"). sp is ds/dtau here. */
static double guarded_rate(wmr_step_state *st, const wmr_step_config *cfg, cycle *c, double sp, int at_end)
{
    /* a robot that needs (1 + mismatch) x the planned torque: the quadratic
     * terms dominate, so the admissible rate shrinks by sqrt(1 + mismatch) */
    const double admissible =
        wmr_preview_advance(&st->preview, &st->guard, &cfg->plan, st->tau_s, st->pcursor, &st->visited);
    double lam = admissible / sqrt(1.0 + st->mismatch);
    if (sp > 0.0) {
        lam = fmin(lam, cfg->params.control.max_speed_m_s / sp);
    }
    c->rate_limit = lam;
    const double target = 1.0;
    if (lam < target) {
        c->limited = 1u;
    }
    const double want = fmin(target, lam);
    double rate = st->rate;
    if (st->time_s <= c->dt) {
        rate = want; /* first cycle: start at the admissible rate (speed is 0) */
    } else if (want > rate) {
        /* recover, slowing the approach near the limit: the rising rate adds
         * a lambda-dot V term the preview did not reserve */
        const double up = fmin(cfg->rate_accel_1_s, 5.0 * (lam - rate));
        rate = fmin(want, rate + fmax(0.0, up) * c->dt);
    } else {
        /* down at most at the preview's slope: a faster fall would add
         * braking torque the preview did not reserve */
        const double fall = fmax(cfg->rate_decel_1_s * rate, (sp > 0.0) ? st->fast_fall_m_s2 / sp : WMR_RATE_CAP);
        rate = fmax(want, rate - fall * c->dt);
    }
    if (rate < cfg->min_rate && !at_end) {
        enter_fault(st, WMR_FAULT_INFEASIBLE);
    }
    return rate;
}

static void finish(wmr_step_state *st)
{
    st->sdot_m_s = 0.0;
    st->sddot_m_s2 = 0.0;
    st->run_state = WMR_RUN_DONE;
    st->done_time_s = st->time_s;
}

/* 3c. RUNNING: profile time advances by rate dt; s, sdot, sddot from the
 * profile and the rate (sdot = rate V, sddot = rate^2 V' + rate-dot V). */
static void advance_running(wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    const uint32_t n = cfg->plan.header.sample_count;
    if (st->time_s > 0.0) {
        st->tau_s += st->rate * c->dt;
    }
    st->time_s += c->dt;
    advance_profile(st, cfg);
    const int at_end = st->pcursor == n - 2u && st->tau_s >= st->ptau1;
    double s, sp, spp;
    profile_eval(st, cfg, &s, &sp, &spp);
    st->s_m = s;
    advance_cursor(st, cfg);
    const double rate = c->guarded ? guarded_rate(st, cfg, c, sp, at_end) : st->rate;
    const double rate_dot = (st->time_s <= c->dt) ? 0.0 : (rate - st->rate) / c->dt;
    st->rate = rate;
    st->sdot_m_s = rate * sp;
    st->sddot_m_s2 = rate * rate * spp + rate_dot * sp;
    if (at_end) {
        st->s_m = cfg->plan.samples[n - 1u].s_m;
        finish(st);
    }
}

/* 3d. STOPPING: along the path at stop_decel_m_s2 to rest. */
static void advance_stopping(wmr_step_state *st, const wmr_step_config *cfg, double dt)
{
    st->time_s += dt;
    const double dec = cfg->params.control.stop_decel_m_s2;
    const double v1 = st->sdot_m_s - dec * dt;
    if (v1 <= 0.0) {
        st->s_m += 0.5 * st->sdot_m_s * st->sdot_m_s / dec;
        finish(st);
    } else {
        st->s_m += 0.5 * (st->sdot_m_s + v1) * dt;
        st->sdot_m_s = v1;
        st->sddot_m_s2 = -dec;
    }
    st->s_m = fmin(st->s_m, cfg->plan.samples[cfg->plan.header.sample_count - 1u].s_m);
    advance_cursor(st, cfg);
}

/* 3. the path parameter s, sdot, sddot, advanced per the run state. */
static void advance_progress(wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    c->s_prev = st->s_m;
    c->sdot_prev = st->sdot_m_s;
    c->tau_prev = st->tau_s;
    c->rate_prev = st->rate;
    c->rate_limit = st->rate;
    c->limited = 0u;
    c->guarded = guarded_mode(cfg);
    if (st->run_state == WMR_RUN_RUNNING) {
        advance_running(st, cfg, c);
    } else if (st->run_state == WMR_RUN_STOPPING) {
        advance_stopping(st, cfg, c->dt);
    } else if (st->run_state == WMR_RUN_DONE) {
        st->time_s += c->dt;
        st->sdot_m_s = 0.0;
        st->sddot_m_s2 = 0.0;
    }
}

/* 4. the reference at s, and the controlled point (2-13) of the reference and
 * of the estimate. */
static void reference_points(const wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    reference_at(st, cfg, &c->r);
    const double L = cfg->params.control.control_point_m;
    c->v_r = st->sdot_m_s;
    c->w_r = c->r.kappa * st->sdot_m_s;
    point_kin(c->r.x, c->r.y, c->r.tx, c->r.ty, L, c->v_r, c->w_r, c->pr, c->pdr);
    const wmr_odometry *od = &st->odo;
    point_kin(od->pose[0], od->pose[1], -od->sin_th, od->cos_th, L, od->v_m_s, od->w_rad_s, c->pe, c->pde);
}

/* 5a. feed-forward a sddot + b sdot^2 + c sdot + d from the plan; in
 * time-optimal mode scaled by (1 + mismatch), the guard's estimate of how
 * much more torque the robot needs than the plan says (the guard already
 * reserves it: rate / sqrt(1 + mismatch)); the estimate then integrates the
 * feedback's remaining share (docs/control.md). */
static void feed_forward(const wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    const int adapt = cfg->mode == WMR_SCALING_TIME_OPTIMAL;
    const double sd = st->sdot_m_s, sdd = st->sddot_m_s2;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        c->ff_plan[i] = c->r.a[i] * sdd + c->r.b[i] * sd * sd + c->r.c[i] * sd + c->r.d[i];
        c->ff[i] = c->ff_plan[i];
        if (adapt) {
            /* the adapted part never eats into the feedback margin */
            const double fa = (1.0 + st->mismatch) * c->ff_plan[i];
            c->ff[i] = (fa >= 0.0) ? fmax(c->ff_plan[i], fmin(fa, st->guard.hi_nm[i]))
                                   : fmin(c->ff_plan[i], fmax(fa, st->guard.lo_nm[i]));
        }
    }
}

/* 5. the PD law (5-1) in F, the decoupling inverse of (2-13) to body
 * accelerations, computed torque: feed-forward plus the feedback acceleration
 * correction through the effective inertia. */
static void control_law(wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    const wmr_params *p = &cfg->params;
    const wmr_odometry *od = &st->odo;
    const double L = p->control.control_point_m;
    const ref *r = &c->r;
    const double v_r = c->v_r, w_r = c->w_r, vd_r = st->sddot_m_s2;
    const double wd_r = r->kappa * st->sddot_m_s2 + r->dkappa * st->sdot_m_s * st->sdot_m_s;
    /* reference acceleration of the point: J(th_r) [vd; wd] + h(th_r, v, w) */
    const double ar[2] = {
        vd_r * r->tx - L * wd_r * r->ty - v_r * w_r * r->ty - L * w_r * w_r * r->tx,
        vd_r * r->ty + L * wd_r * r->tx + v_r * w_r * r->tx - L * w_r * w_r * r->ty,
    };
    const double tx = -od->sin_th, ty = od->cos_th, v = od->v_m_s, w = od->w_rad_s;
    const double ex = c->pr[0] - c->pe[0], ey = c->pr[1] - c->pe[1];
    const double kp = p->control.kp_1_s2, kd = p->control.kd_1_s;
    const double ux = ar[0] + kd * (c->pdr[0] - c->pde[0]) + kp * ex; /* (5-1) */
    const double uy = ar[1] + kd * (c->pdr[1] - c->pde[1]) + kp * ey;
    const double rx = ux - (-v * w * ty - L * w * w * tx); /* u - h(th, v, w) */
    const double ry = uy - (v * w * tx - L * w * w * ty);
    const double vd = tx * rx + ty * ry; /* J^-1, det J = L */
    const double wd = (-ty * rx + tx * ry) / L;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        c->ff[i] = c->fb[i] = c->ff_plan[i] = 0.0;
    }
    c->active = st->run_state == WMR_RUN_RUNNING || st->run_state == WMR_RUN_STOPPING ||
                (st->run_state == WMR_RUN_DONE && st->time_s - st->done_time_s < cfg->settle_s);
    if (c->active) {
        const double k = p->robot.wheel_radius_m / (2.0 * p->robot.gear_ratio);
        const double fv = st->m_eff_kg * (vd - vd_r);
        const double fw = st->i_eff_kgm2 * (wd - wd_r) / p->robot.half_width_m;
        c->fb[0] = k * (fv + fw);
        c->fb[1] = k * (fv - fw);
        if (st->run_state != WMR_RUN_DONE) {
            feed_forward(st, cfg, c);
        }
    }
    c->err_m = sqrt(ex * ex + ey * ey);
    if (cfg->max_tracking_error_m > 0.0 && c->err_m > cfg->max_tracking_error_m &&
        (st->run_state == WMR_RUN_RUNNING || st->run_state == WMR_RUN_STOPPING)) {
        enter_fault(st, WMR_FAULT_TRACKING);
    }
}

/* 6. saturation to what the drive can give at the estimated motor speed
 * (wmr_motor_torque_range: the current limit, the motor's line above its
 * knee), the last guard (flagged, counted); a non-finite torque or progress
 * is an internal fault (the progress is put back); in FAULT the torque is
 * zero. */
static void saturate(wmr_step_state *st, const wmr_step_config *cfg, cycle *c)
{
    const wmr_robot *rb = &cfg->params.robot;
    c->sat = 0u;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double t = c->ff[i] + c->fb[i];
        double lo, hi;
        wmr_motor_torque_range(rb, rb->gear_ratio * st->odo.wheel_speed_rad_s[i], &lo, &hi);
        c->tq[i] = fmin(hi, fmax(lo, t));
        if (!(c->tq[i] >= t && c->tq[i] <= t)) {
            c->sat = (uint8_t)(c->sat | (1u << i));
        }
        if (!isfinite(t)) {
            enter_fault(st, WMR_FAULT_INTERNAL);
        }
    }
    if (!isfinite(st->s_m) || !isfinite(st->sdot_m_s) || !isfinite(st->sddot_m_s2) || !isfinite(st->tau_s) ||
        !isfinite(st->rate)) {
        enter_fault(st, WMR_FAULT_INTERNAL);
        st->s_m = c->s_prev;
        st->sdot_m_s = c->sdot_prev;
        st->sddot_m_s2 = 0.0;
        st->tau_s = c->tau_prev;
        st->rate = c->rate_prev;
    }
    if (st->run_state == WMR_RUN_FAULT) {
        c->tq[0] = c->tq[1] = 0.0;
        c->sat = 0u;
    } else if (c->sat) {
        st->saturation_count++;
    }
}

/* 7. the guard's model-mismatch estimate (docs/control.md, "Time scaling"):
 * the filtered share of the torque beyond the plan's. */
static void update_mismatch(wmr_step_state *st, const wmr_step_config *cfg, const cycle *c)
{
    if (!c->guarded || !c->active) {
        return;
    }
    const double alpha = c->dt / (cfg->feedback_filter_s + c->dt);
    const double lim_nm = fmin(cfg->params.robot.tau_max_nm, -cfg->params.robot.tau_min_nm);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        if (isfinite(c->fb[i]) && fabs(c->ff_plan[i]) > MISMATCH_MIN_FF * lim_nm) {
            const double extra = (c->ff[i] - c->ff_plan[i]) + c->fb[i];
            const double ratio = fmin(1.0, fmax(-1.0, extra / c->ff_plan[i]));
            st->mismatch += alpha * (ratio - st->mismatch);
        }
    }
    st->mismatch = fmin(1.0, fmax(0.0, st->mismatch));
}

/* 8. outputs: the torque command first, then what the logger records. */
static void write_outputs(const wmr_step_state *st, const wmr_step_config *cfg, const cycle *c, wmr_step_outputs *out)
{
    const wmr_odometry *od = &st->odo;
    out->torque_nm[0] = c->tq[0];
    out->torque_nm[1] = c->tq[1];
    out->quick_stop = (uint8_t)(st->run_state == WMR_RUN_FAULT);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        out->torque_ff_nm[i] = c->ff[i];
        out->torque_fb_nm[i] = c->fb[i];
        out->wheel_speed_rad_s[i] = od->wheel_speed_rad_s[i];
        out->wheel_counts[i] = od->wheel_counts[i];
        out->point_ref_f[i] = c->pr[i];
        out->point_ref_vel_f[i] = c->pdr[i];
        out->point_est_f[i] = c->pe[i];
        out->point_est_vel_f[i] = c->pde[i];
    }
    out->saturated_mask = c->sat;
    out->saturation_count = st->saturation_count;
    out->s_m = st->s_m;
    out->sdot_m_s = st->sdot_m_s;
    out->sddot_m_s2 = st->sddot_m_s2;
    out->ref_pose_f[0] = c->r.x;
    out->ref_pose_f[1] = c->r.y;
    out->ref_pose_f[2] = c->r.th;
    out->ref_v_m_s = c->v_r;
    out->ref_w_rad_s = c->w_r;
    for (unsigned i = 0; i < 3; ++i) {
        out->est_pose_f[i] = od->pose[i];
    }
    out->est_v_m_s = od->v_m_s;
    out->est_w_rad_s = od->w_rad_s;
    out->velocity_source = od->vel_source;
    out->point_error_m = c->err_m;
    out->scaling_mode = cfg->mode;
    out->progress_rate = st->rate;
    out->progress_rate_limit = c->guarded ? c->rate_limit : st->rate;
    out->margin_nm = c->guarded ? cfg->params.control.feedback_margin_nm : 0.0;
    out->scaler_limited = c->limited;
    out->torque_mismatch = st->mismatch;
    out->run_state = st->run_state;
    out->fault_code = st->fault_code;
    out->hold_released = (uint8_t)(st->run_state == WMR_RUN_DONE && !c->active);
    out->cycle = st->cycle;
    out->time_s = st->time_s;
    out->plan_samples_visited = st->visited;
    out->late_cycles = st->late_cycles;
    out->max_dt_s = st->max_dt_s;
    out->late_load = st->late_load;
    out->dt_tolerance_s = st->dt_tolerance_s;
}

void wmr_step(wmr_step_state *st, const wmr_step_config *cfg, const wmr_step_inputs *in, double dt_s,
              wmr_step_outputs *out)
{
    cycle c;
    st->cycle++;
    st->visited = 0u;
    c.dt = check_inputs(st, cfg, in, dt_s);
    dead_reckoning(st, in, c.dt);
    apply_command(st, cfg, in->command);
    advance_progress(st, cfg, &c);
    reference_points(st, cfg, &c);
    control_law(st, cfg, &c);
    saturate(st, cfg, &c);
    update_mismatch(st, cfg, &c);
    write_outputs(st, cfg, &c, out);
}
