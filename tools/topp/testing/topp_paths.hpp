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
#include <string>
#include <vector>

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

/*
 * Synthetic extra constraints (Problem::rows) of the same robot, of the kinds
 * the planner will pass; magnitudes chosen so that several of them bind on
 * the paper-like path (docs/time-optimal.md, "Rows"). With F_x,i = beta
 * tau_i / R (wheel inertia neglected), F_y,i = m kappa sdot^2 / 2 and the
 * normal force of driven wheel i
 *     N_i = m g f_drive - m h sddot / (2 L) + s_i m h kappa sdot^2 / (4 l_a)
 * (casters at the other end: f_caster, +m h sddot / (2 L)), the rows are
 *   0..3   torque-speed line: +-(tau_i + k_m omega_i) <= stall, omega_i = beta (1 + s_i l_a kappa) sdot / R
 *   4..7   current limit: +-tau_i <= current_limit
 *   8..23  grip, 8 faces per driven wheel: cos th F_x + sin th F_y <= mu N_i, th = 2 pi f / 8
 *   24..27 least normal force: N >= n_min at the two wheels and two casters
 *   28     lateral acceleration |kappa| sdot^2 <= lat_max (a = 0)
 *   29     yaw rate |kappa| sdot <= yaw_rate_max (a = 0)
 */
struct RowModel {
    double stall_nm = 8.0;
    double k_motor_nm_s_rad = 0.1;
    double current_limit_nm = 5.0;
    double mu = 0.25;
    double cg_height_m = 0.5;
    double wheelbase_m = 1.0;
    double f_drive = 0.35; /* static share of the weight on each driven wheel */
    double f_caster = 0.15;
    double n_min_n = 130.0;
    double lat_max_m_s2 = 1.5;
    double yaw_rate_max_rad_s = 0.8;
};

constexpr std::size_t kModelRows = 30;

inline std::vector<std::string> model_row_names()
{
    std::vector<std::string> n;
    for (const char *w : {"right", "left"}) {
        n.push_back(std::string("torque-speed ") + w + " max");
        n.push_back(std::string("torque-speed ") + w + " min");
    }
    for (const char *w : {"right", "left"}) {
        n.push_back(std::string("current ") + w + " max");
        n.push_back(std::string("current ") + w + " min");
    }
    for (const char *w : {"right", "left"}) {
        for (int f = 0; f < 8; ++f)
            n.push_back(std::string("grip ") + w + " face " + std::to_string(f));
    }
    n.insert(n.end(), {"normal force right wheel", "normal force left wheel", "normal force right caster",
                       "normal force left caster", "lateral acceleration", "yaw rate"});
    return n;
}

inline void model_rows_at(const Robot &r, const RowModel &m, const Path &p, double s_m, Row out[kModelRows])
{
    double k = 0.0, dk = 0.0;
    p.curvature(s_m, &k, &dk);
    const Coeffs c = coeffs_at(r, p, s_m);
    const double mg = r.mass_kg * r.gravity_m_s2, force_per_nm = r.gear_ratio / r.radius_m;
    const double lon = r.mass_kg * m.cg_height_m / (2.0 * m.wheelbase_m);
    const double lat = r.mass_kg * m.cg_height_m * k / (4.0 * r.half_width_m);
    std::size_t j = 0;
    for (std::size_t i = 0; i < kDrives; ++i) {
        const double sg = (i == 0) ? 1.0 : -1.0;
        const double kw = m.k_motor_nm_s_rad * r.gear_ratio * (1.0 + sg * r.half_width_m * k) / r.radius_m;
        out[j++] = Row{c.a[i], c.b[i], c.c[i] + kw, c.d[i] - m.stall_nm};
        out[j++] = Row{-c.a[i], -c.b[i], -c.c[i] - kw, -c.d[i] - m.stall_nm};
    }
    for (std::size_t i = 0; i < kDrives; ++i) {
        out[j++] = Row{c.a[i], c.b[i], c.c[i], c.d[i] - m.current_limit_nm};
        out[j++] = Row{-c.a[i], -c.b[i], -c.c[i], -c.d[i] - m.current_limit_nm};
    }
    for (std::size_t i = 0; i < kDrives; ++i) {
        const double sg = (i == 0) ? 1.0 : -1.0;
        for (int f = 0; f < 8; ++f) {
            const double cx = std::cos(2.0 * kPi * f / 8.0) * force_per_nm, sy = std::sin(2.0 * kPi * f / 8.0);
            out[j++] = Row{cx * c.a[i] + m.mu * lon, cx * c.b[i] + sy * 0.5 * r.mass_kg * k - m.mu * sg * lat,
                           cx * c.c[i], cx * c.d[i] - m.mu * mg * m.f_drive};
        }
    }
    out[j++] = Row{lon, -lat, 0.0, m.n_min_n - mg * m.f_drive};
    out[j++] = Row{lon, lat, 0.0, m.n_min_n - mg * m.f_drive};
    out[j++] = Row{-lon, -lat, 0.0, m.n_min_n - mg * m.f_caster};
    out[j++] = Row{-lon, lat, 0.0, m.n_min_n - mg * m.f_caster};
    out[j++] = Row{0.0, std::fabs(k), 0.0, -m.lat_max_m_s2};
    out[j++] = Row{0.0, 0.0, std::fabs(k), -m.yaw_rate_max_rad_s};
}

/* Fills problem->rows with the model's rows at the problem's samples. */
inline void add_model_rows(const Robot &r, const RowModel &m, const Path &p, Problem *pr)
{
    const std::size_t n = pr->a_nm_s2_m.size();
    pr->rows_per_sample = kModelRows;
    pr->row_names = model_row_names();
    pr->rows.resize(n * kModelRows);
    for (std::size_t k = 0; k < n; ++k)
        model_rows_at(r, m, p, static_cast<double>(k) * pr->ds_m, &pr->rows[k * kModelRows]);
}

} // namespace testing
} // namespace topp
} // namespace wmr

#endif /* WMR_TOPP_PATHS_HPP */
