/*
 * The plant: the four-wheeled, two-d.o.f. robot of Table 1 of Kim & Moon
 * (2003) as a rigid multibody system, for software-in-the-loop tests and the
 * simulated CiA 402 drives (sim/cia402).
 *
 * Written independently of the firmware's model code: it shares *parameters*
 * (wmr_params, firmware/include/wmr/params.h) and nothing else. It never
 * includes kinematics.h, step.h or the planner, so that a SIL run checks the
 * controller against equations it was not derived from. docs/sim.md derives
 * the equations of motion and states every modelling choice.
 *
 * Conventions (docs/architecture.md): F fixed, B body with y forward, x to the
 * right, z up; heading theta counter-clockwise, direction of travel in F is
 * (-sin theta, cos theta). Wheel index 0 = right driven wheel (x = +l_a), 1 =
 * left. Torques are motor-shaft torques in the wheel's forward sense (positive
 * drives the robot forward); a drive's motor_sign is the drive's business, not
 * the plant's. Caster index 0 = front (y = +l_c), 1 = rear (y = -l_c).
 *
 * Threading: a Plant is a plain value; no globals, no locks. advance() does no
 * heap allocation. Deterministic: the same parameters, options and calls give
 * the same outputs bit for bit (own PRNG, no std::*_distribution).
 */
#ifndef WMR_SIM_PLANT_HPP
#define WMR_SIM_PLANT_HPP

#include <array>
#include <cstdint>
#include <string>

#include "wmr/contact.hpp"
#include "wmr/params.h"

namespace wmr::sim {

/* Pose of the body frame B in F. */
struct Pose {
    double x_m = 0.0;
    double y_m = 0.0;
    double theta_rad = 0.0; /* continuous (not wrapped): turns accumulate */
};

/* How the driven wheels meet the floor (docs/sim.md, "Slip"). */
enum class Contact {
    kRolling,  /* they never slip: the no-slip reduced equations, RK4 */
    kSlipping, /* Coulomb friction circle at each driven wheel, lift-off and tip-over;
                  semi-implicit time stepping with the contact forces solved each substep */
};

struct PlantOptions {
    uint64_t seed = 1; /* seeds sensor noise and random uncertainty signs */
    int substeps = 4;  /* integration steps per advance() call, >= 1 */
    Contact contact = Contact::kRolling;
    double floor_friction = -1.0;      /* kSlipping: the floor's Coulomb coefficient at the driven
                                     wheels, >= 0; < 0 takes params.robot.friction_coeff */
    double encoder_noise_counts = 0.0; /* std of Gaussian count jitter added to each reading,
                                           rounded, not accumulated; >= 0 */
    double velocity_noise_rad_s = 0.0; /* std of Gaussian noise on the measured wheel speed; >= 0 */
    /* Modelling uncertainty: the plant's masses, inertias and friction
     * coefficients differ from the configuration by this percent, in (-50, 100).
     * With random_uncertainty_signs each quantity gets +-|percent| with a sign
     * drawn from the seed; otherwise all are scaled by (1 + percent / 100). */
    double uncertainty_percent = 0.0;
    bool random_uncertainty_signs = false;
    bool friction = true;                  /* false: viscous, Coulomb and rolling friction all off */
    double coulomb_smoothing_rad_s = 0.05; /* motor speed at which the smoothed Coulomb torque
                                              reaches 71 % (x / sqrt(x^2 + eps^2)), > 0 */
    double rolling_smoothing_m_s = 1e-3;   /* the same for the rolling resistance, contact speed, > 0 */
    Pose initial_pose{};
    double initial_speed_m_s = 0.0;                       /* body forward speed v_y at t = 0 */
    double initial_yaw_rate_rad_s = 0.0;                  /* w_z at t = 0 */
    std::array<double, 2> initial_swivel_rad{{0.0, 0.0}}; /* caster rolling direction minus theta */
};

class Plant {
public:
    /* Checks params (wmr_config_validate) and options; throws
     * std::invalid_argument naming the field and the value on bad input. */
    explicit Plant(const wmr_params &params, const PlantOptions &options = PlantOptions{});

    /* The same checks without throwing: 0, or -EINVAL with a message in *err. */
    static int validate(const wmr_params &params, const PlantOptions &options, std::string *err);

    /* Motor torque demand of each drive [N m, motor shaft], held until the next
     * call. The drive clamps it, at every integration step, to its torque-speed
     * envelope at the motor's speed then (wmr_motor_torque_range(): the current
     * limit [tau_min_nm, tau_max_nm] and the motor line); a non-finite demand is
     * taken as 0 (a drive rejects it). A demand outside the envelope at the
     * time of the call is counted as clamped. */
    void apply_torque(const double tau_motor_nm[2]);

    /* Integrate dt_s (> 0, finite; otherwise nothing happens) with
     * options.substeps steps, then sample the sensors. No allocation. After a
     * tip-over (kSlipping) the robot lies still: nothing moves any more. */
    void advance(double dt_s);

    /* ---- sensors (sampled at the end of the last advance()) ---- */
    /* Motor encoder position [counts], drive.encoder_counts_per_rev per motor
     * revolution (motor angle = gear_ratio x wheel angle), quantised by floor,
     * plus jitter, wrapping as an int32 (two's complement). i in {0, 1}. */
    int32_t encoder_counts(unsigned i) const;
    /* Measured wheel speed [rad/s, wheel] with noise. */
    double wheel_velocity_rad_s(unsigned i) const;
    /* The same at the motor in encoder counts per second, rounded (0x606C). */
    int32_t motor_velocity_counts_s(unsigned i) const;

    /* ---- truth ---- */
    double time_s() const { return t_s_; }
    Pose pose() const;
    double speed_m_s() const;                              /* body forward speed v_y (B) */
    double lateral_speed_m_s() const { return vlat_m_s_; } /* v_x (B): 0 unless the wheels slip sideways */
    double yaw_rate_rad_s() const;                         /* w_z */
    double wheel_angle_rad(unsigned i) const;              /* true wheel angle since start */
    double wheel_speed_true_rad_s(unsigned i) const;       /* true wheel speed */
    double caster_swivel_rad(unsigned k) const;            /* rolling direction minus theta, wrapped to (-pi, pi] */
    double kinetic_energy_j() const;
    /* Normal forces of the last evaluation [N]: 0 right, 1 left, 2 front caster, 3 rear caster. */
    std::array<double, 4> normal_forces_n() const { return normal_n_; }
    /* The smallest of them as the four-contact split gives it, before any
     * contact lifts [N]: negative means one does (kSlipping then carries the
     * robot on three; kRolling only reports it). */
    double min_normal_force_raw_n() const { return min_normal_raw_n_; }

    /* ---- contact truth (kSlipping; zero under kRolling) ---- */
    /* Friction force of the floor on driven wheel i, in B (x right, y forward) [N]. */
    double friction_force_n(unsigned i, unsigned axis) const { return fric_n_[2u * (i & 1u) + (axis & 1u)]; }
    /* Slip speed of wheel i's contact point on the floor at the last step [m/s]. */
    double slip_speed_m_s(unsigned i) const { return slip_m_s_[i & 1u]; }
    /* Friction the motion asks of wheel i, |f| / N [-]: with both wheels
     * gripping, the lateral force split that asks least of either (docs/sim.md). */
    double friction_used(unsigned i) const { return used_[i & 1u]; }
    bool tipped() const { return tipped_; }
    /* What happened at the contacts since the start. */
    struct ContactStats {
        double floor_friction = 0.0;
        std::array<double, 2> peak_slip_m_s{};      /* max slip speed per driven wheel */
        std::array<double, 2> slip_distance_m{};    /* integral of the slip speed */
        std::array<double, 2> peak_friction_used{}; /* max friction_used() */
        double slip_dissipated_j = 0.0;             /* work of friction against slip */
        std::array<uint32_t, 4> lift_events{};      /* times each contact lost its load */
        double min_normal_force_n = 0.0;            /* least min_normal_force_raw_n() */
        double tip_time_s = -1.0;                   /* < 0: never tipped */
        double drive_work_j = 0.0;                  /* work of the drive torques on the wheels */
        double dissipated_j = 0.0;                  /* all friction's work against motion, slip included */
    };
    const ContactStats &contact_stats() const { return stats_; }
    /* Torque the drives actually apply after the clamp [N m, motor]. */
    double applied_torque_nm(unsigned i) const;
    bool clamped(unsigned i) const;                       /* the last demand of drive i was clamped */
    uint64_t clamp_count() const { return clamp_count_; } /* demands clamped since start, per drive summed */
    /* The robot the plant really is (after the modelling uncertainty). */
    const wmr_robot &true_robot() const { return robot_; }

private:
    static constexpr int kStates = 11; /* x, y, theta, phi0, phi1, v, w, u_front (2), u_rear (2) */
    using State = std::array<double, kStates>;
    /* State indices; the casters' rolling directions are kept as unit vectors u_k = (-sin alpha_k,
     * cos alpha_k) (no trigonometry per evaluation; renormalised after each step) */
    static constexpr size_t X = 0, Y = 1, TH = 2, PHI0 = 3, PHI1 = 4, V = 5, W = 6, UF = 7, UR = 9;

    /* smooth sign: x / sqrt(x^2 + eps^2), 0.71 at |x| = eps, algebraic (cheaper than tanh) */
    static double smooth_sign(double x, double eps);
    /* Friction on wheel i's spin at spin rate spin_rad_s [N m, wheel]: the
     * drive's Coulomb torque at the motor and the rolling resistance, smoothed. */
    double wheel_friction_nm(unsigned i, double spin_rad_s) const;
    /* Rolling resistance of caster k along its rolling direction at rolling speed rolling_m_s [N]. */
    double caster_resistance_n(unsigned k, double rolling_m_s) const;
    void renormalise_casters();

    void derivative(const State &s, State *ds);
    double drive_torque_nm(unsigned i, double wheel_rad_s) const;
    void advance_rolling(double h);
    /* kSlipping (sim/src/slip.cpp) */
    struct Ext {
        double fb[2] = {0.0, 0.0};                                /* on the body, in B [N] */
        double mz = 0.0;                                          /* yaw moment [N m] */
        double tw_drive[2] = {0.0, 0.0}, tw_fric[2] = {0.0, 0.0}; /* on each wheel's spin [N m] */
    };
    static constexpr double kGripSlip_m_s = 1e-6; /* slower than this a wheel grips (solver's tolerance) */
    void slip_step(double h, double t_s);
    void slip_external(Ext *e) const;
    void slip_support(double t_s);
    void slip_casters(double h);
    void slip_record(double h, const double s_after[4]);
    void sample_sensors();
    double gauss();
    uint64_t next_u64();

    wmr_robot robot_{}; /* true plant */
    wmr_drive drive_{};
    PlantOptions opt_{};
    double mass_kg_ = 0.0;            /* total translating mass */
    double yaw_kgm2_ = 0.0;           /* total yaw inertia about B's z axis */
    double mh_kgm_ = 0.0;             /* sum of mass x height (lateral load transfer) */
    double mr_inv_[4] = {0, 0, 0, 0}; /* (S^T M S)^-1, row-major */
    State x_{};
    double t_s_ = 0.0;
    double tau_nm_[2] = {0.0, 0.0};
    bool clamped_[2] = {false, false};
    uint64_t clamp_count_ = 0;
    std::array<double, 4> normal_n_{};
    double min_normal_raw_n_ = 0.0;
    /* kSlipping state beyond x_ (whose V is then B's forward speed) */
    double vlat_m_s_ = 0.0;             /* B's lateral speed */
    double phid_rad_s_[2] = {0.0, 0.0}; /* wheel spin rates */
    double mu_ = 0.0;                   /* the floor's coefficient */
    contact::Delassus delassus_{};
    std::array<double, 4> fric_n_{}; /* F_0x, F_0y, F_1x, F_1y in B: warm start and truth */
    double accel_b_[2] = {0.0, 0.0}; /* B's acceleration of the last step (x, y in B) */
    double spin_accel_sum_ = 0.0;    /* sum of the wheels' spin accelerations, last step */
    double slip_m_s_[2] = {0.0, 0.0};
    double used_[2] = {0.0, 0.0};
    std::array<bool, 4> lifted_{};
    bool tipped_ = false;
    ContactStats stats_{};
    int32_t enc_counts_[2] = {0, 0};
    double vel_meas_rad_s_[2] = {0.0, 0.0};
    uint64_t rng_[4] = {0, 0, 0, 0};
    bool have_spare_ = false;
    double spare_ = 0.0;
};

} /* namespace wmr::sim */

#endif /* WMR_SIM_PLANT_HPP */
