/*
 * Time-optimal path parameterisation (TOPP) under the drive-torque limits
 * (offline part). docs/time-optimal.md explains the method.
 *
 * Input: a path sampled on a uniform grid s_k = k * ds_m, k = 0..n-1, and per
 * sample and drive i the path-parameterised inverse dynamics of the plan
 * (firmware/include/wmr/plan.h)
 *
 *     tau_i(s_k, sdot, sddot) = a_i sddot + b_i sdot^2 + c_i sdot + d_i   [N m, motor], sdot >= 0.
 *
 * Output: the time-optimal speed sdot_k at every sample such that, with the
 * constant acceleration u_k = (sdot_{k+1}^2 - sdot_k^2) / (2 ds) on each
 * stage [s_k, s_{k+1}],
 *
 *     tau_min + margin <= tau_i(s_k, sdot_k, u_k) <= tau_max - margin   (k = 0..n-2, both drives)
 *     0 <= sdot_k <= sdot_max,  |u_k| <= sddot_max,
 *     sdot_0 = sdot_start, sdot_{n-1} = sdot_end.
 *
 * This is the discretisation of TOPP-RA (Pham & Pham 2018): constraints are
 * collocated at the start of each stage (Problem::collocation = kStageStart;
 * kBothEnds also imposes them at the end of each stage). The viscous term c sdot makes the
 * constraints nonlinear in x = sdot^2; the solver does not linearise it but
 * computes every controllable set exactly (as a union of intervals, found from
 * the roots of quadratics in sdot), so the result satisfies the true
 * constraints at every sample up to rounding (Result::max_violation_nm).
 * Zero-inertia samples (a_i = 0) are exact too.
 *
 * Further constraints (grip faces, normal forces, torque-speed lines, current
 * limits) come as one-sided rows per sample, a u + b sdot^2 + c sdot + d <= 0
 * (Problem::rows), honoured the same way; Result::binding names the
 * constraint that limits each stage (docs/time-optimal.md, "Rows").
 *
 * Return codes: 0 on success; -EINVAL for malformed input (sizes, non-finite
 * or out-of-range values, a margin that leaves no torque range), -ERANGE for
 * a well-formed problem that has no solution (a sample where the limits cannot
 * hold even at rest, a start or end speed that cannot be kept, a path along
 * which the robot cannot get going). On error *err (if not null) receives one
 * message naming the field, the sample (index and s) and the value, and
 * *result is left untouched.
 */
#ifndef WMR_TOPP_HPP
#define WMR_TOPP_HPP

#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace wmr {
namespace topp {

constexpr std::size_t kDrives = 2; /* WMR_WHEELS: 0 right, 1 left */

/* Where the torque limits of a stage are imposed (docs/time-optimal.md).
 * kStageStart is TOPP-RA's discretisation: (sdot_k, u_k) at sample k only;
 * near rest the viscous term c sdot grows inside the first and last stages,
 * so between samples the torque can exceed the limit by about
 * c sqrt(ds sddot) (0.1 N m at ds = 1 cm on the paper's robot).
 * kBothEnds also imposes (sdot_{k+1}, u_k) at sample k+1: the excess between
 * samples drops to second order in ds; a little slower, and ~3-4x the
 * solve time (bisection on the set boundaries). */
enum class Collocation { kStageStart, kBothEnds };

/* One constraint of a sample: a sddot + b sdot^2 + c sdot + d <= 0, in the
 * row's own unit (N m, N, A, ...). a = 0 makes it a bound on sdot alone. */
struct Row {
    double a, b, c, d;
};

/* Result::binding codes: a row's index (0..rows_per_sample-1) or one of these. */
constexpr int kBindNone = -1;     /* nothing within kBindRelTol: the stage is limited by what follows */
constexpr int kBindSpeedCap = -2; /* sdot_max_m_s */
constexpr int kBindAccelCap = -3; /* sddot_max_m_s2 (either sign) */
constexpr int bind_torque_max(std::size_t drive)
{
    return -4 - 2 * static_cast<int>(drive); /* drive 0: -4, drive 1: -6 */
}
constexpr int bind_torque_min(std::size_t drive)
{
    return -5 - 2 * static_cast<int>(drive); /* drive 0: -5, drive 1: -7 */
}
constexpr double kBindRelTol = 1e-6; /* relative slack below which a constraint binds */

struct Problem {
    double ds_m = 0.0; /* grid spacing, > 0, finite */
    /* per sample k = 0..n-1, per drive; all four vectors have n >= 2 entries,
     * or all four are empty (a rows-only problem: n = rows.size() / rows_per_sample) */
    std::vector<std::array<double, kDrives>> a_nm_s2_m;  /* coefficient of sddot [N m s^2/m] */
    std::vector<std::array<double, kDrives>> b_nm_s2_m2; /* coefficient of sdot^2 [N m s^2/m^2] */
    std::vector<std::array<double, kDrives>> c_nm_s_m;   /* coefficient of sdot [N m s/m] */
    std::vector<std::array<double, kDrives>> d_nm;       /* constant part [N m] */
    double tau_min_nm = 0.0;                             /* drive limits at the motor, tau_min < tau_max */
    double tau_max_nm = 0.0;                             /* (not checked when the drive vectors are empty) */
    double sdot_max_m_s = 0.0;                           /* path speed cap, > 0, finite */
    double sddot_max_m_s2 = 0.0;                         /* path acceleration cap |sddot|, > 0, finite */
    double margin_nm = 0.0;      /* kept free at each torque limit, >= 0, tau_min + margin < tau_max - margin;
                                    not applied to rows (a row carries its own margin in d) */
    double sdot_start_m_s = 0.0; /* speed at s_0, in [0, sdot_max] */
    double sdot_end_m_s = 0.0;   /* speed at s_{n-1}, in [0, sdot_max] */
    Collocation collocation = Collocation::kStageStart;
    /* Extra one-sided constraints, imposed like the torque limits (same
     * collocation). rows[k * rows_per_sample + j] is row j at sample k; every
     * coefficient finite. row_names: rows_per_sample names for messages and
     * binding_name() (e.g. "grip right face 3"), or empty ("row j"). */
    std::size_t rows_per_sample = 0;
    std::vector<Row> rows;
    std::vector<std::string> row_names;
};

struct Result {
    std::vector<double> sdot_m_s;              /* n: time-optimal speed at each sample */
    std::vector<double> sddot_m_s2;            /* n-1: constant acceleration of stage k (s_k -> s_k+1) */
    std::vector<double> t_s;                   /* n: time at which s_k is reached, t_0 = 0 */
    double duration_s = 0.0;                   /* t_{n-1} = sum 2 ds / (sdot_k + sdot_k+1) */
    std::array<double, kDrives> tau_peak_nm{}; /* max |tau_i| over samples 0..n-2 (with u_k) */
    double max_violation_nm = 0.0;             /* worst excess over the limits (margin included) where
                                                 they are imposed (Collocation), >= 0 */
    double max_row_violation = 0.0;            /* worst a u + b y^2 + c y + d > 0 over the rows where they
                                                 are imposed, in the rows' own units, >= 0 */
    std::vector<int> binding;                  /* n-1: per stage, the constraint with the least relative
                                                 slack at (sdot_k, u_k) (and (sdot_k+1, u_k) with
                                                 kBothEnds) if below kBindRelTol, else kBindNone */
    double midstage_violation_nm = 0.0;        /* informative: worst excess at the middle of the stages,
                                                 coefficients interpolated linearly, x linear in s */
    double solve_time_s = 0.0;                 /* wall time of solve() (informative) */
};

/* Solve the problem. O(n rows_per_sample^2) time at worst, O(n
 * rows_per_sample) in practice (rows and pairs that cannot bind are pruned,
 * docs/time-optimal.md), O(n) heap memory (the controllable sets, a bit per
 * constraint and sample, the result vectors). Thread safe: no shared state. */
int solve(const Problem &problem, Result *result, std::string *err);

/* tau_i at sample k for (sdot, sddot). k < n, i < kDrives (not checked). */
double torque_nm(const Problem &problem, std::size_t k, std::size_t drive, double sdot_m_s, double sddot_m_s2);

/* Time of a stage of length ds_m with constant acceleration from speed
 * sdot0 to sdot1: 2 ds / (sdot0 + sdot1); +inf if both are 0. */
double stage_time_s(double ds_m, double sdot0_m_s, double sdot1_m_s);

/* Duration of a speed profile over a uniform grid (sum of stage_time_s). */
double profile_duration_s(double ds_m, const std::vector<double> &sdot_m_s);

/* Worst excess of the torques of a profile (sdot at n samples, stage
 * accelerations from consecutive samples) over [tau_min + margin,
 * tau_max - margin], where problem.collocation imposes them (samples 0..n-2
 * with their stage's u; with kBothEnds also samples 1..n-1 with the previous
 * stage's u). 0 when inside. */
double max_violation_nm(const Problem &problem, const std::vector<double> &sdot_m_s);

/* Value of row j at sample k for (sdot, sddot): <= 0 when it holds. */
double row_value(const Problem &problem, std::size_t k, std::size_t row, double sdot_m_s, double sddot_m_s2);

/* Worst excess of a profile over the rows. */
struct RowExcess {
    double excess = 0.0;   /* max of a u + b y^2 + c y + d over rows and points, >= 0 (rows' units) */
    double relative = 0.0; /* max of that value / (|a u| + |b y^2| + |c y| + |d|), >= 0 */
    std::size_t stage = 0; /* where the relative worst is (stage k, row j, point t in [0, 1]) */
    std::size_t row = 0;
    double t = 0.0;
};

/* Rows' excess where problem.collocation imposes them (as max_violation_nm);
 * with refine >= 2 also at t = j / refine, j = 1..refine-1, inside every
 * stage: coefficients interpolated linearly between s_k and s_k+1, x = sdot^2
 * linear in s, u constant (what the firmware's interpolation drives).
 * O(n rows_per_sample refine), no allocation. */
RowExcess row_excess(const Problem &problem, const std::vector<double> &sdot_m_s, std::size_t refine);

/* Name of a binding code: "none", "speed cap", "accel cap", "drive 0 tau_max",
 * "drive 1 tau_min", the row's name, or "row j". */
std::string binding_name(const Problem &problem, int code);

} // namespace topp
} // namespace wmr

#endif /* WMR_TOPP_HPP */
