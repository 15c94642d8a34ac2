/* Time-scaling arithmetic: see wmr/scaler.h. */
#include <math.h>

#include "wmr/scaler.h"

/* Smallest root > 0 of q r^2 + p r + e = 0 with e <= 0 (the function starts
 * at or below zero), or HUGE_VAL if it never crosses zero for r > 0. */
static double first_crossing(double q, double p, double e)
{
    if (!(e < 0.0) && (p > 0.0 || (!(p < 0.0) && q > 0.0))) {
        return 0.0; /* on the limit already and moving out of it */
    }
    if (fabs(q) <= 1e-300) {
        return (p > 0.0) ? -e / p : HUGE_VAL;
    }
    const double disc = p * p - 4.0 * q * e;
    if (disc < 0.0) {
        return HUGE_VAL; /* q < 0 and the parabola stays below zero */
    }
    const double sq = sqrt(disc);
    const double t = -0.5 * (p + ((p >= 0.0) ? sq : -sq)); /* stable pair of roots */
    double best = HUGE_VAL;
    const double r1 = t / q;
    if (r1 > 0.0) {
        best = r1;
    }
    if (fabs(t) > 0.0) {
        const double r2 = e / t;
        if (r2 > 0.0 && r2 < best) {
            best = r2;
        }
    }
    return best;
}

double wmr_max_rate(double q, double p, double d, double lo, double hi, double cap)
{
    if (!(d <= hi) || !(d >= lo)) {
        return 0.0;
    }
    const double up = first_crossing(q, p, d - hi);
    const double down = first_crossing(-q, -p, lo - d);
    return fmin(cap, fmin(up, down));
}

int wmr_sddot_interval(double a, double rest, double lo, double hi, double *sddot_min, double *sddot_max)
{
    if (fabs(a) < 1e-12) {
        return (rest >= lo && rest <= hi) ? 0 : -1;
    }
    double x0 = (lo - rest) / a;
    double x1 = (hi - rest) / a;
    if (a < 0.0) {
        const double t = x0;
        x0 = x1;
        x1 = t;
    }
    *sddot_min = fmax(*sddot_min, x0);
    *sddot_max = fmin(*sddot_max, x1);
    return 0;
}
