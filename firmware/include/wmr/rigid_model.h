/*
 * The planar rigid-body model the controller's feedback term uses, and the
 * in-process "ideal" plant and the synthesised test plans are built from
 * (docs/control.md, "Effective inertia"). It is NOT the paper's full 3-D
 * Newton-Euler model (that one is the planner's, docs/model.md): the body,
 * load and wheels are lumped into
 *
 *     m_eff = m_b + m_L + 2 m_w + 2 J_spin / R^2
 *     I_eff = I_b + I_L + 2 (m_w l_a^2 + J_diam) + 2 J_spin l_a^2 / R^2
 *
 * with the centre of mass on the axle (B origin). The wheel-spin terms are
 * what the kinetic energy sum_i J_spin w_i^2 / 2 with (2-7) adds. Friction is
 * Table 1's, per driven wheel i at ground speed R w_i:
 *     Coulomb  xi_c sgn(w_i) at the motor,
 *     viscous  (xi_v / 2) R w_i at the contact (xi_v split over the two wheels),
 *     rolling  xi_r (m_tot g / 2) sgn(w_i) at the contact.
 * Pure functions, O(1), no allocation.
 */
#ifndef WMR_RIGID_MODEL_H
#define WMR_RIGID_MODEL_H

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct wmr_rigid_model {
    double m_eff_kg;       /* translational effective mass */
    double i_eff_kgm2;     /* yaw effective inertia about B */
    double wheel_radius_m; /* R */
    double half_width_m;   /* l_a */
    double gear_ratio;     /* beta */
    double coulomb_nm;     /* xi_c, at the motor */
    double viscous_kg_s;   /* xi_v, whole body */
    double rolling_n;      /* xi_r m_tot g, whole robot [N] */
} wmr_rigid_model;

void wmr_rigid_model_init(const wmr_robot *robot, wmr_rigid_model *m);

/* Motor torques giving body accelerations (vdot, wdot) at speeds (v, w),
 * friction included; sgn(0) = +1 (forward), as the plan's sdot >= 0. */
void wmr_rigid_inverse(const wmr_rigid_model *m, double v_m_s, double w_rad_s, double vdot_m_s2, double wdot_rad_s2,
                       double torque_nm[WMR_WHEELS]);

/* Motor torques of the pure inertia part for an acceleration change
 * (dvdot, dwdot): the computed-torque feedback map. */
void wmr_rigid_inertia_torque(const wmr_rigid_model *m, double dvdot_m_s2, double dwdot_rad_s2,
                              double torque_nm[WMR_WHEELS]);

/* Forward dynamics: body accelerations from motor torques. Friction signs use
 * a regularised sign (linear below sign_eps_rad_s of wheel speed) so that a
 * plant at rest does not chatter. */
void wmr_rigid_forward(const wmr_rigid_model *m, double v_m_s, double w_rad_s, const double torque_nm[WMR_WHEELS],
                       double sign_eps_rad_s, double *vdot_m_s2, double *wdot_rad_s2);

#ifdef __cplusplus
}
#endif

#endif /* WMR_RIGID_MODEL_H */
