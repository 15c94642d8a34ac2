/*
 * The slipping plant's contact mechanics (sim/include/wmr/contact.hpp);
 * docs/sim.md, "Slip", derives each function.
 */
#include "wmr/contact.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::sim::contact {

namespace {

constexpr int kMaxSweeps = 60;
constexpr int kMaxNewton = 30;

/* min 1/2 (ax fx^2 + ay fy^2) + rx fx + ry fy over fx^2 + fy^2 <= rho^2,
 * ax, ay > 0: a 2-D trust-region problem with a diagonal matrix. Outside the
 * disc the minimum is f(lambda) = -(rx / (ax + lambda), ry / (ay + lambda))
 * with |f| = rho; Newton on 1 / |f(lambda)| - 1 / rho (concave, increasing)
 * from lambda = 0 converges from below without overshoot (More & Sorensen). */
void disc_min(double ax, double ay, double rx, double ry, double rho, double *fx, double *fy)
{
    double px = -rx / ax, py = -ry / ay;
    double norm = std::sqrt(px * px + py * py);
    if (!(rho > 0.0)) {
        *fx = 0.0;
        *fy = 0.0;
        return;
    }
    if (norm > rho) {
        double lam = 0.0;
        for (int it = 0; it < kMaxNewton && std::fabs(norm - rho) > 1e-13 * rho; ++it) {
            const double slope = (px * px / (ax + lam) + py * py / (ay + lam)) / (norm * norm * norm);
            lam += (1.0 / rho - 1.0 / norm) / slope;
            px = -rx / (ax + lam);
            py = -ry / (ay + lam);
            norm = std::sqrt(px * px + py * py);
        }
        px *= rho / norm; /* on the circle exactly */
        py *= rho / norm;
    }
    *fx = px;
    *fy = py;
}

double use_of(double fx, double fy, double n)
{
    return std::sqrt(fx * fx + fy * fy) / n;
}

} /* namespace */

Support support(double weight_n, double roll_nm, double pitch_nm, double half_width_m, double caster_offset_m)
{
    Support s;
    const double q = 0.25 * weight_n;
    const double dr = roll_nm / (2.0 * half_width_m), dp = pitch_nm / (2.0 * caster_offset_m);
    const std::array<double, 4> raw{{q + dr, q - dr, q + dp, q - dp}};
    const auto low = std::min_element(raw.begin(), raw.end());
    s.min_raw_n = *low;
    s.tipped =
        !(weight_n > 0.0) || std::fabs(roll_nm) / half_width_m + std::fabs(pitch_nm) / caster_offset_m > weight_n;
    if (s.tipped || *low >= 0.0) {
        std::transform(raw.begin(), raw.end(), s.n.begin(), [](double v) { return std::fmax(0.0, v); });
        return s;
    }
    /* one contact lifts (inside the rhombus at most one split is negative):
     * the opposite one carries that axis's whole moment, the other pair the rest */
    const auto k = static_cast<size_t>(low - raw.begin());
    s.lifted = static_cast<int>(k);
    const bool wheel = k < 2u;
    const double opposite = wheel ? std::fabs(roll_nm) / half_width_m : std::fabs(pitch_nm) / caster_offset_m;
    const double half_rest = 0.5 * (weight_n - opposite);
    const double d_other = wheel ? dp : dr;
    const size_t first_other = wheel ? 2u : 0u;
    s.n[k] = 0.0;
    s.n[k ^ 1u] = opposite;
    s.n[first_other] = std::fmax(0.0, half_rest + d_other);
    s.n[first_other + 1u] = std::fmax(0.0, half_rest - d_other);
    return s;
}

int solve_friction(double h, const Delassus &d, const double s_free[4], const double limit_n[2], double f[4])
{
    const double ax = h * d.d_lat, ay = h * d.d_lon;
    const double tol = 1e-11 * (limit_n[0] + limit_n[1]) + 1e-300;
    int sweep = 1;
    for (; sweep <= kMaxSweeps; ++sweep) {
        double change = 0.0;
        for (unsigned i = 0; i < 2u; ++i) {
            const unsigned a = 2u * i, b = 2u - a; /* this wheel's and the other's first index */
            const double rx = s_free[a] + h * d.d_lat * f[b];
            const double ry = s_free[a + 1u] + h * d.d_cross * f[b + 1u];
            double fx = 0.0, fy = 0.0;
            disc_min(ax, ay, rx, ry, limit_n[i], &fx, &fy);
            change = std::fmax(change, std::fmax(std::fabs(fx - f[a]), std::fabs(fy - f[a + 1u])));
            f[a] = fx;
            f[a + 1u] = fy;
        }
        if (change <= tol) {
            break;
        }
    }
    return std::min(sweep, kMaxSweeps);
}

std::array<double, 2> least_friction_used(const double f[4], const double n[2])
{
    const double fx = f[0] + f[2];
    if (!(n[0] > 0.0) || !(n[1] > 0.0)) { /* the loaded wheel carries all the lateral force */
        return {{n[0] > 0.0 ? use_of(fx, f[1], n[0]) : 0.0, n[1] > 0.0 ? use_of(fx, f[3], n[1]) : 0.0}};
    }
    /* the larger use is least where the two are equal, or at an end of the
     * split (all lateral force on one wheel): the roots of
     * (f_0y^2 + t^2) n_1^2 = (f_1y^2 + (fx - t)^2) n_0^2 in [0, fx] */
    const double n0s = n[0] * n[0], n1s = n[1] * n[1];
    const double qa = n1s - n0s, qb = 2.0 * fx * n0s;
    const double qc = f[1] * f[1] * n1s - (f[3] * f[3] + fx * fx) * n0s;
    double cand[4] = {0.0, fx, 0.0, 0.0};
    int nc = 2;
    if (std::fabs(qa) <= 1e-12 * (n0s + n1s)) {
        if (std::fabs(qb) > 0.0) {
            cand[nc++] = -qc / qb;
        }
    } else if (qb * qb - 4.0 * qa * qc >= 0.0) {
        const double sq = std::sqrt(qb * qb - 4.0 * qa * qc);
        cand[nc++] = (-qb + sq) / (2.0 * qa);
        cand[nc++] = (-qb - sq) / (2.0 * qa);
    }
    std::array<double, 2> best{{use_of(f[0], f[1], n[0]), use_of(f[2], f[3], n[1])}};
    for (int k = 0; k < nc; ++k) {
        const double t = cand[k];
        if (t < std::fmin(0.0, fx) || t > std::fmax(0.0, fx)) {
            continue;
        }
        const std::array<double, 2> u{{use_of(t, f[1], n[0]), use_of(fx - t, f[3], n[1])}};
        if (std::fmax(u[0], u[1]) < std::fmax(best[0], best[1])) {
            best = u;
        }
    }
    return best;
}

} /* namespace wmr::sim::contact */
