/*
 * Brute-force reference for the TOPP tests: fine-grid integration of the
 * switching curves, independent of the solver's reachability sets.
 *
 * On a grid of spacing h (10-50x finer than the solver's), with the
 * coefficients evaluated at the fine points from the model:
 *   1. maximum-velocity curve (MVC): the largest sdot at which some sddot
 *      keeps both drives inside the limits (and sdot <= sdot_max), found by a
 *      scan and bisection;
 *   2. backward from the end speed with the largest deceleration, explicit
 *      step x_j = x_{j+1} - 2 h u_min(s_{j+1}, x_{j+1}), clipped to the MVC;
 *   3. forward from the start speed with the largest acceleration,
 *      x_{j+1} = x_j + 2 h u_max(s_j, x_j), clipped to the backward curve.
 * The result is the pointwise minimum of the three curves (the forward curve,
 * already clipped), and its duration sum 2 h / (sdot_j + sdot_{j+1}).
 * Extra rows (a u + b sdot^2 + c sdot + d <= 0, Problem::rows) are taken
 * from an optional function of s, evaluated at the fine points too.
 */
#ifndef WMR_TOPP_REFERENCE_HPP
#define WMR_TOPP_REFERENCE_HPP

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "topp_paths.hpp"

namespace reference {

using CoeffFn = std::function<wmr::topp::testing::Coeffs(double s_m)>;
/* Rows at s: appends them to *out (cleared by the caller). */
using RowFn = std::function<void(double s_m, std::vector<wmr::topp::Row> *out)>;

struct Limits {
    double lo_nm, hi_nm, sdot_max_m_s, sddot_max_m_s2;
};

/* Admissible sddot interval at (coefficients, rows, sdot); empty if lo > hi. */
inline void u_bounds(const wmr::topp::testing::Coeffs &c, const std::vector<wmr::topp::Row> &rows, double y,
                     const Limits &l, double *u_lo, double *u_hi)
{
    double lo = -l.sddot_max_m_s2, hi = l.sddot_max_m_s2;
    for (std::size_t i = 0; i < wmr::topp::kDrives; ++i) {
        const double rest = c.b[i] * y * y + c.c[i] * y + c.d[i];
        if (c.a[i] > 0.0) {
            lo = std::max(lo, (l.lo_nm - rest) / c.a[i]);
            hi = std::min(hi, (l.hi_nm - rest) / c.a[i]);
        } else if (c.a[i] < 0.0) {
            lo = std::max(lo, (l.hi_nm - rest) / c.a[i]);
            hi = std::min(hi, (l.lo_nm - rest) / c.a[i]);
        } else if (rest < l.lo_nm || rest > l.hi_nm) {
            lo = std::numeric_limits<double>::infinity();
        }
    }
    for (const wmr::topp::Row &r : rows) {
        const double rest = r.b * y * y + r.c * y + r.d;
        if (r.a > 0.0) {
            hi = std::min(hi, -rest / r.a);
        } else if (r.a < 0.0) {
            lo = std::max(lo, -rest / r.a);
        } else if (rest > 0.0) {
            lo = std::numeric_limits<double>::infinity();
        }
    }
    *u_lo = lo;
    *u_hi = hi;
}

inline bool admissible(const wmr::topp::testing::Coeffs &c, const std::vector<wmr::topp::Row> &rows, double y,
                       const Limits &l)
{
    double lo = 0.0, hi = 0.0;
    u_bounds(c, rows, y, l, &lo, &hi);
    return lo <= hi;
}

inline double mvc(const wmr::topp::testing::Coeffs &c, const std::vector<wmr::topp::Row> &rows, const Limits &l)
{
    if (!admissible(c, rows, 0.0, l))
        return 0.0;
    constexpr int kScan = 64;
    double ok = 0.0;
    for (int j = 1; j <= kScan; ++j) {
        const double y = l.sdot_max_m_s * j / kScan;
        if (!admissible(c, rows, y, l)) {
            double bad = y;
            for (int it = 0; it < 60; ++it) {
                const double mid = 0.5 * (ok + bad);
                (admissible(c, rows, mid, l) ? ok : bad) = mid;
            }
            return ok;
        }
        ok = y;
    }
    return l.sdot_max_m_s;
}

struct Profile {
    std::vector<double> sdot_m_s;
    double h_m;
    double duration_s;
};

inline Profile solve(const CoeffFn &coeffs, double length_m, std::size_t fine_n, const Limits &l, double sdot_start_m_s,
                     double sdot_end_m_s, const RowFn &row_fn = nullptr)
{
    const double h = length_m / static_cast<double>(fine_n - 1);
    std::vector<wmr::topp::testing::Coeffs> c(fine_n);
    std::vector<std::vector<wmr::topp::Row>> rows(fine_n);
    std::vector<double> xm(fine_n), xb(fine_n), xf(fine_n);
    for (std::size_t j = 0; j < fine_n; ++j) {
        c[j] = coeffs(static_cast<double>(j) * h);
        if (row_fn)
            row_fn(static_cast<double>(j) * h, &rows[j]);
        const double y = mvc(c[j], rows[j], l);
        xm[j] = y * y;
    }
    xb[fine_n - 1] = std::min(sdot_end_m_s * sdot_end_m_s, xm[fine_n - 1]);
    for (std::size_t j = fine_n - 1; j-- > 0;) {
        double lo = 0.0, hi = 0.0;
        u_bounds(c[j + 1], rows[j + 1], std::sqrt(xb[j + 1]), l, &lo, &hi);
        xb[j] = std::max(0.0, std::min(xb[j + 1] - 2.0 * h * lo, xm[j]));
    }
    xf[0] = std::min(sdot_start_m_s * sdot_start_m_s, xb[0]);
    for (std::size_t j = 0; j + 1 < fine_n; ++j) {
        double lo = 0.0, hi = 0.0;
        u_bounds(c[j], rows[j], std::sqrt(xf[j]), l, &lo, &hi);
        xf[j + 1] = std::max(0.0, std::min(xf[j] + 2.0 * h * hi, std::min(xb[j + 1], xm[j + 1])));
    }
    Profile p;
    p.h_m = h;
    p.sdot_m_s.resize(fine_n);
    p.duration_s = 0.0;
    for (std::size_t j = 0; j < fine_n; ++j)
        p.sdot_m_s[j] = std::sqrt(xf[j]);
    for (std::size_t j = 0; j + 1 < fine_n; ++j)
        p.duration_s += 2.0 * h / (p.sdot_m_s[j] + p.sdot_m_s[j + 1]);
    return p;
}

} // namespace reference

#endif
