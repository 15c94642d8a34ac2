/*
 * The bounds beyond which a plan is absurd for the configured robot and
 * wmr-plan refuses it (docs/planner.md, "Plans absurd for the robot"). No
 * Eigen: the command-line parser (cli.hpp) checks the pose bound too.
 */
#ifndef WMR_PLANNER_LIMITS_HPP
#define WMR_PLANNER_LIMITS_HPP

namespace wmr {
namespace planner {

/* |x|, |y| of the start and goal poses [m]: a 2 km square floor. */
constexpr double kMaxPoseCoordinateM = 1000.0;

/* The sample spacing ds may be at most the distance the robot covers in
 * this many control cycles at the firmware's wheel-speed limit
 * (wmr_step_config_defaults: max_wheel_speed_rad_s x wheel_radius_m): 0.18 m
 * for config/default.ini at 1 kHz. */
constexpr double kMaxSampleSpacingCycles = 20.0;

/* The smallest eta (paper rule and exact) accepted: below it the scaled run
 * would take more than 1 / kMinEta = 20 times the nominal duration, i.e. the
 * nominal law asks for torques about 400 times the limits. */
constexpr double kMinEta = 0.05;

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_LIMITS_HPP */
