/*
 * Synthesised plans for tests, the benchmark and the loop's demo run
 * (`wmr-controller --plan builtin:...`): a path (straight line, circular arc,
 * or a cubic Bezier between two poses such as the paper's start and goal),
 * a trapezoidal nominal time law, and the inverse-dynamics coefficients of the
 * planar rigid-body model (wmr/rigid_model.h). The real plans come from the
 * planner (tools/planner, the paper's model); these exist so that the
 * firmware can be tested against a plan whose dynamics are exactly those of
 * its in-process plant. Pure, no allocation: samples go to caller storage.
 */
#ifndef WMR_PLAN_SYNTH_H
#define WMR_PLAN_SYNTH_H

#include <stddef.h>
#include <stdint.h>

#include "wmr/params.h"
#include "wmr/plan.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum wmr_synth_path_kind {
    WMR_SYNTH_LINE = 0,   /* straight, length_m, from start */
    WMR_SYNTH_ARC = 1,    /* circle of curvature_1_m (> 0 turns left), length_m */
    WMR_SYNTH_BEZIER = 2, /* cubic Bezier start -> goal, tangent handles handle_m */
} wmr_synth_path_kind;

typedef struct wmr_synth_spec {
    wmr_synth_path_kind kind;
    double start_pose[3];  /* x_m, y_m, theta_rad in F */
    double goal_pose[3];   /* BEZIER only */
    double length_m;       /* LINE, ARC */
    double curvature_1_m;  /* ARC */
    double handle_m[2];    /* BEZIER: start and goal handle lengths */
    double duration_s;     /* nominal T */
    double accel_time_s;   /* trapezoid ramp time (< T / 2) */
    uint32_t sample_count; /* grid points */
    uint8_t with_optimal;  /* 1: fill sdot_opt_m_s (grid forward-backward pass) */
} wmr_synth_spec;

/* The paper's experiment: (0, 0, 0) to (1.5 m, 7 m, 90 deg), T = 17 s,
 * 0.5 s ramps (section 6), as a Bezier with 3 m handles. */
void wmr_synth_paper_spec(wmr_synth_spec *spec, uint32_t sample_count);

/* Build the plan for params (model hash, limits and dynamics of params).
 * storage: capacity samples. Returns 0, or -EINVAL (bad spec: message in
 * err) / -E2BIG (capacity). header.eta_paper follows (4-7) on the peak
 * torque ratio, eta_exact is wmr_max_rate's minimum over samples. */
int wmr_synth_plan(const wmr_params *params, const wmr_synth_spec *spec, wmr_plan_sample *storage, size_t capacity,
                   wmr_plan *out, char *err, size_t err_len);

/* Peak |feed-forward torque| of the nominal time law over the plan [N m]. */
double wmr_plan_nominal_peak_nm(const wmr_plan *plan);

#ifdef __cplusplus
}
#endif

#endif /* WMR_PLAN_SYNTH_H */
