/*
 * Controllability check by Lie brackets (firmware/include/wmr/controllability.h,
 * docs/kinematics.md). Pure C11, no state.
 */
#include "wmr/controllability.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>

#include "wmr/kinematics.h"

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* D_v g (q) by central differences with a probe of length step. */
static int directional(wmr_vector_field_fn g, const void *ctx, const double q[3], const double v[3], double step,
                       double out[3])
{
    const double nv = norm3(v);
    if (!isfinite(nv)) {
        return -EINVAL;
    }
    if (!(nv > 0.0)) {
        out[0] = out[1] = out[2] = 0.0;
        return 0;
    }
    const double h = step / nv;
    double qp[3];
    double qm[3];
    double gp[3];
    double gm[3];
    for (unsigned i = 0; i < 3u; ++i) {
        qp[i] = q[i] + h * v[i];
        qm[i] = q[i] - h * v[i];
    }
    g(ctx, qp, gp);
    g(ctx, qm, gm);
    for (unsigned i = 0; i < 3u; ++i) {
        out[i] = (gp[i] - gm[i]) / (2.0 * h);
    }
    return 0;
}

int wmr_lie_bracket(wmr_vector_field_fn f1, const void *ctx1, wmr_vector_field_fn f2, const void *ctx2,
                    const double q[3], double step, double out[3])
{
    if (f1 == NULL || f2 == NULL || !isfinite(step) || !(step > 0.0)) {
        return -EINVAL;
    }
    double v1[3];
    double v2[3];
    double d12[3];
    double d21[3];
    f1(ctx1, q, v1);
    f2(ctx2, q, v2);
    if (directional(f2, ctx2, q, v1, step, d12) != 0 || /* (d f2/dq) f1 */
        directional(f1, ctx1, q, v2, step, d21) != 0) { /* (d f1/dq) f2 */
        return -EINVAL;
    }
    double r[3];
    for (unsigned i = 0; i < 3u; ++i) {
        r[i] = d12[i] - d21[i];
        if (!isfinite(r[i])) {
            return -EINVAL;
        }
    }
    out[0] = r[0];
    out[1] = r[1];
    out[2] = r[2];
    return 0;
}

int wmr_rank3(const double c0[3], const double c1[3], const double c2[3], double rel_tol, double *measure)
{
    const double *cols[3] = {c0, c1, c2};
    double n[3];
    double nmax = 0.0;
    for (unsigned i = 0; i < 3u; ++i) {
        n[i] = norm3(cols[i]);
        nmax = fmax(nmax, n[i]);
    }
    double x[3];
    cross3(c1, c2, x);
    const double det = c0[0] * x[0] + c0[1] * x[1] + c0[2] * x[2];
    const double prod = n[0] * n[1] * n[2];
    const double m3 = (prod > 0.0) ? fabs(det) / prod : 0.0;
    if (measure != NULL) {
        *measure = m3;
    }
    if (!(nmax > 0.0)) {
        return 0;
    }
    int nonzero[3];
    int count = 0;
    for (unsigned i = 0; i < 3u; ++i) {
        nonzero[i] = (n[i] > rel_tol * nmax) ? 1 : 0;
        count += nonzero[i];
    }
    if (count == 3 && m3 > rel_tol) {
        return 3;
    }
    for (unsigned i = 0; i < 3u; ++i) {
        for (unsigned k = i + 1u; k < 3u; ++k) {
            if (nonzero[i] != 0 && nonzero[k] != 0) {
                cross3(cols[i], cols[k], x);
                if (norm3(x) / (n[i] * n[k]) > rel_tol) {
                    return 2;
                }
            }
        }
    }
    return (count > 0) ? 1 : 0;
}

int wmr_rank2x2(const double m[4], double rel_tol, double *measure)
{
    const double n0 = hypot(m[0], m[2]);
    const double n1 = hypot(m[1], m[3]);
    const double det = m[0] * m[3] - m[1] * m[2];
    const double prod = n0 * n1;
    const double m2 = (prod > 0.0) ? fabs(det) / prod : 0.0;
    if (measure != NULL) {
        *measure = m2;
    }
    const double nmax = fmax(n0, n1);
    if (!(nmax > 0.0)) {
        return 0;
    }
    if (n0 > rel_tol * nmax && n1 > rel_tol * nmax && m2 > rel_tol) {
        return 2;
    }
    return 1;
}

typedef struct field_ctx {
    const wmr_robot *robot;
    double l_b_m;
} field_ctx;

static void field1(const void *ctx, const double q[3], double out[3])
{
    const field_ctx *c = (const field_ctx *)ctx;
    double other[3];
    wmr_kin_input_fields(c->robot, c->l_b_m, q[2], out, other);
}

static void field2(const void *ctx, const double q[3], double out[3])
{
    const field_ctx *c = (const field_ctx *)ctx;
    double other[3];
    wmr_kin_input_fields(c->robot, c->l_b_m, q[2], other, out);
}

int wmr_controllability_check(const wmr_robot *robot, double l_b_m, double theta_rad, wmr_controllability *out)
{
    if (robot == NULL || out == NULL || !isfinite(l_b_m) || !(l_b_m >= 0.0) || !isfinite(theta_rad) ||
        !isfinite(robot->wheel_radius_m) || !(robot->wheel_radius_m > 0.0) || !isfinite(robot->half_width_m) ||
        !(robot->half_width_m > 0.0)) {
        return -EINVAL;
    }
    wmr_controllability r;
    const field_ctx ctx = {robot, l_b_m};
    /* q = (x, y, theta): the fields depend on theta only; x, y are arbitrary */
    const double q[3] = {0.3, -0.2, theta_rad};
    wmr_kin_input_fields(robot, l_b_m, theta_rad, r.f1, r.f2);
    /* probe of 1e-5 of the field's scale: truncation ~1e-10, rounding ~1e-11 */
    const double step = 1e-5;
    if (wmr_lie_bracket(field1, &ctx, field2, &ctx, q, step, r.bracket) != 0) {
        return -EINVAL;
    }
    double x[3];
    cross3(r.f1, r.f2, x);
    const double nf = norm3(r.f1) * norm3(r.f2);
    r.fields_rank = (nf > 0.0 && norm3(x) / nf > WMR_CONTROLLABILITY_TOL) ? 2 : 1;
    r.lie_rank = wmr_rank3(r.f1, r.f2, r.bracket, WMR_CONTROLLABILITY_TOL, &r.lie_measure);
    double j[2][2];
    wmr_kin_point_wheel_jacobian(robot, l_b_m, theta_rad, j);
    r.decoupling_det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    const double jm[4] = {j[0][0], j[0][1], j[1][0], j[1][1]};
    r.decoupling_rank = wmr_rank2x2(jm, WMR_CONTROLLABILITY_TOL, &r.decoupling_measure);
    *out = r;
    return 0;
}
