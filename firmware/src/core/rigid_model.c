/* Planar rigid-body model: see wmr/rigid_model.h and docs/control.md. */
#include <math.h>

#include "wmr/rigid_model.h"

void wmr_rigid_model_init(const wmr_robot *r, wmr_rigid_model *m)
{
    const double R = r->wheel_radius_m;
    const double la = r->half_width_m;
    m->m_eff_kg = wmr_total_mass_kg(r) + 2.0 * r->wheel_spin_kgm2 / (R * R);
    m->i_eff_kgm2 = r->body_izz_kgm2 + r->load_izz_kgm2 + 2.0 * (r->wheel_mass_kg * la * la + r->wheel_diam_kgm2) +
                    2.0 * r->wheel_spin_kgm2 * la * la / (R * R);
    m->wheel_radius_m = R;
    m->half_width_m = la;
    m->gear_ratio = r->gear_ratio;
    m->coulomb_nm = r->coulomb_nm;
    m->viscous_kg_s = r->viscous_kg_s;
    m->rolling_n = r->rolling_coeff * wmr_total_mass_kg(r) * r->gravity_m_s2;
}

void wmr_rigid_inertia_torque(const wmr_rigid_model *m, double dvdot_m_s2, double dwdot_rad_s2,
                              double torque_nm[WMR_WHEELS])
{
    /* contact forces f0 + f1 = m vdot, l_a (f0 - f1) = I wdot; motor = R f / beta */
    const double k = m->wheel_radius_m / (2.0 * m->gear_ratio);
    const double fv = m->m_eff_kg * dvdot_m_s2;
    const double fw = m->i_eff_kgm2 * dwdot_rad_s2 / m->half_width_m;
    torque_nm[0] = k * (fv + fw);
    torque_nm[1] = k * (fv - fw);
}

static double friction_per_wheel_nm(const wmr_rigid_model *m, double wheel_rad_s, double sgn)
{
    const double R = m->wheel_radius_m;
    const double contact_n = 0.5 * m->viscous_kg_s * R * wheel_rad_s + 0.5 * m->rolling_n * sgn;
    return m->coulomb_nm * sgn + R * contact_n / m->gear_ratio;
}

void wmr_rigid_inverse(const wmr_rigid_model *m, double v_m_s, double w_rad_s, double vdot_m_s2, double wdot_rad_s2,
                       double torque_nm[WMR_WHEELS])
{
    wmr_rigid_inertia_torque(m, vdot_m_s2, wdot_rad_s2, torque_nm);
    const double R = m->wheel_radius_m;
    const double la = m->half_width_m;
    const double wheel[WMR_WHEELS] = {(v_m_s + la * w_rad_s) / R, (v_m_s - la * w_rad_s) / R}; /* (2-7) */
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double sgn = (wheel[i] >= 0.0) ? 1.0 : -1.0;
        torque_nm[i] += friction_per_wheel_nm(m, wheel[i], sgn);
    }
}

void wmr_rigid_forward(const wmr_rigid_model *m, double v_m_s, double w_rad_s, const double torque_nm[WMR_WHEELS],
                       double sign_eps_rad_s, double *vdot_m_s2, double *wdot_rad_s2)
{
    const double R = m->wheel_radius_m;
    const double la = m->half_width_m;
    const double wheel[WMR_WHEELS] = {(v_m_s + la * w_rad_s) / R, (v_m_s - la * w_rad_s) / R}; /* (2-7) */
    double f[WMR_WHEELS];
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double sgn = fmax(-1.0, fmin(1.0, wheel[i] / sign_eps_rad_s));
        const double net_nm = torque_nm[i] - friction_per_wheel_nm(m, wheel[i], sgn);
        f[i] = m->gear_ratio * net_nm / R;
    }
    *vdot_m_s2 = (f[0] + f[1]) / m->m_eff_kg;
    *wdot_rad_s2 = la * (f[0] - f[1]) / m->i_eff_kgm2;
}
