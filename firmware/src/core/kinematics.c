/*
 * Kinematics (firmware/include/wmr/kinematics.h; derivations in
 * docs/kinematics.md, frames in docs/frames.md). Pure C11, no state.
 */
#include "wmr/kinematics.h"

#include <errno.h>
#include <math.h>

void wmr_kin_inverse(const wmr_robot *robot, const double vel_b[3], double wheel_rad_s[WMR_WHEELS])
{
    const double r = robot->wheel_radius_m;
    const double la = robot->half_width_m;
    const double vx = vel_b[0];
    const double vy = vel_b[1];
    const double wz = vel_b[2];
    /* (2-7): (1/R) [[1, 1, l_a], [-1, 1, -l_a]] [v_x; v_y; w_z] */
    wheel_rad_s[0] = (vx + vy + la * wz) / r;
    wheel_rad_s[1] = (-vx + vy - la * wz) / r;
}

void wmr_kin_forward(const wmr_robot *robot, const double wheel_rad_s[WMR_WHEELS], double vel_b[3])
{
    const double r = robot->wheel_radius_m;
    const double la = robot->half_width_m;
    const double w0 = wheel_rad_s[0];
    const double w1 = wheel_rad_s[1];
    /* (2-11): R/(2 l_a) [[0, 0], [l_a, l_a], [1, -1]] [w_0; w_1] */
    vel_b[0] = 0.0;
    vel_b[1] = 0.5 * r * (w0 + w1);
    vel_b[2] = r * (w0 - w1) / (2.0 * la);
}

void wmr_kin_body_to_f(double theta_rad, const double vel_b[3], double vel_f[3])
{
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    const double vx = vel_b[0];
    const double vy = vel_b[1];
    const double wz = vel_b[2];
    /* (2-12): rotation of B by theta about z */
    vel_f[0] = c * vx - s * vy;
    vel_f[1] = s * vx + c * vy;
    vel_f[2] = wz;
}

void wmr_kin_f_to_body(double theta_rad, const double vel_f[3], double vel_b[3])
{
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    const double xd = vel_f[0];
    const double yd = vel_f[1];
    const double td = vel_f[2];
    vel_b[0] = c * xd + s * yd;
    vel_b[1] = -s * xd + c * yd;
    vel_b[2] = td;
}

void wmr_kin_input_fields(const wmr_robot *robot, double l_b_m, double theta_rad, double f1[3], double f2[3])
{
    const double r = robot->wheel_radius_m;
    const double la = robot->half_width_m;
    const double k = r / (2.0 * la);
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    /* (2-12) for l_b = 0, (2-13) (derived, docs/kinematics.md) for l_b > 0 */
    f1[0] = k * (-la * s - l_b_m * c);
    f1[1] = k * (la * c - l_b_m * s);
    f1[2] = k;
    f2[0] = k * (-la * s + l_b_m * c);
    f2[1] = k * (la * c + l_b_m * s);
    f2[2] = -k;
}

void wmr_kin_point_position(double l_b_m, const double pose_f[3], double p_f_m[2])
{
    const double th = pose_f[2];
    const double x = pose_f[0] - l_b_m * sin(th); /* (2-13) */
    const double y = pose_f[1] + l_b_m * cos(th);
    p_f_m[0] = x;
    p_f_m[1] = y;
}

void wmr_kin_decoupling_matrix(double l_b_m, double theta_rad, double a[2][2])
{
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    a[0][0] = -s;
    a[0][1] = -l_b_m * c;
    a[1][0] = c;
    a[1][1] = -l_b_m * s;
}

void wmr_kin_point_velocity(double l_b_m, double theta_rad, double v_m_s, double w_rad_s, double pdot_f_m_s[2])
{
    double a[2][2];
    wmr_kin_decoupling_matrix(l_b_m, theta_rad, a);
    pdot_f_m_s[0] = a[0][0] * v_m_s + a[0][1] * w_rad_s;
    pdot_f_m_s[1] = a[1][0] * v_m_s + a[1][1] * w_rad_s;
}

/* The velocity-product part b of the point's acceleration. */
static void point_accel_bias(double l_b_m, double theta_rad, double v_m_s, double w_rad_s, double b[2])
{
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    const double w2 = w_rad_s * w_rad_s;
    b[0] = -w_rad_s * v_m_s * c + l_b_m * w2 * s;
    b[1] = -w_rad_s * v_m_s * s - l_b_m * w2 * c;
}

void wmr_kin_point_acceleration(double l_b_m, double theta_rad, double v_m_s, double w_rad_s, double vdot_m_s2,
                                double wdot_rad_s2, double pddot_f_m_s2[2])
{
    double a[2][2];
    double b[2];
    wmr_kin_decoupling_matrix(l_b_m, theta_rad, a);
    point_accel_bias(l_b_m, theta_rad, v_m_s, w_rad_s, b);
    pddot_f_m_s2[0] = a[0][0] * vdot_m_s2 + a[0][1] * wdot_rad_s2 + b[0];
    pddot_f_m_s2[1] = a[1][0] * vdot_m_s2 + a[1][1] * wdot_rad_s2 + b[1];
}

void wmr_kin_point_wheel_jacobian(const wmr_robot *robot, double l_b_m, double theta_rad, double j[2][2])
{
    const double r = robot->wheel_radius_m;
    const double la = robot->half_width_m;
    const double m[2][2] = {{0.5 * r, 0.5 * r}, {r / (2.0 * la), -r / (2.0 * la)}}; /* (2-11) */
    double a[2][2];
    wmr_kin_decoupling_matrix(l_b_m, theta_rad, a);
    for (unsigned i = 0; i < 2u; ++i) {
        for (unsigned k = 0; k < 2u; ++k) {
            j[i][k] = a[i][0] * m[0][k] + a[i][1] * m[1][k];
        }
    }
}

/* A(theta)^-1 y, A of wmr_kin_decoupling_matrix; l_b already checked. */
static void solve_decoupling(double l_b_m, double theta_rad, const double y[2], double *u0, double *u1)
{
    const double c = cos(theta_rad);
    const double s = sin(theta_rad);
    *u0 = -s * y[0] + c * y[1];
    *u1 = (-c * y[0] - s * y[1]) / l_b_m;
}

int wmr_kin_point_accel_to_body(double l_b_m, double theta_rad, double v_m_s, double w_rad_s,
                                const double pddot_f_m_s2[2], double *vdot_m_s2, double *wdot_rad_s2)
{
    if (!isfinite(l_b_m) || !(l_b_m > 0.0)) {
        return -EDOM;
    }
    double b[2];
    point_accel_bias(l_b_m, theta_rad, v_m_s, w_rad_s, b);
    const double y[2] = {pddot_f_m_s2[0] - b[0], pddot_f_m_s2[1] - b[1]};
    solve_decoupling(l_b_m, theta_rad, y, vdot_m_s2, wdot_rad_s2);
    return 0;
}

int wmr_kin_point_vel_to_body(double l_b_m, double theta_rad, const double pdot_f_m_s[2], double *v_m_s,
                              double *w_rad_s)
{
    if (!isfinite(l_b_m) || !(l_b_m > 0.0)) {
        return -EDOM;
    }
    const double y[2] = {pdot_f_m_s[0], pdot_f_m_s[1]};
    solve_decoupling(l_b_m, theta_rad, y, v_m_s, w_rad_s);
    return 0;
}

/* sin(u)/u, by its series where the quotient would lose precision. */
static double sinc(double u)
{
    if (fabs(u) < 1e-3) {
        const double u2 = u * u;
        return 1.0 - u2 / 6.0 + u2 * u2 / 120.0; /* next term u^6/5040 < 2e-22 */
    }
    return sin(u) / u;
}

void wmr_kin_integrate_arc(const double pose_f[3], double ds_m, double dtheta_rad, double out_f[3])
{
    /* integral over the step of ds (-sin, cos)(theta + u dtheta) du, u in [0, 1]:
     * the chord has length ds sinc(dth/2) along the mid-step heading */
    const double half = 0.5 * dtheta_rad;
    const double mid = pose_f[2] + half;
    const double chord = ds_m * sinc(half);
    const double x = pose_f[0] - chord * sin(mid);
    const double y = pose_f[1] + chord * cos(mid);
    const double th = pose_f[2] + dtheta_rad;
    out_f[0] = x;
    out_f[1] = y;
    out_f[2] = th;
}

void wmr_kin_dead_reckon(const wmr_robot *robot, const double pose_f[3], const double dphi_rad[WMR_WHEELS],
                         double out_f[3])
{
    double d[3];
    wmr_kin_forward(robot, dphi_rad, d); /* (2-11) applied to angle increments */
    wmr_kin_integrate_arc(pose_f, d[1], d[2], out_f);
}

double wmr_kin_wrap_pi(double angle_rad)
{
    if (!isfinite(angle_rad)) {
        return angle_rad;
    }
    const double two_pi = 6.283185307179586476925286766559;
    double r = remainder(angle_rad, two_pi); /* in [-pi, pi] */
    if (r <= -0.5 * two_pi) {
        r += two_pi;
    }
    return r;
}
