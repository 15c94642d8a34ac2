/* Path and time law (docs/path.md). */
#include "wmr/planner/path.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace wmr {
namespace planner {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr unsigned kTableIntervals = 4096;

double cross2(const Vec2 &a, const Vec2 &b)
{
    return a.x() * b.y() - a.y() * b.x();
}

Vec2 heading_dir(double theta_rad)
{
    return Vec2(-std::sin(theta_rad), std::cos(theta_rad));
}

} // namespace

QuinticPath::QuinticPath(const Pose2 &start, const Pose2 &goal, const PathShape &shape, bool with_arc_table)
    : QuinticPath(start, goal, heading_dir(start.theta_rad), heading_dir(goal.theta_rad), shape)
{
    if (with_arc_table) {
        build_arc_table();
    }
}

QuinticPath::QuinticPath(const Pose2 &start, const Pose2 &goal, const Vec2 &t0, const Vec2 &t1, const PathShape &shape)
    : shape_(shape), start_theta_rad_(start.theta_rad)
{
    const Vec2 p0(start.x_m, start.y_m);
    const Vec2 p1(goal.x_m, goal.y_m);
    chord_m_ = (p1 - p0).norm();
    const Vec2 v0 = shape.l0_m * t0;
    const Vec2 v1 = shape.l1_m * t1;
    const Vec2 a0 = shape.m0_m * t0;
    const Vec2 a1 = shape.m1_m * t1;
    const Vec2 dp = p1 - p0;
    /* quintic Hermite (P, P', P'' at both ends) in monomial form */
    c_[0] = p0;
    c_[1] = v0;
    c_[2] = 0.5 * a0;
    c_[3] = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    c_[4] = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    c_[5] = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
}

void QuinticPath::build_arc_table()
{
    u_table_.resize(kTableIntervals + 1u);
    s_table_.resize(kTableIntervals + 1u);
    u_table_[0] = 0.0;
    s_table_[0] = 0.0;
    for (unsigned j = 1; j <= kTableIntervals; ++j) {
        const double u0 = static_cast<double>(j - 1u) / kTableIntervals;
        const double u1 = static_cast<double>(j) / kTableIntervals;
        u_table_[j] = u1;
        s_table_[j] = s_table_[j - 1u] + gauss_length(u0, u1);
    }
}

Vec2 QuinticPath::p(double u) const
{
    return c_[0] + u * (c_[1] + u * (c_[2] + u * (c_[3] + u * (c_[4] + u * c_[5]))));
}

Vec2 QuinticPath::d1(double u) const
{
    return c_[1] + u * (2.0 * c_[2] + u * (3.0 * c_[3] + u * (4.0 * c_[4] + u * 5.0 * c_[5])));
}

Vec2 QuinticPath::d2(double u) const
{
    return 2.0 * c_[2] + u * (6.0 * c_[3] + u * (12.0 * c_[4] + u * 20.0 * c_[5]));
}

Vec2 QuinticPath::d3(double u) const
{
    return 6.0 * c_[3] + u * (24.0 * c_[4] + u * 60.0 * c_[5]);
}

double QuinticPath::gauss_length(double u0, double u1) const
{
    /* 5-point Gauss-Legendre of |P'(u)| */
    static const double x[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640, 0.9061798459386640};
    static const double w[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665, 0.2369268850561891,
                                0.2369268850561891};
    const double h = 0.5 * (u1 - u0);
    const double m = 0.5 * (u1 + u0);
    double sum = 0.0;
    for (int i = 0; i < 5; ++i) {
        sum += w[i] * d1(m + h * x[i]).norm();
    }
    return h * sum;
}

double QuinticPath::arc_length_m(double u) const
{
    u = std::clamp(u, 0.0, 1.0);
    const double f = u * kTableIntervals;
    unsigned j = static_cast<unsigned>(f);
    if (j >= kTableIntervals) {
        return s_table_.back();
    }
    return s_table_[j] + gauss_length(u_table_[j], u);
}

double QuinticPath::u_at(double s_m) const
{
    if (s_m <= 0.0) {
        return 0.0;
    }
    if (s_m >= s_table_.back()) {
        return 1.0;
    }
    const auto it = std::upper_bound(s_table_.begin(), s_table_.end(), s_m);
    const std::size_t j = static_cast<std::size_t>(it - s_table_.begin()) - 1u;
    const double ua = u_table_[j];
    const double ub = u_table_[j + 1u];
    double u = ua + (ub - ua) * (s_m - s_table_[j]) / (s_table_[j + 1u] - s_table_[j]);
    for (int it_n = 0; it_n < 8; ++it_n) {
        const double f = s_table_[j] + gauss_length(ua, u) - s_m;
        const double step = f / d1(u).norm();
        u = std::clamp(u - step, ua, ub);
        if (std::fabs(step) < 1e-15) {
            break;
        }
    }
    return u;
}

void QuinticPath::curvature_at(double u, const Vec2 &q1, double sp, double sp5, double *kappa_1_m,
                               double *dkappa_ds_1_m2) const
{
    const Vec2 q2 = d2(u);
    const Vec2 q3 = d3(u);
    const double cr = cross2(q1, q2);
    *kappa_1_m = cr / (sp * sp * sp);
    const double dkappa_du = cross2(q1, q3) / (sp * sp * sp) - 3.0 * cr * q1.dot(q2) / sp5;
    *dkappa_ds_1_m2 = dkappa_du / sp;
}

PathSample QuinticPath::sample_at_u(double u) const
{
    PathSample ps;
    const Vec2 q = p(u);
    const Vec2 q1 = d1(u);
    const double sp = q1.norm(); /* ds/du */
    const Vec2 t = q1 / sp;
    double kappa = 0.0;
    curvature_at(u, q1, sp, std::pow(sp, 5.0), &kappa, &ps.dkappa_ds_1_m2);
    ps.x_m = q.x();
    ps.y_m = q.y();
    ps.theta_rad = std::atan2(-t.x(), t.y());
    ps.dx_ds = t.x();
    ps.dy_ds = t.y();
    ps.kappa_1_m = kappa;
    const Vec2 n(-t.y(), t.x()); /* dt/dtheta */
    ps.d2x_ds2_1_m = kappa * n.x();
    ps.d2y_ds2_1_m = kappa * n.y();
    return ps;
}

std::vector<PathSample> QuinticPath::resample(unsigned n) const
{
    std::vector<PathSample> out(n);
    const double len = length_m();
    const double ds = len / static_cast<double>(n - 1u);
    double prev_theta = start_theta_rad_;
    for (unsigned k = 0; k < n; ++k) {
        const double s = (k + 1u == n) ? len : static_cast<double>(k) * ds;
        PathSample ps = sample_at_u(u_at(s));
        ps.s_m = static_cast<double>(k) * ds;
        /* unwrap */
        double th = ps.theta_rad;
        th += 2.0 * kPi * std::round((prev_theta - th) / (2.0 * kPi));
        ps.theta_rad = th;
        prev_theta = th;
        out[k] = ps;
    }
    return out;
}

double QuinticPath::max_abs_curvature_1_m(unsigned points) const
{
    double m = 0.0;
    for (unsigned j = 0; j <= points; ++j) {
        const double u = static_cast<double>(j) / points;
        const Vec2 q1 = d1(u);
        const double sp = q1.norm();
        m = std::fmax(m, std::fabs(cross2(q1, d2(u))) / (sp * sp * sp));
    }
    return m;
}

double QuinticPath::max_abs_dkappa_1_m2(unsigned points) const
{
    double m = 0.0;
    for (unsigned j = 0; j <= points; ++j) {
        m = std::fmax(m, std::fabs(sample_at_u(static_cast<double>(j) / points).dkappa_ds_1_m2));
    }
    return m;
}

double QuinticPath::shape_cost(unsigned points, double w_m) const
{
    double km = 0.0, dkm = 0.0;
    Vec2 prev_t = d1(0.0).normalized();
    for (unsigned j = 0; j <= points; ++j) {
        const double u = static_cast<double>(j) / points;
        const Vec2 q1 = d1(u);
        const double sp = q1.norm();
        /* no cusp: |P'| stays away from 0 and the tangent never flips
         * between neighbouring points (cos 30 deg) */
        if (sp < 0.05 * chord_m_ || (q1 / sp).dot(prev_t) < 0.866) {
            return 1e9;
        }
        prev_t = q1 / sp;
        /* the curvature alone (no pose, no atan2): the same numbers as sample_at_u */
        double kappa = 0.0, dkappa = 0.0;
        curvature_at(u, q1, sp, sp * sp * sp * sp * sp, &kappa, &dkappa);
        /* as std::fmax (a NaN is ignored), without the library call */
        km = (std::fabs(kappa) > km) ? std::fabs(kappa) : km;
        dkm = (std::fabs(dkappa) > dkm) ? std::fabs(dkappa) : dkm;
    }
    return km + w_m * dkm;
}

namespace {

using P4 = Eigen::Vector4d;

/* Nelder-Mead on 4 parameters from x0 with initial steps step; at most
 * max_iter iterations. Returns the best vertex, its cost in *f_best. */
template <typename F> P4 nelder_mead(const F &cost, const P4 &x0, const P4 &step, int max_iter, double *f_best)
{
    std::array<P4, 5> x;
    std::array<double, 5> f;
    x[0] = x0;
    for (std::size_t j = 1; j < 5; ++j) {
        x[j] = x0;
        x[j](static_cast<Eigen::Index>(j) - 1) += step(static_cast<Eigen::Index>(j) - 1);
    }
    for (std::size_t j = 0; j < 5; ++j) {
        f[j] = cost(x[j]);
    }
    for (int it = 0; it < max_iter; ++it) {
        std::array<std::size_t, 5> idx = {0, 1, 2, 3, 4};
        std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return f[a] < f[b]; });
        std::array<P4, 5> xs;
        std::array<double, 5> fs;
        for (std::size_t j = 0; j < 5; ++j) {
            xs[j] = x[idx[j]];
            fs[j] = f[idx[j]];
        }
        x = xs;
        f = fs;
        if (f[4] - f[0] < 1e-9 * (1.0 + std::fabs(f[0]))) {
            break;
        }
        const P4 centroid = (x[0] + x[1] + x[2] + x[3]) / 4.0;
        const P4 xr = centroid + (centroid - x[4]);
        const double fr = cost(xr);
        if (fr < f[0]) {
            const P4 xe = centroid + 2.0 * (centroid - x[4]);
            const double fe = cost(xe);
            if (fe < fr) {
                x[4] = xe;
                f[4] = fe;
            } else {
                x[4] = xr;
                f[4] = fr;
            }
        } else if (fr < f[3]) {
            x[4] = xr;
            f[4] = fr;
        } else {
            const P4 xc = centroid + 0.5 * (x[4] - centroid);
            const double fc = cost(xc);
            if (fc < f[4]) {
                x[4] = xc;
                f[4] = fc;
            } else {
                for (std::size_t j = 1; j < 5; ++j) {
                    x[j] = x[0] + 0.5 * (x[j] - x[0]);
                    f[j] = cost(x[j]);
                }
            }
        }
    }
    std::size_t b = 0;
    for (std::size_t j = 1; j < 5; ++j) {
        if (f[j] < f[b]) {
            b = j;
        }
    }
    *f_best = f[b];
    return x[b];
}

} // namespace

PathShape QuinticPath::best_shape(const Pose2 &start, const Pose2 &goal)
{
    const double chord = std::hypot(goal.x_m - start.x_m, goal.y_m - start.y_m);
    const double w = 0.007 * chord;
    const Vec2 t0 = heading_dir(start.theta_rad), t1 = heading_dir(goal.theta_rad); /* once, not per candidate */
    const auto cost_at = [&](unsigned points) {
        return [&, points](const P4 &q) {
            if (!(q(0) > 0.0) || !(q(1) > 0.0)) {
                return 1e9;
            }
            return QuinticPath(start, goal, t0, t1, PathShape{q(0), q(1), q(2), q(3)}).shape_cost(points, w);
        };
    };
    /* starting points in units of the chord; a coarse search (120 points per
     * curve) from each, then a polish of the best on 400 points */
    static const double starts[][4] = {{1.0, 1.0, 0.0, 0.0},    {1.2, 1.2, 1.4, -1.4},  {1.2, 1.2, -1.4, 1.4},
                                       {1.4, 0.1, -9.0, -14.0}, {0.7, 0.4, -3.0, -7.0}, {1.0, 0.3, 0.0, -4.0},
                                       {0.3, 1.0, 4.0, 0.0}};
    const P4 step = chord * P4(0.2, 0.2, 1.0, 1.0);
    const auto coarse = cost_at(120);
    P4 best_q = chord * P4(1.0, 1.0, 0.0, 0.0);
    double best_c = coarse(best_q);
    for (const auto &st : starts) {
        double f = 0.0;
        const P4 q = nelder_mead(coarse, chord * P4(st[0], st[1], st[2], st[3]), step, 600, &f);
        if (f < best_c) {
            best_c = f;
            best_q = q;
        }
    }
    double f = 0.0;
    best_q = nelder_mead(cost_at(400), best_q, 0.05 * step, 400, &f);
    return PathShape{best_q(0), best_q(1), best_q(2), best_q(3)};
}

TrapezoidProfile::TrapezoidProfile(double length_m, double duration_s, double ramp_s)
    : L_(length_m), T_(duration_s), tr_(ramp_s)
{
    v_c_ = L_ / (T_ - tr_); /* area of the trapezoid: v_c (T - t_r) = L */
    a_ = v_c_ / tr_;
    s_r_ = 0.5 * a_ * tr_ * tr_;
}

double TrapezoidProfile::t_at(double s_m) const
{
    if (s_m <= s_r_) {
        return std::sqrt(2.0 * std::fmax(s_m, 0.0) / a_);
    }
    if (s_m < L_ - s_r_) {
        return tr_ + (s_m - s_r_) / v_c_;
    }
    const double rest = std::fmax(L_ - s_m, 0.0);
    return T_ - std::sqrt(2.0 * rest / a_);
}

double TrapezoidProfile::sdot_at(double s_m) const
{
    if (s_m <= s_r_) {
        return std::sqrt(2.0 * a_ * std::fmax(s_m, 0.0));
    }
    if (s_m < L_ - s_r_) {
        return v_c_;
    }
    return std::sqrt(2.0 * a_ * std::fmax(L_ - s_m, 0.0));
}

double TrapezoidProfile::sddot_at(double s_m) const
{
    if (s_m <= s_r_) {
        return a_;
    }
    if (s_m < L_ - s_r_) {
        return 0.0;
    }
    return -a_;
}

} // namespace planner
} // namespace wmr
