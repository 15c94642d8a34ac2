/* Synthesised plans: see wmr/plan_synth.h. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wmr/plan_synth.h"
#include "wmr/rigid_model.h"
#include "wmr/scaler.h"

#define PI 3.14159265358979323846

static double wrap_pi(double a)
{
    return atan2(sin(a), cos(a));
}

void wmr_synth_paper_spec(wmr_synth_spec *spec, uint32_t sample_count)
{
    memset(spec, 0, sizeof *spec);
    spec->kind = WMR_SYNTH_BEZIER;
    spec->goal_pose[0] = 1.5;
    spec->goal_pose[1] = 7.0;
    spec->goal_pose[2] = 0.5 * PI;
    spec->handle_m[0] = 3.0;
    spec->handle_m[1] = 3.0;
    spec->duration_s = 17.0;
    spec->accel_time_s = 0.5;
    spec->sample_count = sample_count;
    spec->with_optimal = 1u;
}

/* ---- geometry ----------------------------------------------------------------- */

typedef struct bezier {
    double p[4][2];
} bezier;

static void bez_derivs(const bezier *b, double u, double pos[2], double d1[2], double d2[2], double d3[2])
{
    const double v = 1.0 - u;
    for (unsigned i = 0; i < 2u; ++i) {
        const double p0 = b->p[0][i], p1 = b->p[1][i], p2 = b->p[2][i], p3 = b->p[3][i];
        pos[i] = v * v * v * p0 + 3.0 * v * v * u * p1 + 3.0 * v * u * u * p2 + u * u * u * p3;
        d1[i] = 3.0 * (v * v * (p1 - p0) + 2.0 * v * u * (p2 - p1) + u * u * (p3 - p2));
        d2[i] = 6.0 * (v * (p2 - 2.0 * p1 + p0) + u * (p3 - 2.0 * p2 + p1));
        d3[i] = 6.0 * (p3 - 3.0 * p2 + 3.0 * p1 - p0);
    }
}

static double bez_speed(const bezier *b, double u)
{
    double pos[2], d1[2], d2[2], d3[2];
    bez_derivs(b, u, pos, d1, d2, d3);
    return hypot(d1[0], d1[1]);
}

static double bez_length(const bezier *b)
{
    const unsigned n = 4000u; /* Simpson, even */
    const double h = 1.0 / (double)n;
    double sum = bez_speed(b, 0.0) + bez_speed(b, 1.0);
    for (unsigned i = 1; i < n; ++i) {
        sum += ((i % 2u) ? 4.0 : 2.0) * bez_speed(b, (double)i * h);
    }
    return sum * h / 3.0;
}

/* Advance u(s) by ds: du/ds = 1 / |B'(u)|, RK4 in 4 sub-steps. */
static double bez_advance(const bezier *b, double u, double ds)
{
    const double h = ds / 4.0;
    for (unsigned i = 0; i < 4u; ++i) {
        const double k1 = 1.0 / bez_speed(b, u);
        const double k2 = 1.0 / bez_speed(b, u + 0.5 * h * k1);
        const double k3 = 1.0 / bez_speed(b, u + 0.5 * h * k2);
        const double k4 = 1.0 / bez_speed(b, u + h * k3);
        u += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
    }
    return u;
}

/* Pose and s-derivatives at the Bezier's parameter u. */
static void bez_sample(const bezier *b, double u, double prev_theta, wmr_plan_sample *o)
{
    double pos[2], d1[2], d2[2], d3[2];
    bez_derivs(b, u, pos, d1, d2, d3);
    const double q = hypot(d1[0], d1[1]);
    const double c = d1[0] * d2[1] - d1[1] * d2[0];
    const double c1 = d1[0] * d3[1] - d1[1] * d3[0];
    const double q1 = (d1[0] * d2[0] + d1[1] * d2[1]) / q;
    const double kappa = c / (q * q * q);
    const double dkappa_du = c1 / (q * q * q) - 3.0 * c * q1 / (q * q * q * q);
    o->x_m = pos[0];
    o->y_m = pos[1];
    o->dx_ds = d1[0] / q;
    o->dy_ds = d1[1] / q;
    const double th = atan2(-o->dx_ds, o->dy_ds); /* direction (-sin th, cos th) */
    o->theta_rad = prev_theta + wrap_pi(th - prev_theta);
    o->dtheta_ds_1_m = kappa;
    o->d2theta_ds2_1_m2 = dkappa_du / q;
}

/* ---- time law ----------------------------------------------------------------- */

static void trapezoid(double L, double T, double ta, double s, double *t, double *v, double *a)
{
    const double vmax = L / (T - ta);
    const double acc = vmax / ta;
    const double s1 = 0.5 * acc * ta * ta;
    if (s < s1) {
        *t = sqrt(2.0 * s / acc);
        *v = acc * *t;
        *a = acc;
    } else if (s <= L - s1) {
        *t = ta + (s - s1) / vmax;
        *v = vmax;
        *a = 0.0;
    } else {
        const double r = fmax(0.0, L - s);
        const double tr = sqrt(2.0 * r / acc);
        *t = T - tr;
        *v = acc * tr;
        *a = -acc;
    }
}

/* ---- time-optimal profile (grid forward-backward pass) --------------------------- */

static int accel_bounds(const wmr_plan_sample *k, double sdot, double lo, double hi, double acap, double *mn,
                        double *mx)
{
    *mn = -acap;
    *mx = acap;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double rest = k->b_nm_s2_m2[i] * sdot * sdot + k->c_nm_s_m[i] * sdot + k->d_nm[i];
        if (wmr_sddot_interval(k->a_nm_s2_m[i], rest, lo, hi, mn, mx) != 0) {
            return -1;
        }
    }
    return (*mn <= *mx) ? 0 : -1;
}

static double mvc(const wmr_plan_sample *k, double lo, double hi, double acap, double vcap)
{
    double mn, mx;
    if (accel_bounds(k, vcap, lo, hi, acap, &mn, &mx) == 0) {
        return vcap;
    }
    double a = 0.0, b = vcap;
    if (accel_bounds(k, 0.0, lo, hi, acap, &mn, &mx) != 0) {
        return 0.0;
    }
    for (unsigned it = 0; it < 60u; ++it) {
        const double m = 0.5 * (a + b);
        if (accel_bounds(k, m, lo, hi, acap, &mn, &mx) == 0) {
            a = m;
        } else {
            b = m;
        }
    }
    return a;
}

static double optimal_profile(wmr_plan_sample *smp, uint32_t n, double ds, double lo, double hi, double acap,
                              double vcap)
{
    for (uint32_t k = 0; k < n; ++k) {
        smp[k].sdot_opt_m_s = mvc(&smp[k], lo, hi, acap, vcap);
    }
    smp[n - 1u].sdot_opt_m_s = 0.0;
    for (uint32_t k = n - 1u; k-- > 0u;) { /* backward: deceleration limit */
        double mn, mx;
        const double v1 = smp[k + 1u].sdot_opt_m_s;
        if (accel_bounds(&smp[k + 1u], v1, lo, hi, acap, &mn, &mx) != 0) {
            mn = 0.0;
        }
        const double v2 = v1 * v1 - 2.0 * ds * fmin(mn, 0.0);
        smp[k].sdot_opt_m_s = fmin(smp[k].sdot_opt_m_s, sqrt(fmax(0.0, v2)));
    }
    smp[0].sdot_opt_m_s = 0.0;
    for (uint32_t k = 0; k + 1u < n; ++k) { /* forward: acceleration limit */
        double mn, mx;
        const double v0 = smp[k].sdot_opt_m_s;
        if (accel_bounds(&smp[k], v0, lo, hi, acap, &mn, &mx) != 0) {
            mx = 0.0;
        }
        const double v2 = v0 * v0 + 2.0 * ds * fmax(mx, 0.0);
        smp[k + 1u].sdot_opt_m_s = fmin(smp[k + 1u].sdot_opt_m_s, sqrt(fmax(0.0, v2)));
    }
    double t = 0.0;
    for (uint32_t k = 0; k + 1u < n; ++k) {
        const double vs = smp[k].sdot_opt_m_s + smp[k + 1u].sdot_opt_m_s;
        if (!(vs > 0.0)) {
            return -1.0;
        }
        t += 2.0 * ds / vs;
    }
    return t;
}

/* ---- plan ---------------------------------------------------------------------- */

int wmr_synth_plan(const wmr_params *params, const wmr_synth_spec *spec, wmr_plan_sample *storage, size_t capacity,
                   wmr_plan *out, char *err, size_t err_len)
{
    const uint32_t n = spec->sample_count;
    if (n < WMR_PLAN_MIN_SAMPLES || n > WMR_PLAN_MAX_SAMPLES) {
        (void)snprintf(err, err_len, "synth plan: sample_count = %lu, expected [%u, %u]", (unsigned long)n,
                       WMR_PLAN_MIN_SAMPLES, WMR_PLAN_MAX_SAMPLES);
        return -EINVAL;
    }
    if ((size_t)n > capacity) {
        (void)snprintf(err, err_len, "synth plan: sample_count = %lu > storage capacity %lu", (unsigned long)n,
                       (unsigned long)capacity);
        return -E2BIG;
    }
    if (!(spec->duration_s > 0.0) || !(spec->accel_time_s > 0.0) || !(2.0 * spec->accel_time_s < spec->duration_s)) {
        (void)snprintf(err, err_len, "synth plan: duration_s = %g, accel_time_s = %g, expected 0 < 2 ramp < T",
                       spec->duration_s, spec->accel_time_s);
        return -EINVAL;
    }
    bezier bz;
    double L = spec->length_m;
    if (spec->kind == WMR_SYNTH_BEZIER) {
        const double th0 = spec->start_pose[2], th3 = spec->goal_pose[2];
        bz.p[0][0] = spec->start_pose[0];
        bz.p[0][1] = spec->start_pose[1];
        bz.p[3][0] = spec->goal_pose[0];
        bz.p[3][1] = spec->goal_pose[1];
        bz.p[1][0] = bz.p[0][0] - spec->handle_m[0] * sin(th0);
        bz.p[1][1] = bz.p[0][1] + spec->handle_m[0] * cos(th0);
        bz.p[2][0] = bz.p[3][0] + spec->handle_m[1] * sin(th3);
        bz.p[2][1] = bz.p[3][1] - spec->handle_m[1] * cos(th3);
        L = bez_length(&bz);
    }
    if (!(L > 0.0) || !isfinite(L)) {
        (void)snprintf(err, err_len, "synth plan: length_m = %g, expected > 0", L);
        return -EINVAL;
    }
    wmr_rigid_model m;
    wmr_rigid_model_init(&params->robot, &m);
    const double kk = m.wheel_radius_m / (2.0 * m.gear_ratio);
    const double la = m.half_width_m;
    const double ds = L / (double)(n - 1u);
    double u = 0.0;
    double theta = spec->start_pose[2];
    for (uint32_t k = 0; k < n; ++k) {
        wmr_plan_sample *o = &storage[k];
        memset(o, 0, sizeof *o);
        const double s = (double)k * ds;
        o->s_m = s;
        if (spec->kind == WMR_SYNTH_BEZIER) {
            if (k > 0u) {
                u = fmin(1.0, bez_advance(&bz, u, ds));
            }
            bez_sample(&bz, u, theta, o);
        } else {
            const double kap = (spec->kind == WMR_SYNTH_ARC) ? spec->curvature_1_m : 0.0;
            const double th0 = spec->start_pose[2];
            const double th = th0 + kap * s;
            if (fabs(kap) > 1e-12) {
                o->x_m = spec->start_pose[0] + (cos(th) - cos(th0)) / kap;
                o->y_m = spec->start_pose[1] + (sin(th) - sin(th0)) / kap;
            } else {
                o->x_m = spec->start_pose[0] - s * sin(th0);
                o->y_m = spec->start_pose[1] + s * cos(th0);
            }
            o->theta_rad = th;
            o->dx_ds = -sin(th);
            o->dy_ds = cos(th);
            o->dtheta_ds_1_m = kap;
            o->d2theta_ds2_1_m2 = 0.0;
        }
        theta = o->theta_rad;
        o->d2x_ds2_1_m = -o->dtheta_ds_1_m * cos(theta);
        o->d2y_ds2_1_m = -o->dtheta_ds_1_m * sin(theta);
        trapezoid(L, spec->duration_s, spec->accel_time_s, s, &o->t_nominal_s, &o->sdot_nominal_m_s,
                  &o->sddot_nominal_m_s2);
        const double kap = o->dtheta_ds_1_m, dkap = o->d2theta_ds2_1_m2;
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double sg = (i == 0u) ? 1.0 : -1.0;
            o->a_nm_s2_m[i] = kk * (m.m_eff_kg + sg * m.i_eff_kgm2 * kap / la);
            o->b_nm_s2_m2[i] = sg * kk * m.i_eff_kgm2 * dkap / la;
            o->c_nm_s_m[i] = kk * m.viscous_kg_s * (1.0 + sg * la * kap);
            /* wheel speed sdot (1 +- l_a kappa): the inner wheel turns backwards in a
             * turn tighter than l_a, and Coulomb and rolling friction change sign */
            const double wsgn = (1.0 + sg * la * kap >= 0.0) ? 1.0 : -1.0;
            o->d_nm[i] = wsgn * (m.coulomb_nm + kk * m.rolling_n);
        }
        /* the planar model has no contacts: they never bound the rate */
        o->contact_rate_nominal = WMR_PLAN_RATE_CAP;
        o->contact_rate_optimal = WMR_PLAN_RATE_CAP;
        o->limit_nominal = 0.0;
        o->limit_optimal = 0.0;
    }
    /* exact end of the time law */
    storage[n - 1u].t_nominal_s = spec->duration_s;

    wmr_plan_header *h = &out->header;
    memset(h, 0, sizeof *h);
    memcpy(h->magic, WMR_PLAN_MAGIC, sizeof h->magic);
    h->version = WMR_PLAN_VERSION;
    h->model_hash = wmr_model_hash(&params->robot, &params->weights);
    h->sample_count = n;
    h->ds_m = ds;
    h->length_m = (double)(n - 1u) * ds;
    h->duration_nominal_s = spec->duration_s;
    h->tau_max_nm = params->robot.tau_max_nm;
    h->tau_min_nm = params->robot.tau_min_nm;
    h->contact_decel_1_s = params->control.rate_decel_1_s;
    for (unsigned i = 0; i < 3u; ++i) {
        h->start_pose[i] = spec->start_pose[i];
    }
    h->goal_pose[0] = storage[n - 1u].x_m;
    h->goal_pose[1] = storage[n - 1u].y_m;
    h->goal_pose[2] = storage[n - 1u].theta_rad;
    double eta2 = HUGE_VAL, eta = HUGE_VAL;
    for (uint32_t k = 0; k < n; ++k) {
        const wmr_plan_sample *o = &storage[k];
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double q =
                o->a_nm_s2_m[i] * o->sddot_nominal_m_s2 + o->b_nm_s2_m2[i] * o->sdot_nominal_m_s * o->sdot_nominal_m_s;
            const double p = o->c_nm_s_m[i] * o->sdot_nominal_m_s;
            const double tau = q + p + o->d_nm[i];
            if (tau > 0.0) { /* (4-7) */
                eta2 = fmin(eta2, h->tau_max_nm / tau);
            } else if (tau < 0.0) {
                eta2 = fmin(eta2, h->tau_min_nm / tau);
            }
            eta = fmin(eta, wmr_max_rate(q, p, o->d_nm[i], h->tau_min_nm, h->tau_max_nm, 1e3));
        }
    }
    h->eta_paper = isfinite(eta2) ? sqrt(eta2) : 1.0;
    h->eta_exact = isfinite(eta) ? eta : 1.0;
    if (spec->with_optimal) {
        const double t = optimal_profile(storage, n, ds, h->tau_min_nm, h->tau_max_nm, params->control.max_accel_m_s2,
                                         params->control.max_speed_m_s);
        if (t > 0.0) {
            h->flags = WMR_PLAN_FLAG_HAS_OPTIMAL;
            h->duration_optimal_s = t;
        } else {
            for (uint32_t k = 0; k < n; ++k) {
                storage[k].sdot_opt_m_s = 0.0;
            }
        }
    }
    out->samples = storage;
    return 0;
}

double wmr_plan_nominal_peak_nm(const wmr_plan *plan)
{
    double peak = 0.0;
    for (uint32_t k = 0; k < plan->header.sample_count; ++k) {
        const wmr_plan_sample *o = &plan->samples[k];
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double tau = o->a_nm_s2_m[i] * o->sddot_nominal_m_s2 +
                               o->b_nm_s2_m2[i] * o->sdot_nominal_m_s * o->sdot_nominal_m_s +
                               o->c_nm_s_m[i] * o->sdot_nominal_m_s + o->d_nm[i];
            peak = fmax(peak, fabs(tau));
        }
    }
    return peak;
}
