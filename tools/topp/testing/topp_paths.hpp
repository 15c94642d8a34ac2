/*
 * Test and benchmark tables for the TOPP solver: a documented unicycle-like
 * model of a paper-like robot (Table 1 masses and geometry) on a few paths,
 * giving the path-parameterised inverse dynamics
 *     tau_i = a_i(s) sddot + b_i(s) sdot^2 + c_i(s) sdot + d_i(s)
 * as a function of s (so that a reference can sample it on any grid).
 * This is NOT the planner's model (tools/planner, docs/model.md); it only has
 * the right structure and magnitudes. docs/time-optimal.md derives it:
 *
 *   body: m vdot = F_0 + F_1 - xi_v v - xi_r m g,   I omegadot = l_a (F_0 - F_1)
 *   path: v = sdot, omega = kappa sdot, omegadot = kappa sddot + kappa' sdot^2
 *   wheel i (sign s_0 = +1 right, s_1 = -1 left): phiddot_i = (vdot + s_i l_a omegadot) / R
 *   motor: beta tau_i = R F_i + J_w phiddot_i + beta tau_c sign(1 + s_i l_a kappa)
 *
 * so, with F_i = (m vdot + xi_v v + xi_r m g) / 2 + s_i I omegadot / (2 l_a):
 *   a_i = [R (m/2 + s_i I kappa / (2 l_a)) + J_w (1 + s_i l_a kappa) / R] / beta
 *   b_i = s_i kappa' [R I / (2 l_a) + J_w l_a / R] / beta
 *   c_i = R xi_v / (2 beta)
 *   d_i = R xi_r m g / (2 beta) + tau_c sign(1 + s_i l_a kappa)
 * The Coulomb sign is exact for sdot > 0: a wheel's direction depends on the
 * curvature only. a_i changes sign where kappa = -s_i (m R^2/2 + J_w) /
 * (I R^2 / (2 l_a) + J_w l_a), about 1.9 1/m: the S-curve crosses it.
 */
#ifndef WMR_TOPP_PATHS_HPP
#define WMR_TOPP_PATHS_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <functional>

#include "wmr/topp.hpp"

namespace wmr {
namespace topp {
namespace testing {

constexpr double kPi = 3.14159265358979323846;

struct Robot {
    double mass_kg = 120.5 + 2.0 * 1.55;                                               /* m_b + 2 m_w, no load */
    double izz_kgm2 = 120.5 * (1.6 * 1.6 + 1.6 * 1.6) / 12.0 + 2.0 * 1.55 * 0.8 * 0.8; /* box + wheels */
    double wheel_spin_kgm2 = 0.5 * 1.55 * 0.18 * 0.18;
    double radius_m = 0.18;
    double half_width_m = 0.8;
    double gear_ratio = 4.0;
    double viscous_kg_s = 40.0;
    double coulomb_nm = 0.01;
    double rolling_coeff = 0.001;
    double gravity_m_s2 = 9.81;
};

/* Curvature and its derivative along a path of length length_m. */
struct Path {
    const char *name;
    double length_m;
    std::function<void(double s_m, double *kappa_1_m, double *dkappa_1_m2)> curvature;
};

struct Coeffs {
    std::array<double, kDrives> a, b, c, d;
};

inline Coeffs coeffs_at(const Robot &r, const Path &p, double s_m)
{
    double k = 0.0, dk = 0.0;
    p.curvature(s_m, &k, &dk);
    Coeffs out{};
    for (std::size_t i = 0; i < kDrives; ++i) {
        const double sg = (i == 0) ? 1.0 : -1.0;
        const double wheel = 1.0 + sg * r.half_width_m * k; /* wheel speed / v, times R */
        out.a[i] = (r.radius_m * (0.5 * r.mass_kg + sg * r.izz_kgm2 * k / (2.0 * r.half_width_m)) +
                    r.wheel_spin_kgm2 * wheel / r.radius_m) /
                   r.gear_ratio;
        out.b[i] =
            sg * dk *
            (r.radius_m * r.izz_kgm2 / (2.0 * r.half_width_m) + r.wheel_spin_kgm2 * r.half_width_m / r.radius_m) /
            r.gear_ratio;
        out.c[i] = r.radius_m * r.viscous_kg_s / (2.0 * r.gear_ratio);
        out.d[i] = r.radius_m * r.rolling_coeff * r.mass_kg * r.gravity_m_s2 / (2.0 * r.gear_ratio) +
                   r.coulomb_nm * ((wheel > 0.0) ? 1.0 : (wheel < 0.0 ? -1.0 : 0.0));
    }
    return out;
}

/* Straight line, 5 m. */
inline Path straight_path()
{
    return Path{"straight 5 m", 5.0, [](double, double *k, double *dk) { *k = 0.0, *dk = 0.0; }};
}

/* Quarter circle of radius 1 m, left turn (kappa = 1 1/m). */
inline Path arc_path()
{
    return Path{"arc r = 1 m, 90 deg", 0.5 * kPi, [](double, double *k, double *dk) { *k = 1.0, *dk = 0.0; }};
}

/* S-curve, 6 m: kappa = 2.5 sin(2 pi s / 6); the inner wheel's a_i crosses 0. */
inline Path s_curve_path()
{
    return Path{"S-curve 6 m, kappa 2.5 sin", 6.0, [](double s, double *k, double *dk) {
                    const double w = 2.0 * kPi / 6.0;
                    *k = 2.5 * std::sin(w * s);
                    *dk = 2.5 * w * std::cos(w * s);
                }};
}

/* Paper-like path: about the paper's 7.6 m from (0, 0, 0 deg) towards
 * (1.5 m, 7 m, 90 deg): heading turns by 90 deg with a smooth curvature
 * kappa = (pi/2) / L (1 - cos(2 pi s / L)). */
inline Path paper_like_path()
{
    constexpr double L = 7.6;
    return Path{"paper-like 7.6 m, 90 deg", L, [](double s, double *k, double *dk) {
                    const double w = 2.0 * kPi / L;
                    *k = (0.5 * kPi / L) * (1.0 - std::cos(w * s));
                    *dk = (0.5 * kPi / L) * w * std::sin(w * s);
                }};
}

/* Problem on n samples of the path (ds = L / (n - 1)); limits filled in. */
inline Problem make_problem(const Robot &r, const Path &p, std::size_t n, double tau_limit_nm, double sdot_max_m_s,
                            double sddot_max_m_s2)
{
    Problem pr;
    pr.ds_m = p.length_m / static_cast<double>(n - 1);
    pr.a_nm_s2_m.resize(n);
    pr.b_nm_s2_m2.resize(n);
    pr.c_nm_s_m.resize(n);
    pr.d_nm.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        const Coeffs c = coeffs_at(r, p, static_cast<double>(k) * pr.ds_m);
        pr.a_nm_s2_m[k] = c.a;
        pr.b_nm_s2_m2[k] = c.b;
        pr.c_nm_s_m[k] = c.c;
        pr.d_nm[k] = c.d;
    }
    pr.tau_min_nm = -tau_limit_nm;
    pr.tau_max_nm = tau_limit_nm;
    pr.sdot_max_m_s = sdot_max_m_s;
    pr.sddot_max_m_s2 = sddot_max_m_s2;
    return pr;
}

} // namespace testing
} // namespace topp
} // namespace wmr

#endif /* WMR_TOPP_PATHS_HPP */
