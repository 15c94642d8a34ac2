/*
 * Robot configuration: the parameters of Table 1 of Kim & Moon (2003), the
 * inertias derived from them (docs/model.md), and the settings of the
 * controller, the drives and the loop.
 *
 * This header is shared by the firmware, the offline planner and the plant
 * simulator: they share *parameters*, never model code. The text form is the
 * INI file read by wmr_config_load() (config.h); config/default.ini documents
 * every key with its unit and range.
 *
 * Frames (docs/frames.md): F fixed; B body, y forward, x to the right, z up.
 * Wheel index 0 is the right driven wheel (x = +l_a), index 1 the left one, as
 * wheel 1 and wheel 2 of the paper's (2-7).
 */
#ifndef WMR_PARAMS_H
#define WMR_PARAMS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_WHEELS 2u /* driven wheels / drives */

/* Time-scaling modes of the on-board scaler. */
typedef enum wmr_scaling_mode {
    WMR_SCALING_OFF = 0,          /* nominal time law; saturation is the only guard */
    WMR_SCALING_PAPER = 1,        /* the plan's constant eta, (4-4) */
    WMR_SCALING_ONLINE = 2,       /* largest admissible progress rate, each cycle */
    WMR_SCALING_TIME_OPTIMAL = 3, /* the plan's time-optimal sdot(s) + online guard */
} wmr_scaling_mode;

/* CiA 402 mode of operation used for the drives (0x6060). */
typedef enum wmr_drive_mode {
    WMR_DRIVE_MODE_PROFILE_TORQUE = 4,
    WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE = 10,
} wmr_drive_mode;

/* Physical robot: everything the dynamics depend on. The plan file carries
 * wmr_robot_hash() of this struct so that a plan is never run on a robot it
 * was not made for. */
typedef struct wmr_robot {
    /* Table 1 geometry [m] */
    double body_height_m;     /* l_bh: the body's height (Table 1 "body height": its vertical extent) */
    double load_height_m;     /* l_lh: the load's height; it stands on the body's top (docs/model.md) */
    double com_height_m;      /* the body's centre of mass above the floor (not in Table 1: docs/model.md) */
    double half_width_m;      /* l_a: axle half track, B origin to each driven wheel */
    double half_length_m;     /* l_b: B origin to the front caster contact; controlled point */
    double caster_y_offset_m; /* l_c: B origin to each caster steering axis along y */
    double wheel_z_offset_m;  /* l_d: driven-wheel centre below the body's reference plane */
    double caster_x_offset_m; /* l_e: Table 1 value, kept for completeness (docs/model.md) */
    double caster_z_offset_m; /* l_f: caster steering joint above the caster wheel centre */
    double caster_trail_m;    /* l_g: caster trail, steering axis to caster wheel centre */
    double wheel_radius_m;    /* R: driven-wheel radius */
    double caster_radius_m;   /* r: caster wheel radius */
    /* Table 1 masses [kg] */
    double body_mass_kg;  /* m_b */
    double wheel_mass_kg; /* m_w, each driven wheel */
    double load_mass_kg;  /* m_L: 0 or 20 in the paper */
    /* drive train */
    double gear_ratio; /* beta: wheel torque = beta * motor torque */
    /* Table 1 friction */
    double viscous_kg_s;  /* xi_v: viscous friction of the body, split over the two driven wheels */
    double coulomb_nm;    /* xi_c: Coulomb friction torque of each drive, at the motor [N m] */
    double rolling_coeff; /* xi_r: rolling-resistance coefficient of every wheel [-] */
    /* inertias the paper does not give (derived in docs/model.md) [kg m^2] */
    double body_izz_kgm2;   /* body yaw inertia about its centre of mass */
    double load_izz_kgm2;   /* load yaw inertia about its own centre */
    double wheel_spin_kgm2; /* driven wheel about its axle */
    double wheel_diam_kgm2; /* driven wheel about a diameter */
    /* drive limits [N m], at the motor shaft: the drive's current limit */
    double tau_max_nm;
    double tau_min_nm;
    /* the motor's torque-speed line at the supply voltage (docs/model.md,
     * "Motor torque-speed envelope"): torque falls linearly from the stall
     * torque at rest to 0 at the no-load speed; wmr_motor_torque_range() */
    double motor_stall_torque_nm;     /* at the motor shaft [N m] */
    double motor_no_load_speed_rad_s; /* at the motor shaft [rad/s] */
    double gravity_m_s2;
    /* the floor and what the planner may ask of it (docs/model.md, "Contacts") */
    double friction_coeff;          /* Coulomb friction coefficient of the driven wheels on the floor [-] */
    double friction_margin;         /* kept free: the planner uses friction_coeff - friction_margin [-] */
    double friction_feedback_share; /* of that, the share the plan leaves to the feedback term [-];
                                       wmr_plan_friction() */
    double min_normal_force_n;      /* least normal force the planner allows at any of the four contacts [N] */
} wmr_robot;

/* Weighted minimum-norm solution (3-15): W = diag(W_a I_2, W_e I_n). */
typedef struct wmr_weights {
    double actuator; /* W_a, weight of each drive torque */
    double contact;  /* W_e, weight of each contact force/torque component */
} wmr_weights;

/* Controller. */
typedef struct wmr_control {
    double control_point_m;      /* l_b of (2-13): controlled point ahead of the axle; > 0 */
    double kp_1_s2;              /* PD law (5-1), proportional gain */
    double kd_1_s;               /* PD law (5-1), derivative gain */
    wmr_scaling_mode scaling;    /* default scaling mode */
    double feedback_margin_nm;   /* torque reserved for the feedback term by the scaler */
    double max_speed_m_s;        /* cap on the path speed, any mode (eta > 1 included) */
    double max_accel_m_s2;       /* cap on the path acceleration, any mode */
    double stop_decel_m_s2;      /* deceleration of a controlled stop */
    int32_t paper_eta_exact;     /* paper mode: 1 uses the plan's exact eta, 0 the paper's rule */
    double settle_s;             /* at the goal the PD holds this long, then zero torque */
    double max_tracking_error_m; /* controlled-point error that is a fault; 0 disables */
    double goal_tolerance_m;     /* a completed run ending farther from the goal (estimate) is a failure */
    double rate_accel_1_s;       /* online scaler: max rise rate of the progress rate */
    double rate_decel_1_s;       /* online scaler: max fall rate (also the preview slope) */
    double min_rate;             /* online scaler: admissible progress rate below this -> fault */
    double feedback_filter_s;    /* online guard: time constant of the torque-mismatch filter */
} wmr_control;

/* PDO mapping of a drive (docs/can.md, "Drive description"). */
typedef enum wmr_pdo_mapping {
    WMR_PDO_MAPPING_DYNAMIC = 0, /* the master writes 0x1600, 0x1A00, 0x1A01 */
    WMR_PDO_MAPPING_FIXED = 1,   /* the drive's own mapping: read back and checked, not written */
} wmr_pdo_mapping;

#define WMR_SDO_WRITES_MAX 8u /* extra SDO writes per drive */

/* One extra SDO write of a drive's description, applied at boot after the
 * master's own writes and read back (docs/can.md, "Drive description"). */
typedef struct wmr_sdo_write {
    uint16_t index;
    uint8_t subindex;
    uint8_t size;   /* bytes: 1, 2 or 4; 0 = unused entry */
    uint32_t value; /* the size's low bytes are sent */
} wmr_sdo_write;

/* The objects the master's own boot script writes or relies on: an extra SDO
 * write must not touch them. Returns their name, or NULL if index is free. */
static inline const char *wmr_sdo_index_reserved(uint16_t index)
{
    if (index < 0x1000u) {
        return "a data type (below 0x1000)";
    }
    if (index >= 0x1400u && index <= 0x1BFFu) {
        return "PDO communication / mapping (0x1400..0x1BFF, set by the boot script)";
    }
    switch (index) {
    case 0x1006: return "communication cycle period (set by the boot script)";
    case 0x1016: return "consumer heartbeat time (set by the boot script)";
    case 0x1017: return "producer heartbeat time (set by the boot script)";
    case 0x6007: return "abort connection option code (set by the boot script)";
    case 0x6040: return "controlword (the master's RPDO1)";
    case 0x6060: return "modes of operation (set by the boot script)";
    case 0x6071: return "target torque (the master's RPDO1)";
    case 0x60C2: return "interpolation time period (set by the boot script)";
    default: return NULL;
    }
}

/* Encoders and drives. */
typedef struct wmr_drive {
    int32_t encoder_counts_per_rev; /* the loop's counts per motor revolution (odometry, plant) */
    /* Per drive (docs/can.md, "Drive description"); the rated torque is
     * not configured: the master reads it from each drive's 0x6076. */
    int32_t drive_counts_per_rev[WMR_WHEELS]; /* the drive's encoder increments per motor revolution;
                                                 0: encoder_counts_per_rev (no conversion) */
    uint8_t pdo_mapping[WMR_WHEELS];          /* wmr_pdo_mapping */
    wmr_sdo_write sdo_write[WMR_WHEELS][WMR_SDO_WRITES_MAX];
    uint8_t node_id[WMR_WHEELS];    /* CANopen node ids, index as the wheels */
    wmr_drive_mode mode;            /* 0x6060 */
    uint16_t heartbeat_ms;          /* drive heartbeat producer time 0x1017 */
    uint16_t heartbeat_timeout_ms;  /* consumer: a drive silent this long is a fault */
    uint16_t tpdo_timeout_cycles;   /* a drive whose TPDO is missing this many cycles is a fault */
    int32_t motor_sign[WMR_WHEELS]; /* +1 or -1: drive's positive direction vs. the wheel's forward */
    /* The drives' watchdog on the master (docs/can.md, "Master heartbeat"). */
    uint8_t master_node_id;               /* the master's own node id: heartbeat 0x700 + id; not a drive's id */
    uint16_t master_heartbeat_ms;         /* the master's heartbeat producer period */
    uint16_t master_heartbeat_timeout_ms; /* 0x1016:01 of each drive: no master heartbeat this long -> 0x6007 */
    int32_t abort_connection[WMR_WHEELS]; /* 0x6007 of each drive: 0 none, 1 fault, 2 disable voltage, 3 quick stop */
    uint8_t watchdog_objects[WMR_WHEELS]; /* 1: the drive has 0x1016 and 0x6007 (written, read back);
                                             0: it lacks them, they are skipped with a warning at every start */
    uint16_t rpdo_timeout_ms;             /* 0x1400:05 of each drive: no RPDO1 this long -> 0x6007; > max_cycle_gap_s */
    uint8_t rpdo_deadline[WMR_WHEELS];    /* 1: the drive has the RPDO1 event timer 0x1400:05 (written, read back);
                                             0: it lacks it, skipped with a warning at every start */
    uint8_t sync_watch[WMR_WHEELS];       /* 1: the drive takes 0x1006 and watches SYNC by it (CiA 301: 1.5 periods);
                                             0: it lacks 0x1006, skipped with a warning at every start */
    /* What the master checks of the drive (docs/can.md, "The drive does what it was told"). */
    uint16_t
        follow_timeout_cycles;   /* CST: statusword bit 12 clear this many consecutive cycles after enable -> fault */
    uint16_t boot_emcy_allow[3]; /* EMCY error codes a drive may send during boot without failing it; 0 = unused */
} wmr_drive;

/* Fixed-rate loop and logging. */
typedef struct wmr_loop {
    double rate_hz;        /* control rate, default 1000 */
    int32_t rt_priority;   /* SCHED_FIFO priority with --rt */
    double log_rate_hz;    /* LCM publish rate of the fast channels */
    double status_rate_hz; /* LCM publish rate of the slow channels */
    /* late cycles (docs/control.md, "Late cycles"): a cycle interval above 2 periods is
     * late: run with its measured dt and counted; beyond these bounds it is a fault */
    double max_cycle_gap_s;  /* largest tolerated interval between two cycles [s]
                                     (never below 2 periods); default 0.025 */
    int32_t max_late_stalls; /* at most this many stalls of max_cycle_gap_s' drift per
                                     late_window_s, a late cycle weighing (interval / max_cycle_gap_s)^2 */
    double late_window_s;    /* window of max_late_stalls (leaky load) [s] */
} wmr_loop;

typedef struct wmr_params {
    wmr_robot robot;
    wmr_weights weights;
    wmr_control control;
    wmr_drive drive;
    wmr_loop loop;
} wmr_params;

/* Total mass of the moving robot [kg]: body + load + driven wheels. */
double wmr_total_mass_kg(const wmr_robot *robot);

/* Height of the load's centre above the floor [m]: the load, l_lh high,
 * stands on the top of the body, a box l_bh high centred on its centre of
 * mass: com_height + l_bh / 2 + l_lh / 2 (docs/model.md, "Heights"). */
double wmr_load_centre_height_m(const wmr_robot *robot);

/* The torque the drive can give at motor speed omega [rad/s, motor shaft,
 * signed]: the motor's line, lo = -T_s (1 + omega / omega_0) and
 * hi = T_s (1 - omega / omega_0), clipped to the drive's current limit
 * [tau_min_nm, tau_max_nm]. Both are lines in omega where they bind, so a
 * limit stays linear in the path speed (docs/model.md). *lo may exceed *hi
 * beyond the no-load speed (the motor cannot hold it). O(1); inline, as the
 * control loop's saturation calls it every cycle. */
static inline void wmr_motor_torque_range(const wmr_robot *robot, double omega_rad_s, double *lo_nm, double *hi_nm)
{
    const double line = robot->motor_stall_torque_nm * omega_rad_s / robot->motor_no_load_speed_rad_s;
    const double hi = robot->motor_stall_torque_nm - line, lo = -robot->motor_stall_torque_nm - line;
    *hi_nm = (hi < robot->tau_max_nm) ? hi : robot->tau_max_nm;
    *lo_nm = (lo > robot->tau_min_nm) ? lo : robot->tau_min_nm;
}

/* The friction coefficient a plan may ask of the floor at the driven wheels
 * (docs/model.md, "Grip"): the floor's coefficient less its margin, less the
 * share the feedback term needs on top of the plan's feed-forward (as
 * [control] feedback_margin_nm keeps torque free for it). O(1). */
static inline double wmr_plan_friction(const wmr_robot *robot)
{
    return (robot->friction_coeff - robot->friction_margin) * (1.0 - robot->friction_feedback_share);
}

/* The scaling modes' names, the one table: "off", "paper", "online",
 * "time-optimal" ("unknown" for another value). */
const char *wmr_scaling_mode_name(wmr_scaling_mode m);

/* The mode of a name of wmr_scaling_mode_name(): 0, or -EINVAL (and *out
 * untouched) for another text. */
int wmr_scaling_mode_parse(const char *name, wmr_scaling_mode *out);

/* FNV-1a 64-bit hash of every field of *robot and *weights (the inputs of the
 * inverse dynamics), in a fixed byte order independent of the host. A plan
 * stores it; the loader refuses a plan whose hash differs. O(1), no allocation. */
uint64_t wmr_model_hash(const wmr_robot *robot, const wmr_weights *weights);

#ifdef __cplusplus
}
#endif

#endif /* WMR_PARAMS_H */
