/*
 * Controllability check of the kinematic model (Kim & Moon 2003, section
 * 2.3), evaluated numerically. docs/kinematics.md explains the results.
 *
 * The system qdot = f1(q) w_0 + f2(q) w_1 (wmr_kin_input_fields), state
 * q = (x, y, theta) of the body centre (l_b = 0, (2-12)) or of the controlled
 * point l_b ahead ((2-13)). Two facts are reported:
 *   - the Lie-algebra rank: rank [f1, f2, [f1, f2]] (3 = controllable by
 *     Chow's theorem). It is 3 at the body centre as well: the paper's
 *     [f1, f2] = 0 for (2-12) is an error (NOTES.md, docs/kinematics.md);
 *   - the decoupling rank: rank of the 2x2 map wheel speeds -> (xdot, ydot)
 *     of the point. 1 at the body centre (it cannot move sideways), 2 for
 *     l_b > 0: why the paper controls a point ahead of the axle.
 *
 * Bracket convention (the paper's, its premise 1):
 *     [f1, f2] = (d f2 / dq) f1 - (d f1 / dq) f2,
 * evaluated by central differences of directional derivatives.
 * Pure C11, no heap, no state; every function is O(1).
 */
#ifndef WMR_CONTROLLABILITY_H
#define WMR_CONTROLLABILITY_H

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A vector field on R^3: f(q) into out; ctx is the caller's. */
typedef void (*wmr_vector_field_fn)(const void *ctx, const double q[3], double out[3]);

/* Numerical Lie bracket [f1, f2](q) = D_{f1} f2 - D_{f2} f1, each directional
 * derivative D_v g = (g(q + h v) - g(q - h v)) / (2 h) with h = step / |v|
 * (so the probe moves q by step in each direction; error O(step^2)).
 * Returns 0, or -EINVAL if step is not finite and > 0 or a value is not
 * finite (out unchanged). */
int wmr_lie_bracket(wmr_vector_field_fn f1, const void *ctx1, wmr_vector_field_fn f2, const void *ctx2,
                    const double q[3], double step, double out[3]);

/* Rank of the 3x3 matrix with columns c0, c1, c2, scale-aware: columns with
 * norm <= rel_tol x (largest norm) count as zero; rank 3 if
 * |det| / (|c0| |c1| |c2|) > rel_tol (that ratio, in [0, 1], is 1 for
 * orthogonal columns: Hadamard's bound), else the largest r such that r
 * columns are independent by the same measure (|ci x cj| / (|ci| |cj|) for 2).
 * *measure, if not NULL, receives the normalised |det|. */
int wmr_rank3(const double c0[3], const double c1[3], const double c2[3], double rel_tol, double *measure);

/* Rank of the 2x2 matrix {m[0], m[1]; m[2], m[3]} (row-major), same
 * scale-aware rule: |det| / (|column 0| |column 1|) > rel_tol -> 2. */
int wmr_rank2x2(const double m[4], double rel_tol, double *measure);

typedef struct wmr_controllability {
    double f1[3], f2[3];       /* the input fields at the state checked */
    double bracket[3];         /* [f1, f2] (numerical) */
    int fields_rank;           /* rank [f1, f2]: 2 (the distribution) */
    int lie_rank;              /* rank [f1, f2, [f1, f2]]: 3 = controllable */
    double lie_measure;        /* normalised |det [f1 f2 [f1,f2]]|, in [0, 1] */
    int decoupling_rank;       /* rank of wheel speeds -> point (xdot, ydot) */
    double decoupling_measure; /* normalised |det| of that 2x2 map, in [0, 1] */
    double decoupling_det;     /* its determinant, = -l_b R^2 / (2 l_a) [m^2/rad^2] */
} wmr_controllability;

#define WMR_CONTROLLABILITY_TOL 1e-6 /* rel_tol of the check (numerical error ~1e-10) */

/* Check the system of the point l_b_m ahead of the body centre (0: the centre
 * itself, (2-12); > 0: (2-13)) at heading theta_rad. Returns 0, or -EINVAL
 * if l_b_m is not finite and >= 0 or the robot's R or l_a is not finite and
 * > 0 (*out unchanged). */
int wmr_controllability_check(const wmr_robot *robot, double l_b_m, double theta_rad, wmr_controllability *out);

#ifdef __cplusplus
}
#endif

#endif /* WMR_CONTROLLABILITY_H */
