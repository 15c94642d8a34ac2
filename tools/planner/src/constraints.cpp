/* The limits of a plan sample as one-sided rows (docs/model.md, "Contacts"). */
#include "wmr/planner/constraints.hpp"

#include "wmr/kinematics.h"

#include <cmath>
#include <limits>
#include <string>

namespace wmr {
namespace planner {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kGripBase = kFirstContactRow;
constexpr int kNormalBase = kGripBase + kGripRows;
const char *const kWheelName[WMR_WHEELS] = {"right", "left"};
const char *const kContactName[kNormalRows] = {"right wheel", "left wheel", "front caster", "rear caster"};
constexpr int kNormalUnknown[kNormalRows] = {kFz0, kFz1, kNormalFront, kNormalRear};

std::size_t idx(int row)
{
    return static_cast<std::size_t>(row);
}

LimitRow table_row(const PathTables &t, int unknown, double scale)
{
    return LimitRow{scale * t(unknown, 0), scale * t(unknown, 1), scale * t(unknown, 2), scale * t(unknown, 3)};
}

LimitRow sum(const LimitRow &p, const LimitRow &q)
{
    return LimitRow{p.a + q.a, p.b + q.b, p.c + q.c, p.d + q.d};
}

/* tau_i <= hi and lo <= tau_i (the current limit), and the motor's line
 * tau_i <= T_s - k omega_i, -T_s - k omega_i <= tau_i with the motor speed
 * omega_i = beta (1 +- l_a kappa) sdot / R (2-7): a term in sdot. */
void torque_rows(const PathTables &t, double kappa, const wmr_robot &r, SampleRows *rows)
{
    const double slope = r.motor_stall_torque_nm / r.motor_no_load_speed_rad_s;
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        const double k_speed = slope * motor_speed_per_sdot(r, i, kappa);
        const LimitRow tau = table_row(t, i, 1.0), neg = table_row(t, i, -1.0);
        (*rows)[idx(2 * i)] = sum(tau, LimitRow{0.0, 0.0, 0.0, -r.tau_max_nm});
        (*rows)[idx(2 * i + 1)] = sum(neg, LimitRow{0.0, 0.0, 0.0, r.tau_min_nm});
        (*rows)[idx(kCurrentRows + 2 * i)] = sum(tau, LimitRow{0.0, 0.0, k_speed, -r.motor_stall_torque_nm});
        (*rows)[idx(kCurrentRows + 2 * i + 1)] = sum(neg, LimitRow{0.0, 0.0, -k_speed, -r.motor_stall_torque_nm});
    }
}

/* Face j of wheel i: n_j . (f_x, f_y) <= mu' cos(pi / M) f_z, the face
 * normals n_j halfway between vertices on the axes. */
void grip_rows(const PathTables &t, const wmr_robot &r, SampleRows *rows)
{
    /* the face normals and cos(pi / M), made once */
    struct Faces {
        double cos_a[kGripFaces], sin_a[kGripFaces], cos_half;
    };
    static const Faces faces = [] {
        Faces f{};
        for (int j = 0; j < kGripFaces; ++j) {
            const double angle = 2.0 * kPi * (j + 0.5) / kGripFaces;
            f.cos_a[j] = std::cos(angle);
            f.sin_a[j] = std::sin(angle);
        }
        f.cos_half = std::cos(kPi / kGripFaces);
        return f;
    }();
    const double mu = wmr_plan_friction(&r);
    const double inscribed = mu * faces.cos_half;
    const int fx[WMR_WHEELS] = {kFx0, kFx1}, fy[WMR_WHEELS] = {kFy0, kFy1}, fz[WMR_WHEELS] = {kFz0, kFz1};
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        for (int j = 0; j < kGripFaces; ++j) {
            const LimitRow row = sum(sum(table_row(t, fx[i], faces.cos_a[j]), table_row(t, fy[i], faces.sin_a[j])),
                                     table_row(t, fz[i], -inscribed));
            (*rows)[idx(kGripBase + i * kGripFaces + j)] = row;
        }
    }
}

} // namespace

double motor_speed_per_sdot(const wmr_robot &robot, int wheel, double kappa_1_m)
{
    const double vel_b[3] = {0.0, 1.0, kappa_1_m};
    double wheel_rad_s[WMR_WHEELS];
    wmr_kin_inverse(&robot, vel_b, wheel_rad_s);
    return robot.gear_ratio * wheel_rad_s[idx(wheel)];
}

std::size_t row_limit_code(int row)
{
    switch (row_limit(row)) {
    case Limit::kCurrent: return WMR_LIMIT_CODE(WMR_LIMIT_CURRENT, idx(row / 2));
    case Limit::kMotorLine: return WMR_LIMIT_CODE(WMR_LIMIT_MOTOR_LINE, idx((row - kCurrentRows) / 2));
    case Limit::kGrip: return WMR_LIMIT_CODE(WMR_LIMIT_GRIP, idx((row - kGripBase) / kGripFaces));
    case Limit::kNormal: return WMR_LIMIT_CODE(WMR_LIMIT_NORMAL, idx(row - kNormalBase));
    }
    return WMR_LIMIT_CODE(WMR_LIMIT_NONE, 0u);
}

const char *limit_name(Limit limit)
{
    switch (limit) {
    case Limit::kCurrent: return "current";
    case Limit::kMotorLine: return "motor line";
    case Limit::kGrip: return "grip";
    case Limit::kNormal: return "normal force";
    }
    return "unknown";
}

const char *row_name(int row)
{
    static const std::array<std::string, kRows> names = [] {
        std::array<std::string, kRows> n;
        for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
            n[idx(2 * i)] = std::string("current max ") + kWheelName[i];
            n[idx(2 * i + 1)] = std::string("current min ") + kWheelName[i];
            n[idx(kCurrentRows + 2 * i)] = std::string("motor line max ") + kWheelName[i];
            n[idx(kCurrentRows + 2 * i + 1)] = std::string("motor line min ") + kWheelName[i];
            for (int j = 0; j < kGripFaces; ++j) {
                n[idx(kGripBase + i * kGripFaces + j)] =
                    std::string("grip ") + kWheelName[i] + " face " + std::to_string(j);
            }
        }
        for (int j = 0; j < kNormalRows; ++j) {
            n[idx(kNormalBase + j)] = std::string("normal ") + kContactName[j];
        }
        return n;
    }();
    return (row >= 0 && row < kRows) ? names[idx(row)].c_str() : "unknown";
}

void sample_rows(const PathTables &tables, double kappa_1_m, const wmr_robot &robot, SampleRows *rows)
{
    torque_rows(tables, kappa_1_m, robot, rows);
    grip_rows(tables, robot, rows);
    for (int j = 0; j < kNormalRows; ++j) {
        /* f_min - f_z <= 0 */
        (*rows)[idx(kNormalBase + j)] =
            sum(table_row(tables, kNormalUnknown[j], -1.0), LimitRow{0.0, 0.0, 0.0, robot.min_normal_force_n});
    }
}

ContactDemand contact_demand(const PathTables &tables, double sdot_m_s, double sddot_m_s2)
{
    const Eigen::Vector4d basis(sddot_m_s2, sdot_m_s * sdot_m_s, sdot_m_s, 1.0);
    const VecX x = tables * basis;
    ContactDemand c;
    const int fx[WMR_WHEELS] = {kFx0, kFx1}, fy[WMR_WHEELS] = {kFy0, kFy1}, fz[WMR_WHEELS] = {kFz0, kFz1};
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        c.friction_needed[i] =
            (x(fz[i]) > 0.0) ? std::hypot(x(fx[i]), x(fy[i])) / x(fz[i]) : std::numeric_limits<double>::infinity();
    }
    c.min_normal_n = std::numeric_limits<double>::infinity();
    for (int j = 0; j < kNormalRows; ++j) {
        c.min_normal_n = std::fmin(c.min_normal_n, x(kNormalUnknown[j]));
    }
    return c;
}

} // namespace planner
} // namespace wmr
