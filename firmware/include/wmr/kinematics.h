/*
 * Kinematics of the 2-d.o.f. robot (Kim & Moon 2003, section 2.2), pure C11,
 * no heap, no state. docs/kinematics.md derives every formula and gives the
 * sign conventions; docs/frames.md the frames.
 *
 * Conventions (docs/architecture.md): F fixed; B body, y forward, x right,
 * z up; heading theta about z, counter-clockwise; the direction of travel in
 * F is (-sin theta, cos theta). Wheel 0 is the right driven wheel at
 * x = +l_a (the paper's wheel 1), wheel 1 the left one. Positive wheel speed
 * drives the robot forward.
 *
 * Array arguments (units fixed by position):
 *   vel_b[3]  body velocity in B:   {v_x [m/s], v_y [m/s], w_z [rad/s]}
 *   vel_f[3]  body velocity in F:   {xdot [m/s], ydot [m/s], thetadot [rad/s]}
 *   pose_f[3] body pose in F:       {x [m], y [m], theta [rad]}
 *   wheel_rad_s[WMR_WHEELS]         driven-wheel spin rates [rad/s], index as the wheels
 * The geometry comes from wmr_robot: wheel_radius_m (R) and half_width_m
 * (l_a). The controlled point (2-13) is l_b_m ahead of the body centre along
 * y_B (wmr_control.control_point_m).
 *
 * Every function is O(1), allocates nothing and may be called with output
 * arrays that alias its inputs (inputs are read before outputs are written).
 */
#ifndef WMR_KINEMATICS_H
#define WMR_KINEMATICS_H

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* (2-7) inverse kinematics, as printed:
 *     w_0 = ( v_x + v_y + l_a w_z) / R,   w_1 = (-v_x + v_y - l_a w_z) / R.
 * The v_x column is the paper's: it is exact only for the nonholonomic case
 * v_x = 0 (a real lateral velocity is wheel side-slip and changes no wheel's
 * spin); for v_x != 0 the result, fed back through (2-11), reads as an extra
 * yaw rate v_x / l_a. Callers that track a reference pass v_x = 0. */
void wmr_kin_inverse(const wmr_robot *robot, const double vel_b[3], double wheel_rad_s[WMR_WHEELS]);

/* (2-11) forward kinematics from wheel speeds (the least-squares solution of
 * the paper): v_x = 0, v_y = R (w_0 + w_1) / 2, w_z = R (w_0 - w_1) / (2 l_a). */
void wmr_kin_forward(const wmr_robot *robot, const double wheel_rad_s[WMR_WHEELS], double vel_b[3]);

/* (2-12) body velocity in B -> F: (xdot, ydot) = Rot(theta) (v_x, v_y),
 * thetadot = w_z; with v_x = 0: xdot = -sin(theta) v_y, ydot = cos(theta) v_y. */
void wmr_kin_body_to_f(double theta_rad, const double vel_b[3], double vel_f[3]);

/* Inverse of wmr_kin_body_to_f: (v_x, v_y) = Rot(-theta) (xdot, ydot). A
 * v_x != 0 in the result is the part of the F velocity the robot cannot
 * produce (sideways). */
void wmr_kin_f_to_body(double theta_rad, const double vel_f[3], double vel_b[3]);

/* The input vector fields of the kinematic system qdot = f1 w_0 + f2 w_1:
 * for l_b_m = 0 the state is the body centre (x, y, theta), (2-12):
 *     f1 = R/(2 l_a) [-l_a sin th, l_a cos th,  1],
 *     f2 = R/(2 l_a) [-l_a sin th, l_a cos th, -1];
 * for l_b_m > 0 it is the controlled point (x_p, y_p, theta) of (2-13):
 *     f1 = R/(2 l_a) [-l_a sin th - l_b cos th, l_a cos th - l_b sin th,  1],
 *     f2 = R/(2 l_a) [-l_a sin th + l_b cos th, l_a cos th + l_b sin th, -1]
 * (the printed (2-13) has the l_b terms of f2 in both columns: docs/kinematics.md). */
void wmr_kin_input_fields(const wmr_robot *robot, double l_b_m, double theta_rad, double f1[3], double f2[3]);

/* (2-13) position of the controlled point in F:
 *     p = (x - l_b sin theta, y + l_b cos theta). */
void wmr_kin_point_position(double l_b_m, const double pose_f[3], double p_f_m[2]);

/* (2-13) velocity of the controlled point in F for forward speed v and yaw
 * rate w (v_x = 0):  pdot = A(theta) [v; w],
 *     A(theta) = [[-sin th, -l_b cos th], [cos th, -l_b sin th]]. */
void wmr_kin_point_velocity(double l_b_m, double theta_rad, double v_m_s, double w_rad_s, double pdot_f_m_s[2]);

/* Acceleration of the controlled point in F (time derivative of the above):
 *     pddot = A(theta) [vdot; wdot] + b,
 *     b = (-w v cos th + l_b w^2 sin th, -w v sin th - l_b w^2 cos th). */
void wmr_kin_point_acceleration(double l_b_m, double theta_rad, double v_m_s, double w_rad_s, double vdot_m_s2,
                                double wdot_rad_s2, double pddot_f_m_s2[2]);

/* The decoupling matrix A(theta) above (row-major, a[row][col]): maps
 * [v; w] to pdot and [vdot; wdot] to pddot - b. det A = l_b: invertible for
 * l_b > 0, rank 1 at the body centre. */
void wmr_kin_decoupling_matrix(double l_b_m, double theta_rad, double a[2][2]);

/* Map wheel speeds to the controlled point's velocity in F:
 * j = A(theta) [[R/2, R/2], [R/(2 l_a), -R/(2 l_a)]], det j = -l_b R^2 / (2 l_a). */
void wmr_kin_point_wheel_jacobian(const wmr_robot *robot, double l_b_m, double theta_rad, double j[2][2]);

/* Inverse of wmr_kin_point_acceleration: the body accelerations (vdot, wdot)
 * that give the point the F acceleration pddot at state (theta, v, w):
 *     vdot = -sin th (ax - bx) + cos th (ay - by),
 *     wdot = (-cos th (ax - bx) - sin th (ay - by)) / l_b.
 * What the PD law (5-1) on the controlled point uses. Returns 0, or -EDOM if
 * l_b_m is not finite and > 0 (no inverse at the body centre); the outputs
 * are written only on success. */
int wmr_kin_point_accel_to_body(double l_b_m, double theta_rad, double v_m_s, double w_rad_s,
                                const double pddot_f_m_s2[2], double *vdot_m_s2, double *wdot_rad_s2);

/* Inverse of wmr_kin_point_velocity: (v, w) = A(theta)^-1 pdot. Returns 0 or
 * -EDOM as wmr_kin_point_accel_to_body. */
int wmr_kin_point_vel_to_body(double l_b_m, double theta_rad, const double pdot_f_m_s[2], double *v_m_s,
                              double *w_rad_s);

/* Exact integration of the pose over a step that travels ds_m along the
 * direction of travel while the heading changes by dtheta_rad at a constant
 * rate (a circular arc; a straight line for dtheta = 0):
 *     x += -ds sinc(dth/2) sin(th + dth/2),  y += ds sinc(dth/2) cos(th + dth/2),
 *     th += dth,   sinc(u) = sin(u)/u (series near 0: no division by zero).
 * ds_m < 0 is travel backwards; theta is not wrapped (continuous heading). */
void wmr_kin_integrate_arc(const double pose_f[3], double ds_m, double dtheta_rad, double out_f[3]);

/* Dead-reckoning step from wheel angle increments (2-11 integrated over the
 * step): ds = R (d0 + d1) / 2, dtheta = R (d0 - d1) / (2 l_a), then
 * wmr_kin_integrate_arc. Exact if both wheels turned at constant rates. */
void wmr_kin_dead_reckon(const wmr_robot *robot, const double pose_f[3], const double dphi_rad[WMR_WHEELS],
                         double out_f[3]);

/* angle_rad wrapped to (-pi, pi]; non-finite input is returned unchanged. */
double wmr_kin_wrap_pi(double angle_rad);

#ifdef __cplusplus
}
#endif

#endif /* WMR_KINEMATICS_H */
