/*
 * Time-scaling arithmetic on the path-parameterised inverse dynamics
 *     tau = a sddot + b sdot^2 + c sdot + d            (plan.h)
 * shared by the step function's scaler, the synthesised test plans and any
 * tool. Pure, O(1), no allocation. docs/control.md.
 */
#ifndef WMR_SCALER_H
#define WMR_SCALER_H

#ifdef __cplusplus
extern "C" {
#endif

/* Largest rate r in [0, cap] such that q r'^2 + p r' + d stays inside
 * [lo, hi] for every r' in [0, r]: the admissible interval of (4-7),
 * generalised to terms linear in r (viscous) and constant in r (Coulomb,
 * rolling). Returns 0 if d itself is outside [lo, hi]. For the paper's time
 * scaling q = a sddot + b sdot^2, p = c sdot. */
double wmr_max_rate(double q, double p, double d, double lo, double hi, double cap);

/* Interval of sddot keeping a sddot + rest inside [lo, hi] (rest = b sdot^2 +
 * c sdot + d). Narrows *sddot_min / *sddot_max (the caller initialises them,
 * e.g. to -/+ a cap). Returns 0, or -1 if no sddot satisfies the constraint
 * (|a| negligible and rest outside [lo, hi]); the bounds are then untouched. */
int wmr_sddot_interval(double a, double rest, double lo, double hi, double *sddot_min, double *sddot_max);

#ifdef __cplusplus
}
#endif

#endif /* WMR_SCALER_H */
