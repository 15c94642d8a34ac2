/*
 * The offline planner: path + time law + inverse-dynamics tables + constant
 * time-scalers (4-4..4-7) (+ the time-optimal profile of tools/topp when it is
 * built) -> the samples and header of a plan file (firmware/include/wmr/plan.h).
 * docs/planner.md.
 *
 * Return contract: 0 on success, a negative errno-style code on error with
 * one message in *err naming the field and the value; *out untouched on error.
 */
#ifndef WMR_PLANNER_PLANNER_HPP
#define WMR_PLANNER_PLANNER_HPP

#include <string>
#include <vector>

#include "wmr/params.h"
#include "wmr/plan.h"
#include "wmr/planner/constraints.hpp"
#include "wmr/planner/limits.hpp"
#include "wmr/planner/model.hpp"
#include "wmr/planner/path.hpp"
#include "wmr/topp.hpp"

namespace wmr {
namespace planner {

struct PlanRequest {
    Pose2 start; /* theta in rad */
    Pose2 goal;
    double ramp_s = 0.5;          /* accel and decel time of the nominal law */
    double duration_s = 17.0;     /* nominal duration T */
    unsigned samples = 0;         /* grid points; 0: from dt_sampling_s */
    double dt_sampling_s = 0.001; /* samples = round(T / dt) + 1 when samples == 0 */
    bool time_optimal = true;     /* run tools/topp when built in */
};

/* Both constant scalers of (4-4..4-7) and what limits them. The paper's
 * rule is a torque rule; the robot must also keep its grip and its four
 * contacts, so both etas are at most eta_contact_exact (docs/planner.md). */
struct EtaResult {
    double eta_paper = 0.0;          /* (4-7) applied until the scaled trajectory is feasible (sec. 4.2), capped */
    double eta_paper_one_pass = 0.0; /* (4-7) applied once: sqrt(min tau_lim / tau_nominal), capped */
    unsigned paper_passes = 0;       /* passes of (4-7) until feasible (1: the one pass was) */
    double eta_exact = 0.0;          /* largest eta keeping every limit row at every sample, capped */
    double eta2_torque_paper = 0.0;  /* uncapped eta^2 of the paper's rule (the torque at the nominal speed's
                                        available torque, wmr_motor_torque_range) */
    double eta_torque_exact = 0.0;   /* uncapped exact eta of the drives' rows (current limit, motor line) */
    double eta_contact_exact = 0.0;  /* uncapped exact eta of the contacts' rows (grip, normal force) */
    double eta_cap_speed = 0.0;      /* max_speed / max sdot */
    double eta_cap_accel = 0.0;      /* sqrt(max_accel / max |sddot|) */
    unsigned paper_binding_sample = 0;
    unsigned exact_binding_sample = 0;
    int exact_binding_row = -1; /* the row (constraints.hpp) that binds eta_exact; -1: a cap */
    int paper_binding_row = -1; /* the row that binds eta_paper: a drive's (the rule) or a contact's; -1: a cap */
};

struct PlanSummary {
    double length_m = 0.0;
    double duration_nominal_s = 0.0;
    double cruise_speed_m_s = 0.0;
    double accel_m_s2 = 0.0;
    PathShape shape;
    double max_abs_dkappa_1_m2 = 0.0;
    double max_abs_kappa_1_m = 0.0;
    bool wheel_reverses = false;                    /* some l_a |kappa| >= 1 */
    double peak_torque_nm[WMR_WHEELS] = {0.0, 0.0}; /* max |tau| of the nominal law */
    double peak_torque_signed_nm[WMR_WHEELS] = {0.0, 0.0};
    double min_normal_force_n = 0.0;       /* over samples and contacts (nominal) */
    double min_normal_force_exact_n = 0.0; /* the same, scaled by eta_exact */
    double min_normal_force_paper_n = 0.0; /* the same, scaled by eta_paper */
    double friction_needed_n = 0.0;        /* max over samples and driven wheels of |f_t| / f_z, nominal */
    double friction_needed_paper = 0.0;    /* the same scaled by eta_paper */
    double friction_needed_exact = 0.0;    /* the same scaled by eta_exact */
    EtaResult eta;
    double duration_paper_s = 0.0; /* T / eta_paper */
    double duration_exact_s = 0.0; /* T / eta_exact */
    double peak_paper_nm = 0.0;    /* max |tau| when scaled by eta_paper */
    double peak_exact_nm = 0.0;
    double paper_excess_nm = 0.0;          /* worst excess over the limits with eta_paper (0 inside) */
    double paper_one_pass_excess_nm = 0.0; /* the same with eta_paper_one_pass */
    bool has_optimal = false;
    double duration_optimal_s = 0.0;
    double peak_optimal_nm = 0.0;
    double optimal_violation_nm = 0.0;
    std::string optimal_note; /* why there is no optimal profile, if none */
    unsigned samples = 0;
    double ds_m = 0.0;
    double plan_time_s = 0.0; /* wall time of make_plan */
};

struct Plan {
    wmr_plan_header header{};
    std::vector<wmr_plan_sample> samples;
    std::vector<PathTables> tables; /* per sample: the tables of every unknown (Model::path_tables) */
    std::vector<SampleRows> rows;   /* per sample: every limit as a row (constraints.hpp) */
    PlanSummary summary;
};

/* Nominal torque of a sample: a sddot + b sdot^2 + c sdot + d. */
double sample_torque_nm(const wmr_plan_sample &s, unsigned wheel, double sdot_m_s, double sddot_m_s2);

/* Both scalers over the samples (torque tables and nominal law filled in)
 * and their limit rows. */
EtaResult compute_eta(const std::vector<wmr_plan_sample> &samples, const std::vector<SampleRows> &rows,
                      const wmr_params &params);

/* The worst row value over every row of every sample (> 0: outside, in the
 * row's unit) of the samples scaled by eta; *worst_row receives its row if
 * not null. */
double scaled_row_excess(const std::vector<wmr_plan_sample> &samples, const std::vector<SampleRows> &rows, double eta,
                         int *worst_row);

/* Worst excess over [tau_min, tau_max] of the samples scaled by eta (speed
 * eta sdot, acceleration eta^2 sddot); 0 when every sample is inside. Also
 * the peak |tau| if peak_nm is not null. */
double scaled_excess_nm(const std::vector<wmr_plan_sample> &samples, const wmr_robot &robot, double eta,
                        double *peak_nm);

/* A limit row as the time-optimal profile keeps it: with the controller's
 * reserves (docs/time-optimal.md, "What the profile reserves for the
 * controller"): a drive's row the feedback margin, a row that braking
 * tightens (a < 0) the guard's fall |a| rate_decel_1_s on its sdot term. */
LimitRow controller_reserve(int row, const LimitRow &r, const wmr_params &params);

/* The time-optimal problem of a plan (samples, rows and summary.ds_m
 * filled in): every row with the controller's reserves, the caps of
 * [control], from rest to rest, kBothEnds. */
topp::Problem time_optimal_problem(const Plan &plan, const wmr_params &params);

/* Build the whole plan. Validates the request (finite, T > 2 ramp, ramp > 0,
 * sample count in range, start != goal, coordinates within
 * kMaxPoseCoordinateM). Returns 0, -EINVAL (request), or -ERANGE: a sample
 * where the limits cannot hold even at rest, or a plan absurd for the robot
 * (limits.hpp: sample spacing, nominal cruise speed above the wheel-speed
 * limit, eta below kMinEta; docs/planner.md). *out: the plan on success,
 * empty on error; the storage of its vectors is taken for the new plan, so
 * that planning again into the same Plan reuses their pages. */
int make_plan(const wmr_params &params, const PlanRequest &req, Plan *out, std::string *err);

/* The summary as JSON text (one object). */
std::string summary_json(const Plan &plan, const wmr_params &params, const PlanRequest &req);
/* The summary as human text. */
std::string summary_text(const Plan &plan, const wmr_params &params);

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_PLANNER_HPP */
