/*
 * The time scaler's preview: the largest progress rate lambda (dtau/dt) that
 * keeps the feed-forward of the plan samples ahead inside the torque window,
 * for the online and time-optimal modes of the step (docs/control.md, "Time
 * scaling", mode online). Pure, no allocation; the caller owns the struct.
 *
 * Profile: the time law the step follows, V_j = the plan's sdot_nominal_m_s
 * at profile times t_nominal_s, or for the time-optimal profile its
 * sdot_opt_m_s with tau_{j+1} = tau_j + 2 ds / (V_j + V_{j+1}).
 *
 * Per sample j the preview computes lambda_max_j (wmr_preview_sample_rate):
 * the admissible interval of (4-7) at that sample, generalised to the viscous
 * and constant terms (wmr_max_rate of wmr/scaler.h), for a rate constant and
 * for one falling at the slope g = decel_1_s (its braking term), within the
 * speed and acceleration caps. Samples enter a look-ahead of 1 / g of profile
 * time, and the admissible rate at profile time tau is
 *
 *     min_j (lambda_max_j + g (tau_j - tau))
 *
 * over the samples from the current profile interval to the last whole block
 * pushed (wmr_preview_end). What that guarantees:
 *   - a rate at or below it that falls at slope g in profile time from now on
 *     meets every such sample j at or below lambda_max_j, so a rate that
 *     follows it never leaves the window at a sample it spans;
 *   - it falls at most at slope g below 1 (min(rate, 1) drops by at most
 *     g dtau, plus g times one block's profile time for a stride above 1):
 *     the step can follow it down at the slope the braking term reserved;
 *   - a sample bounds the rate until its profile interval is passed.
 * Entries are minima over blocks of `stride` samples, stamped with the
 * block's first time (conservative); the stride is chosen so that the
 * look-ahead at the profile's peak speed fits in half the queue.
 *
 * Cost: each sample is evaluated once per run when it enters the look-ahead
 * and queued and dropped once (a monotonic min-queue): O(1) amortised per
 * sample; a call visits the samples the look-ahead's edge passes.
 */
#ifndef WMR_PREVIEW_H
#define WMR_PREVIEW_H

#include <stdint.h>

#include "wmr/params.h"
#include "wmr/plan.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Queue capacity (entries). */
#define WMR_PREVIEW_CAP 512u

/* No progress rate is ever larger: the bound of a sample no constraint binds. */
#define WMR_RATE_CAP 1e3

/* What the preview keeps: fixed for a run, as the plan is (the functions'
 * `plan`: >= 2 samples, read during the call only). */
typedef struct wmr_preview_config {
    uint8_t time_optimal;     /* profile: 1 the plan's sdot_opt_m_s, 0 its nominal time law */
    double lo_nm[WMR_WHEELS]; /* feed-forward window per drive: tau_min + margin [N m] */
    double hi_nm[WMR_WHEELS]; /* tau_max - margin [N m] */
    double max_speed_m_s;     /* path speed cap: lambda V <= it */
    double max_accel_m_s2;    /* path acceleration cap: lambda^2 |A| <= it */
    double decel_1_s;         /* g > 0: the slope of the rate, look-ahead 1 / g [1/s] */
    /* the motor's line (docs/model.md): tau_i <= line_hi - line_slope omega_i,
     * tau_i >= line_lo - line_slope omega_i, omega_i = wheel_gain (1 +- l_a kappa) sdot */
    double line_hi_nm;      /* T_s - margin [N m] */
    double line_lo_nm;      /* -T_s + margin [N m] */
    double line_slope_nm_s; /* T_s / omega_0 [N m s/rad] */
    double line_knee_rad_s; /* below this motor speed the current limit is the lower one */
    double wheel_gain_1_m;  /* gear_ratio / wheel_radius: motor speed per path speed [rad/m] */
    double half_width_m;    /* l_a */
} wmr_preview_config;

/* The look-ahead queue. Fields are private to preview.c. */
typedef struct wmr_preview {
    uint32_t next;                 /* next sample to push */
    double next_tau_s;             /* its profile time */
    uint32_t head, count;          /* ring of entries */
    uint32_t stride;               /* samples per entry (block minimum) */
    uint32_t blk_n;                /* samples in the block being gathered */
    double blk_min, blk_tau_s;     /* its minimum rate and its first sample's time */
    uint32_t idx[WMR_PREVIEW_CAP]; /* an entry's last sample */
    double key[WMR_PREVIEW_CAP];   /* its minimum of lambda_max_j + g tau_j */
} wmr_preview;

/* Profile speed V_j [m/s]. O(1). */
static inline double wmr_profile_speed_m_s(const wmr_plan *plan, uint8_t time_optimal, uint32_t j)
{
    const wmr_plan_sample *k = &plan->samples[j];
    return time_optimal ? k->sdot_opt_m_s : k->sdot_nominal_m_s;
}

/* Profile time from sample j to j + 1 [s] (j + 1 < sample_count). O(1). */
static inline double wmr_profile_dt_s(const wmr_plan *plan, uint8_t time_optimal, uint32_t j)
{
    if (time_optimal) {
        return 2.0 * plan->header.ds_m /
               (wmr_profile_speed_m_s(plan, time_optimal, j) + wmr_profile_speed_m_s(plan, time_optimal, j + 1u));
    }
    return plan->samples[j + 1u].t_nominal_s - plan->samples[j].t_nominal_s;
}

/* The time-optimal profile's constant path acceleration on the interval from
 * sample j to j + 1 (j + 1 < sample_count): (V_j+1^2 - V_j^2) / (2 ds). O(1). */
static inline double wmr_profile_interval_accel(const wmr_plan *plan, uint32_t j)
{
    const double v = plan->samples[j].sdot_opt_m_s, vn = plan->samples[j + 1u].sdot_opt_m_s;
    return (vn * vn - v * v) * (0.5 / plan->header.ds_m);
}

/* The profile's path accelerations A at sample j: the nominal law's, or the
 * constant accelerations of both time-optimal intervals that meet there
 * (the preview's and the planner's contact rates read them so). Returns how
 * many (1 or 2). O(1). */
static inline unsigned wmr_profile_accels(const wmr_plan *plan, uint8_t time_optimal, uint32_t j, double acc[2])
{
    if (!time_optimal) {
        acc[0] = plan->samples[j].sddot_nominal_m_s2;
        return 1u;
    }
    unsigned na = 0;
    if (j > 0u) {
        acc[na++] = wmr_profile_interval_accel(plan, j - 1u);
    }
    if (j + 1u < plan->header.sample_count) {
        acc[na++] = wmr_profile_interval_accel(plan, j);
    }
    return na;
}

/* An empty preview at the start of the profile, its stride chosen for the
 * profile's peak speed peak_speed_m_s (the largest V_j). O(1). */
void wmr_preview_init(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, double peak_speed_m_s);

/* Empty the queue (the stride kept) and push the look-ahead of the start
 * (tau = 0): the only part whose size grows with the plan's density, so the
 * caller does it before the run. Adds the samples evaluated to *visited. */
void wmr_preview_fill(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t *visited);

/* Move the look-ahead to profile time tau_s (non-decreasing from call to
 * call): push the samples entering it (added to *visited), drop the samples
 * before `interval`, the profile interval of tau_s (both its ends keep
 * bounding the rate), and return the admissible rate at tau_s (WMR_RATE_CAP
 * when no sample is queued). */
double wmr_preview_advance(wmr_preview *pv, const wmr_preview_config *cfg, const wmr_plan *plan, double tau_s,
                           uint32_t interval, uint32_t *visited);

/* The samples the rate bounds run from the current interval to just before
 * this one (the block being gathered is not queued yet). O(1). */
uint32_t wmr_preview_end(const wmr_preview *pv);

/* lambda_max_j: the largest constant rate in [0, WMR_RATE_CAP] keeping sample j's
 * feed-forward a A lambda^2 + b V^2 lambda^2 + c V lambda + d of both drives
 * inside [lo_nm, hi_nm] and the motor's line, also with the braking term
 * -a g lambda V of a rate falling at slope g, and lambda V, lambda^2 |A|
 * within the caps (A from the nominal law, or both neighbouring intervals of
 * the time-optimal profile, whose caps are left out where the profile keeps
 * them at lambda = 1), and at most the plan's contact rate of the sample.
 * 0 where d alone is outside the window. O(1). */
double wmr_preview_sample_rate(const wmr_preview_config *cfg, const wmr_plan *plan, uint32_t j);

#ifdef __cplusplus
}
#endif

#endif /* WMR_PREVIEW_H */
