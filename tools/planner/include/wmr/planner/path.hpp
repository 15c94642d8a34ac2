/*
 * Path and nominal time law of a plan (docs/path.md).
 *
 * Path: a quintic Hermite curve P(u), u in [0, 1], in F from the start pose
 * to the goal pose. At each end the first derivative is l t and the second
 * m t, along the heading's direction of travel t = (-sin th, cos th): the
 * curvature (P' x P'' / |P'|^3) is 0 at both ends, continuous, with a finite
 * derivative in between. The four shape numbers (l0, l1, m0, m1) are chosen
 * to minimise  max |kappa| + w max |dkappa/ds|  (w = 0.007 x chord length)
 * by Nelder-Mead from fixed starting points (deterministic). The curve is
 * resampled on a uniform grid of its arc length s.
 *
 * Time law: constant-acceleration ramps of a given time at both ends and a
 * cruise between (the trapezoidal velocity of Fig. 5's description).
 *
 * No I/O. Path construction O(grid), sampling O(n); heap: the sample vectors.
 */
#ifndef WMR_PLANNER_PATH_HPP
#define WMR_PLANNER_PATH_HPP

#include <string>
#include <vector>

#include <Eigen/Dense>

namespace wmr {
namespace planner {

using Vec2 = Eigen::Vector2d;

struct Pose2 {
    double x_m = 0.0;
    double y_m = 0.0;
    double theta_rad = 0.0; /* heading, direction of travel (-sin th, cos th) */
};

/* One sample of the path at arc length s. */
struct PathSample {
    double s_m = 0.0;
    double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;
    double dx_ds = 0.0, dy_ds = 0.0;
    double kappa_1_m = 0.0; /* dtheta/ds */
    double d2x_ds2_1_m = 0.0, d2y_ds2_1_m = 0.0;
    double dkappa_ds_1_m2 = 0.0;
};

/* End derivatives of the quintic: P'(0) = l0 t0, P'(1) = l1 t1 [m],
 * P''(0) = m0 t0, P''(1) = m1 t1 [m]. */
struct PathShape {
    double l0_m = 1.0, l1_m = 1.0, m0_m = 0.0, m1_m = 0.0;
};

class QuinticPath {
public:
    /* shape.l0_m, shape.l1_m > 0. with_arc_table = false skips the arc-length
     * table (only the curve and its derivatives are usable: the shape search). */
    QuinticPath(const Pose2 &start, const Pose2 &goal, const PathShape &shape, bool with_arc_table = true);

    /* The shape minimising max |kappa| + w max |dkappa/ds| (see above),
     * evaluated on 400 points per candidate. Deterministic. */
    static PathShape best_shape(const Pose2 &start, const Pose2 &goal);
    /* The cost best_shape minimises (+1e9 for a curve whose |P'| comes
     * within 5 % of the chord of zero). */
    double shape_cost(unsigned points, double w_m) const;

    Vec2 p(double u) const;
    Vec2 d1(double u) const;
    Vec2 d2(double u) const;
    Vec2 d3(double u) const;
    const PathShape &shape() const { return shape_; }

    /* Arc length from u = 0 to u (Gauss-Legendre on the fine table). */
    double arc_length_m(double u) const;
    double length_m() const { return s_table_.back(); }
    /* The u at arc length s (Newton on the table), s in [0, length]. */
    double u_at(double s_m) const;

    /* Pose and derivatives at parameter u. theta is in (-pi, pi]; callers
     * unwrap. */
    PathSample sample_at_u(double u) const;

    /* n >= 2 samples at s_k = k * length / (n - 1), theta unwrapped from the
     * start heading. */
    std::vector<PathSample> resample(unsigned n) const;

    /* Peak |curvature| and |dkappa/ds| over a grid of u. */
    double max_abs_curvature_1_m(unsigned points = 2000) const;
    double max_abs_dkappa_1_m2(unsigned points = 2000) const;

private:
    /* The curve alone (no arc-length table), from the end tangents t0, t1. */
    QuinticPath(const Pose2 &start, const Pose2 &goal, const Vec2 &t0, const Vec2 &t1, const PathShape &shape);
    void build_arc_table();
    double gauss_length(double u0, double u1) const;
    /* kappa and dkappa/ds at u from q1 = P'(u), sp = |q1|, sp5 = sp^5. */
    void curvature_at(double u, const Vec2 &q1, double sp, double sp5, double *kappa_1_m, double *dkappa_ds_1_m2) const;

    Vec2 c_[6];
    PathShape shape_;
    double chord_m_;
    double start_theta_rad_;
    std::vector<double> u_table_, s_table_;
};

/* Trapezoidal time law over a path of length L: ramp time t_r, duration T > 2 t_r. */
class TrapezoidProfile {
public:
    TrapezoidProfile(double length_m, double duration_s, double ramp_s);
    double cruise_speed_m_s() const { return v_c_; }
    double accel_m_s2() const { return a_; }
    double duration_s() const { return T_; }
    /* At arc length s in [0, L]: time, speed, acceleration. */
    double t_at(double s_m) const;
    double sdot_at(double s_m) const;
    double sddot_at(double s_m) const;

private:
    double L_, T_, tr_, v_c_, a_, s_r_;
};

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_PATH_HPP */
