/*
 * What the robot can drive, as limits along a path (docs/model.md,
 * "Contacts" and "Motor torque-speed envelope"): every limit of a plan sample
 * is a one-sided row
 *
 *     g = a sddot + b sdot^2 + c sdot + d <= 0          (sdot >= 0)
 *
 * built from the inverse-dynamics tables of every unknown (Model::path_tables):
 * the drive's current limit and the motor's torque-speed line on each drive,
 * the grip of each driven wheel (a polygon inside the friction circle,
 * longitudinal and lateral together) and the least normal force at each of
 * the four contacts. A scaled or time-optimal speed profile that keeps every
 * row <= 0 asks no more of the drives and the floor than they give.
 *
 * Thread safe, no I/O; no allocation but row_name()'s table, made once.
 * O(kRows) per sample.
 */
#ifndef WMR_PLANNER_CONSTRAINTS_HPP
#define WMR_PLANNER_CONSTRAINTS_HPP

#include <array>
#include <cstddef>

#include "wmr/params.h"
#include "wmr/plan.h"
#include "wmr/planner/model.hpp"

namespace wmr {
namespace planner {

/* Faces of the grip polygon of each driven wheel: a regular polygon
 * inscribed in the friction circle of radius mu' f_z, vertices on the
 * longitudinal and lateral axes (pure traction and pure cornering get the
 * whole circle; between the axes at most 1 - cos(pi / 16) = 1.9 % is lost). */
constexpr int kGripFaces = 16;

/* The kinds of limit, in the order of the rows. */
enum class Limit : int { kCurrent = 0, kMotorLine = 1, kGrip = 2, kNormal = 3 };

/* Row layout: the current limit, max and min, of the right drive (rows 0,
 * 1) and the left (2, 3); the motor line likewise (4..7); the grip faces of
 * the right wheel (8..23) and the left (24..39); the normal forces of the
 * right and left driven wheel, the front and the rear caster (40..43). */
constexpr int kCurrentRows = 2 * static_cast<int>(WMR_WHEELS);
constexpr int kMotorLineRows = 2 * static_cast<int>(WMR_WHEELS);
constexpr int kGripRows = kGripFaces * static_cast<int>(WMR_WHEELS);
constexpr int kNormalRows = 4;
constexpr int kRows = kCurrentRows + kMotorLineRows + kGripRows + kNormalRows;
/* The drives' rows come first; from this row on, the contacts' (grip, normal force). */
constexpr int kFirstContactRow = kCurrentRows + kMotorLineRows;

struct LimitRow {
    double a = 0.0; /* coefficient of sddot */
    double b = 0.0; /* of sdot^2 */
    double c = 0.0; /* of sdot */
    double d = 0.0; /* constant */
    double value(double sdot_m_s, double sddot_m_s2) const
    {
        return a * sddot_m_s2 + (b * sdot_m_s + c) * sdot_m_s + d;
    }
};

using SampleRows = std::array<LimitRow, kRows>;

/* The kind of row r (0 <= r < kRows); inline: the planner asks it per row and sample. */
inline Limit row_limit(int row)
{
    if (row < kCurrentRows) {
        return Limit::kCurrent;
    }
    if (row < kFirstContactRow) {
        return Limit::kMotorLine;
    }
    return (row < kFirstContactRow + kGripRows) ? Limit::kGrip : Limit::kNormal;
}
inline bool contact_row(int row)
{
    return row >= kFirstContactRow;
}

/* The motor speed of drive `wheel` per unit path speed at curvature kappa
 * [rad/m]: the gear times the wheel speed of (2-7) at v = 1, w = kappa. */
double motor_speed_per_sdot(const wmr_robot &robot, int wheel, double kappa_1_m);

/* A short name of row r for messages and reports: "current max right",
 * "motor line min left", "grip right face 3", "normal front caster". */
const char *row_name(int row);
/* The kind's name: "current", "motor line", "grip", "normal force". */
const char *limit_name(Limit limit);

/* The plan's code of row r: WMR_LIMIT_CODE(kind, where) of plan.h. */
std::size_t row_limit_code(int row);

/* Every row of one sample from the tables of every unknown at curvature
 * kappa (the motor speeds (2-7) depend on it). */
void sample_rows(const PathTables &tables, double kappa_1_m, const wmr_robot &robot, SampleRows *rows);

/* What a motion asks of the floor at one sample, from the same tables:
 * the friction each driven wheel needs, |f_t| / f_z (the circle, not the
 * polygon; +inf when its normal force is not positive), and the least
 * normal force of the four contacts [N]. */
struct ContactDemand {
    double friction_needed[WMR_WHEELS] = {0.0, 0.0};
    double min_normal_n = 0.0;
};
ContactDemand contact_demand(const PathTables &tables, double sdot_m_s, double sddot_m_s2);

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_CONSTRAINTS_HPP */
