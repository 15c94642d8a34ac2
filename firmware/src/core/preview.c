/* The time scaler's preview: see wmr/preview.h and docs/control.md, "Time scaling". */
#include <math.h>

#include "wmr/preview.h"
#include "wmr/scaler.h"

static double speed(const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t j)
{
    return wmr_profile_speed_m_s(plan, cfg->time_optimal, j);
}

/* The speed and acceleration caps on the rate at a sample of speed v. */
static double caps(const wmr_preview_config *cfg, double v, const double *acc, unsigned na)
{
    double cap = WMR_RATE_CAP;
    if (v > 0.0) {
        cap = fmin(cap, cfg->max_speed_m_s / v);
    }
    for (unsigned a = 0; a < na; ++a) {
        if (fabs(acc[a]) > 0.0) {
            cap = fmin(cap, sqrt(cfg->max_accel_m_s2 / fabs(acc[a])));
        }
    }
    return cap;
}

/* The motor line's bound on the rate of drive i at a sample: wheel speed
 * per unit rate w (motor, signed), the feed-forward q lambda^2 + p lambda + d;
 * the line adds slope w lambda to p. Only evaluated where the rate r reached
 * so far could take the motor past the knee. */
static double line_rate(const wmr_preview_config *cfg, double w, double q, double p, double d, double r)
{
    if (fabs(w) * r <= cfg->line_knee_rad_s) {
        return r;
    }
    return wmr_max_rate(q, p + cfg->line_slope_nm_s * w, d, cfg->line_lo_nm, cfg->line_hi_nm, r);
}

/* lambda_max_j (wmr_preview_sample_rate); static, so that push can inline it. */
static double sample_rate(const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t j)
{
    const wmr_plan_sample *k = &plan->samples[j];
    const double v = speed(cfg, plan, j);
    double acc[2];
    const unsigned na = wmr_profile_accels(plan, cfg->time_optimal, j, acc);
    const double cap = caps(cfg, v, acc, na);
    /* time-optimal: a profile that already keeps the caps at this sample (it was
     * planned with them) needs no cap entry: the target rate 1 keeps them, and the
     * model-mismatch guard, which divides the preview's rate, must not slow the
     * stretches at the speed or acceleration cap, where the torque has room */
    const int cap_in_profile = cfg->time_optimal && cap >= 1.0 - 1e-9;
    double r = fmin(cap_in_profile ? WMR_RATE_CAP : cap,
                    cfg->time_optimal ? k->contact_rate_optimal : k->contact_rate_nominal);
    const double w0 = cfg->wheel_gain_1_m * v, lk = cfg->half_width_m * k->dtheta_ds_1_m;
    for (unsigned a = 0; a < na; ++a) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            /* (4-7) per sample: rate constant, and rate falling at the slope g
             * (d rate / d tau = -g, so sddot gains -g rate V: a term linear in the rate) */
            const double q = k->a_nm_s2_m[i] * acc[a] + k->b_nm_s2_m2[i] * v * v;
            const double p0 = k->c_nm_s_m[i] * v;
            const double p1 = p0 - k->a_nm_s2_m[i] * cfg->decel_1_s * v;
            const double w = w0 * ((i == 0u) ? 1.0 + lk : 1.0 - lk); /* (2-7) */
            r = fmin(r, wmr_max_rate(q, p0, k->d_nm[i], cfg->lo_nm[i], cfg->hi_nm[i], r));
            r = fmin(r, wmr_max_rate(q, p1, k->d_nm[i], cfg->lo_nm[i], cfg->hi_nm[i], r));
            r = line_rate(cfg, w, q, p0, k->d_nm[i], r);
            r = line_rate(cfg, w, q, p1, k->d_nm[i], r);
        }
    }
    return r;
}

double wmr_preview_sample_rate(const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t j)
{
    return sample_rate(cfg, plan, j);
}

/* Nothing queued, nothing pushed: the start of the profile. */
static void empty(wmr_preview *pv)
{
    pv->next = 0u;
    pv->next_tau_s = 0.0;
    pv->head = 0u;
    pv->count = 0u;
    pv->blk_n = 0u;
    pv->blk_min = 0.0;
    pv->blk_tau_s = 0.0;
}

void wmr_preview_init(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, double peak_speed_m_s)
{
    const uint32_t n = plan->header.sample_count;
    /* the samples a look-ahead of 1 / g spans at the peak speed fit in half the queue */
    const double span = peak_speed_m_s / (cfg->decel_1_s * plan->header.ds_m) + 2.0;
    const double stride = ceil(span / (0.5 * (double)WMR_PREVIEW_CAP));
    pv->stride = (stride > 1.0) ? (uint32_t)fmin(stride, (double)n) : 1u;
    empty(pv);
}

/* Queue the block just completed, whose last sample is j: drop the entries it
 * dominates from the back (their key is no smaller and they leave earlier). */
static void enqueue(wmr_preview *pv, uint32_t j, double key)
{
    uint32_t back = (pv->head + pv->count - 1u) % WMR_PREVIEW_CAP;
    while (pv->count > 0u && pv->key[back] >= key) {
        --pv->count;
        back = (pv->head + pv->count - 1u) % WMR_PREVIEW_CAP;
    }
    if (pv->count == WMR_PREVIEW_CAP) {
        pv->idx[back] = j; /* full (not expected): merge into the last entry */
        pv->key[back] = fmin(pv->key[back], key);
    } else {
        const uint32_t slot = (pv->head + pv->count) % WMR_PREVIEW_CAP;
        pv->idx[slot] = j;
        pv->key[slot] = key;
        ++pv->count;
    }
}

/* Push the samples whose profile time is within horizon_s. Each sample is
 * evaluated once per run. Returns the samples evaluated. */
static uint32_t push(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, double horizon_s)
{
    const uint32_t n = plan->header.sample_count;
    uint32_t evaluated = 0u;
    while (pv->next < n && pv->next_tau_s <= horizon_s) {
        const uint32_t j = pv->next;
        const double r = sample_rate(cfg, plan, j);
        ++evaluated;
        if (pv->blk_n == 0u || r < pv->blk_min) {
            pv->blk_min = r;
        }
        if (pv->blk_n == 0u) {
            pv->blk_tau_s = pv->next_tau_s;
        }
        ++pv->blk_n;
        if (j + 1u < n) {
            pv->next_tau_s += wmr_profile_dt_s(plan, cfg->time_optimal, j);
        }
        pv->next = j + 1u;
        if (pv->blk_n < pv->stride && j + 1u < n) {
            continue;
        }
        pv->blk_n = 0u;
        enqueue(pv, j, pv->blk_min + cfg->decel_1_s * pv->blk_tau_s);
    }
    return evaluated;
}

/* The look-ahead's edge at profile time tau: the rate is <= 1 plus the
 * recovery, so the slope g brings it to 0 within 1 / g. */
static double horizon(const wmr_preview_config *cfg, double tau_s)
{
    return tau_s + 1.0 / cfg->decel_1_s;
}

void wmr_preview_fill(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t *visited)
{
    empty(pv);
    *visited += push(pv, cfg, plan, horizon(cfg, 0.0));
}

double wmr_preview_advance(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, double tau_s,
                           uint32_t interval, uint32_t *visited)
{
    *visited += push(pv, cfg, plan, horizon(cfg, tau_s));
    /* a sample leaves the queue once the interval after it is passed too, so that
     * both ends of the current interval bound the rate */
    while (pv->count > 0u && pv->idx[pv->head] < interval) {
        pv->head = (pv->head + 1u) % WMR_PREVIEW_CAP;
        --pv->count;
    }
    return (pv->count > 0u) ? pv->key[pv->head] - cfg->decel_1_s * tau_s : WMR_RATE_CAP;
}

uint32_t wmr_preview_end(const wmr_preview *pv)
{
    return pv->next - pv->blk_n;
}
