/*
 * Robot configuration files: INI text parsed with inih (Debian's libinih),
 * one table of keys with unit, range and place in wmr_params.
 */
#define _POSIX_C_SOURCE 200809L /* open, fstat */

#include "wmr/config.h"

#include <errno.h>
#include <fcntl.h>
#include <ini.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* KEY_WHOLE: a double that must hold a whole number (of its unit). */
/* KEY_SDO_WRITE: "INDEX:SUB SIZE VALUE" or "none" (a wmr_sdo_write). */
typedef enum key_type {
    KEY_DOUBLE,
    KEY_WHOLE,
    KEY_I32,
    KEY_U8,
    KEY_U16,
    KEY_SCALING,
    KEY_DRIVE_MODE,
    KEY_PDO_MAPPING,
    KEY_SDO_WRITE,
} key_type;

typedef struct key_def {
    const char *section;
    const char *key;
    key_type type;
    size_t offset;   /* in wmr_params */
    double min, max; /* inclusive range of the numeric value */
    const char *unit;
} key_def;

#define P(field)       offsetof(wmr_params, field)
#define SDO_WRITE_FORM "INDEX:SUB SIZE VALUE (0x2000:01 2 1500; size 1, 2 or 4) or none"

/* The one list of keys. config/default.ini documents each with its meaning. */
static const key_def KEYS[] = {
    {"robot", "body_height_m", KEY_DOUBLE, P(robot.body_height_m), 0.01, 5.0, "m"},
    {"robot", "load_height_m", KEY_DOUBLE, P(robot.load_height_m), 0.0, 5.0, "m"},
    {"robot", "com_height_m", KEY_DOUBLE, P(robot.com_height_m), 0.01, 5.0, "m"},
    {"robot", "half_width_m", KEY_DOUBLE, P(robot.half_width_m), 0.01, 5.0, "m"},
    {"robot", "half_length_m", KEY_DOUBLE, P(robot.half_length_m), 0.01, 5.0, "m"},
    {"robot", "caster_y_offset_m", KEY_DOUBLE, P(robot.caster_y_offset_m), 0.01, 5.0, "m"},
    {"robot", "wheel_z_offset_m", KEY_DOUBLE, P(robot.wheel_z_offset_m), 0.0, 5.0, "m"},
    {"robot", "caster_x_offset_m", KEY_DOUBLE, P(robot.caster_x_offset_m), 0.0, 5.0, "m"},
    {"robot", "caster_z_offset_m", KEY_DOUBLE, P(robot.caster_z_offset_m), 0.0, 5.0, "m"},
    {"robot", "caster_trail_m", KEY_DOUBLE, P(robot.caster_trail_m), 0.0, 1.0, "m"},
    {"robot", "wheel_radius_m", KEY_DOUBLE, P(robot.wheel_radius_m), 0.01, 2.0, "m"},
    {"robot", "caster_radius_m", KEY_DOUBLE, P(robot.caster_radius_m), 0.005, 1.0, "m"},
    {"robot", "body_mass_kg", KEY_DOUBLE, P(robot.body_mass_kg), 1.0, 10000.0, "kg"},
    {"robot", "wheel_mass_kg", KEY_DOUBLE, P(robot.wheel_mass_kg), 0.0, 1000.0, "kg"},
    {"robot", "load_mass_kg", KEY_DOUBLE, P(robot.load_mass_kg), 0.0, 10000.0, "kg"},
    {"robot", "gear_ratio", KEY_DOUBLE, P(robot.gear_ratio), 0.01, 1000.0, "-"},
    {"robot", "viscous_kg_s", KEY_DOUBLE, P(robot.viscous_kg_s), 0.0, 10000.0, "kg/s"},
    {"robot", "coulomb_nm", KEY_DOUBLE, P(robot.coulomb_nm), 0.0, 100.0, "N m"},
    {"robot", "rolling_coeff", KEY_DOUBLE, P(robot.rolling_coeff), 0.0, 0.5, "-"},
    {"robot", "body_izz_kgm2", KEY_DOUBLE, P(robot.body_izz_kgm2), 0.001, 1e5, "kg m^2"},
    {"robot", "load_izz_kgm2", KEY_DOUBLE, P(robot.load_izz_kgm2), 0.0, 1e5, "kg m^2"},
    {"robot", "wheel_spin_kgm2", KEY_DOUBLE, P(robot.wheel_spin_kgm2), 0.0, 100.0, "kg m^2"},
    {"robot", "wheel_diam_kgm2", KEY_DOUBLE, P(robot.wheel_diam_kgm2), 0.0, 100.0, "kg m^2"},
    {"robot", "tau_max_nm", KEY_DOUBLE, P(robot.tau_max_nm), 0.001, 10000.0, "N m"},
    {"robot", "tau_min_nm", KEY_DOUBLE, P(robot.tau_min_nm), -10000.0, -0.001, "N m"},
    {"robot", "motor_stall_torque_nm", KEY_DOUBLE, P(robot.motor_stall_torque_nm), 0.001, 10000.0, "N m"},
    {"robot", "motor_no_load_speed_rad_s", KEY_DOUBLE, P(robot.motor_no_load_speed_rad_s), 0.1, 1e5, "rad/s"},
    {"robot", "gravity_m_s2", KEY_DOUBLE, P(robot.gravity_m_s2), 0.0, 30.0, "m/s^2"},
    {"floor", "friction_coeff", KEY_DOUBLE, P(robot.friction_coeff), 0.01, 3.0, "-"},
    {"floor", "friction_margin", KEY_DOUBLE, P(robot.friction_margin), 0.0, 3.0, "-"},
    {"floor", "feedback_share", KEY_DOUBLE, P(robot.friction_feedback_share), 0.0, 0.5, "-"},
    {"floor", "min_normal_force_n", KEY_DOUBLE, P(robot.min_normal_force_n), 0.0, 1e5, "N"},
    {"weights", "actuator", KEY_DOUBLE, P(weights.actuator), 1e-9, 1e9, "-"},
    {"weights", "contact", KEY_DOUBLE, P(weights.contact), 1e-9, 1e9, "-"},
    {"control", "control_point_m", KEY_DOUBLE, P(control.control_point_m), 0.01, 5.0, "m"},
    {"control", "kp_1_s2", KEY_DOUBLE, P(control.kp_1_s2), 0.0, 1e4, "1/s^2"},
    {"control", "kd_1_s", KEY_DOUBLE, P(control.kd_1_s), 0.0, 1e3, "1/s"},
    {"control", "scaling", KEY_SCALING, P(control.scaling), 0, 3, "off|paper|online|time-optimal"},
    {"control", "feedback_margin_nm", KEY_DOUBLE, P(control.feedback_margin_nm), 0.0, 1000.0, "N m"},
    {"control", "max_speed_m_s", KEY_DOUBLE, P(control.max_speed_m_s), 0.01, 20.0, "m/s"},
    {"control", "max_accel_m_s2", KEY_DOUBLE, P(control.max_accel_m_s2), 0.01, 50.0, "m/s^2"},
    {"control", "stop_decel_m_s2", KEY_DOUBLE, P(control.stop_decel_m_s2), 0.01, 50.0, "m/s^2"},
    {"control", "paper_eta_exact", KEY_I32, P(control.paper_eta_exact), 0, 1, "0|1"},
    {"control", "settle_s", KEY_DOUBLE, P(control.settle_s), 0.0, 60.0, "s"},
    {"control", "max_tracking_error_m", KEY_DOUBLE, P(control.max_tracking_error_m), 0.0, 10.0, "m"},
    {"control", "goal_tolerance_m", KEY_DOUBLE, P(control.goal_tolerance_m), 0.001, 10.0, "m"},
    {"control", "rate_accel_1_s", KEY_DOUBLE, P(control.rate_accel_1_s), 0.001, 100.0, "1/s"},
    {"control", "rate_decel_1_s", KEY_DOUBLE, P(control.rate_decel_1_s), 0.001, 100.0, "1/s"},
    {"control", "min_rate", KEY_DOUBLE, P(control.min_rate), 0.0, 1.0, "-"},
    {"control", "feedback_filter_s", KEY_DOUBLE, P(control.feedback_filter_s), 0.0, 10.0, "s"},
    {"drive", "encoder_counts_per_rev", KEY_I32, P(drive.encoder_counts_per_rev), 4, 1 << 24, "counts"},
    {"drive", "node_id_right", KEY_U8, P(drive.node_id[0]), 1, 127, "-"},
    {"drive", "node_id_left", KEY_U8, P(drive.node_id[1]), 1, 127, "-"},
    {"drive", "mode", KEY_DRIVE_MODE, P(drive.mode), 4, 10, "cst|pt"},
    {"drive", "heartbeat_ms", KEY_U16, P(drive.heartbeat_ms), 1, 10000, "ms"},
    {"drive", "heartbeat_timeout_ms", KEY_U16, P(drive.heartbeat_timeout_ms), 1, 60000, "ms"},
    {"drive", "tpdo_timeout_cycles", KEY_U16, P(drive.tpdo_timeout_cycles), 1, 1000, "cycles"},
    {"drive", "motor_sign_right", KEY_I32, P(drive.motor_sign[0]), -1, 1, "+1|-1"},
    {"drive", "motor_sign_left", KEY_I32, P(drive.motor_sign[1]), -1, 1, "+1|-1"},
    {"drive", "master_node_id", KEY_U8, P(drive.master_node_id), 1, 127, "-"},
    {"drive", "master_heartbeat_ms", KEY_U16, P(drive.master_heartbeat_ms), 1, 1000, "ms"},
    {"drive", "master_heartbeat_timeout_ms", KEY_U16, P(drive.master_heartbeat_timeout_ms), 1, 60000, "ms"},
    {"drive", "abort_connection_right", KEY_I32, P(drive.abort_connection[0]), 0, 3,
     "0 none|1 fault|2 disable voltage|3 quick stop"},
    {"drive", "abort_connection_left", KEY_I32, P(drive.abort_connection[1]), 0, 3,
     "0 none|1 fault|2 disable voltage|3 quick stop"},
    {"drive", "watchdog_objects_right", KEY_U8, P(drive.watchdog_objects[0]), 0, 1, "0|1"},
    {"drive", "watchdog_objects_left", KEY_U8, P(drive.watchdog_objects[1]), 0, 1, "0|1"},
    {"drive", "rpdo_timeout_ms", KEY_U16, P(drive.rpdo_timeout_ms), 1, 60000, "ms"},
    {"drive", "rpdo_deadline_right", KEY_U8, P(drive.rpdo_deadline[0]), 0, 1, "0|1"},
    {"drive", "rpdo_deadline_left", KEY_U8, P(drive.rpdo_deadline[1]), 0, 1, "0|1"},
    {"drive", "sync_watch_right", KEY_U8, P(drive.sync_watch[0]), 0, 1, "0|1"},
    {"drive", "sync_watch_left", KEY_U8, P(drive.sync_watch[1]), 0, 1, "0|1"},
    /* the drive description, per node (docs/can.md, "Drive description") */
    {"drive", "encoder_counts_per_rev_right", KEY_I32, P(drive.drive_counts_per_rev[0]), 0, 1 << 24,
     "counts, 0: encoder_counts_per_rev"},
    {"drive", "encoder_counts_per_rev_left", KEY_I32, P(drive.drive_counts_per_rev[1]), 0, 1 << 24,
     "counts, 0: encoder_counts_per_rev"},
    {"drive", "pdo_mapping_right", KEY_PDO_MAPPING, P(drive.pdo_mapping[0]), 0, 1, "dynamic|fixed"},
    {"drive", "pdo_mapping_left", KEY_PDO_MAPPING, P(drive.pdo_mapping[1]), 0, 1, "dynamic|fixed"},
    {"drive", "sdo_write_right_1", KEY_SDO_WRITE, P(drive.sdo_write[0][0]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_2", KEY_SDO_WRITE, P(drive.sdo_write[0][1]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_3", KEY_SDO_WRITE, P(drive.sdo_write[0][2]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_4", KEY_SDO_WRITE, P(drive.sdo_write[0][3]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_5", KEY_SDO_WRITE, P(drive.sdo_write[0][4]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_6", KEY_SDO_WRITE, P(drive.sdo_write[0][5]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_7", KEY_SDO_WRITE, P(drive.sdo_write[0][6]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_right_8", KEY_SDO_WRITE, P(drive.sdo_write[0][7]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_1", KEY_SDO_WRITE, P(drive.sdo_write[1][0]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_2", KEY_SDO_WRITE, P(drive.sdo_write[1][1]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_3", KEY_SDO_WRITE, P(drive.sdo_write[1][2]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_4", KEY_SDO_WRITE, P(drive.sdo_write[1][3]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_5", KEY_SDO_WRITE, P(drive.sdo_write[1][4]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_6", KEY_SDO_WRITE, P(drive.sdo_write[1][5]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_7", KEY_SDO_WRITE, P(drive.sdo_write[1][6]), 0, 0, SDO_WRITE_FORM},
    {"drive", "sdo_write_left_8", KEY_SDO_WRITE, P(drive.sdo_write[1][7]), 0, 0, SDO_WRITE_FORM},
    /* docs/can.md, "The drive does what it was told": statusword bit 12 in CST, EMCY codes a boot lets pass */
    {"drive", "follow_timeout_cycles", KEY_U16, P(drive.follow_timeout_cycles), 1, 1000, "cycles"},
    {"drive", "boot_emcy_allow_1", KEY_U16, P(drive.boot_emcy_allow[0]), 0, 65535, "EMCY code (0x...), 0 unused"},
    {"drive", "boot_emcy_allow_2", KEY_U16, P(drive.boot_emcy_allow[1]), 0, 65535, "EMCY code (0x...), 0 unused"},
    {"drive", "boot_emcy_allow_3", KEY_U16, P(drive.boot_emcy_allow[2]), 0, 65535, "EMCY code (0x...), 0 unused"},
    /* whole Hz: config/default.ini, [loop] */
    {"loop", "rate_hz", KEY_WHOLE, P(loop.rate_hz), 10.0, 20000.0, "Hz"},
    {"loop", "rt_priority", KEY_I32, P(loop.rt_priority), 1, 99, "-"},
    {"loop", "log_rate_hz", KEY_DOUBLE, P(loop.log_rate_hz), 0.1, 20000.0, "Hz"},
    {"loop", "status_rate_hz", KEY_DOUBLE, P(loop.status_rate_hz), 0.1, 1000.0, "Hz"},
    {"loop", "max_cycle_gap_s", KEY_DOUBLE, P(loop.max_cycle_gap_s), 0.0, 1.0, "s"},
    {"loop", "max_late_stalls", KEY_I32, P(loop.max_late_stalls), 1, 100000, "stalls"},
    {"loop", "late_window_s", KEY_DOUBLE, P(loop.late_window_s), 0.001, 3600.0, "s"},
};
#define KEY_COUNT (sizeof KEYS / sizeof KEYS[0])

void wmr_config_defaults(wmr_params *out)
{
    memset(out, 0, sizeof *out);
    wmr_robot *r = &out->robot;
    /* Table 1 */
    r->body_height_m = 0.8;
    r->load_height_m = 0.2;
    r->com_height_m = 0.58; /* docs/model.md, "Heights": underside at the caster mounts, r + l_f + l_bh / 2 */
    r->half_width_m = 0.8;
    r->half_length_m = 0.8;
    r->caster_y_offset_m = 0.8;
    r->wheel_z_offset_m = 0.16;
    r->caster_x_offset_m = 0.8;
    r->caster_z_offset_m = 0.14;
    r->caster_trail_m = 0.018;
    r->wheel_radius_m = 0.18;
    r->caster_radius_m = 0.04;
    r->body_mass_kg = 120.5;
    r->wheel_mass_kg = 1.55;
    r->load_mass_kg = 0.0;
    r->gear_ratio = 4.0;
    r->viscous_kg_s = 40.0;
    r->coulomb_nm = 0.01;
    r->rolling_coeff = 0.001;
    r->tau_max_nm = 30.0;
    r->tau_min_nm = -30.0;
    r->motor_stall_torque_nm = 90.0; /* docs/model.md: the current limit binds up to 300 rad/s */
    r->motor_no_load_speed_rad_s = 450.0;
    r->gravity_m_s2 = 9.81;
    r->friction_coeff = 0.8;
    r->friction_margin = 0.1;
    r->friction_feedback_share = 0.1; /* docs/model.md, "Grip": the feedback's share, as 3 of 30 N m */
    r->min_normal_force_n = 50.0;
    /* Derived inertias, docs/model.md: the body as a uniform box 2 l_a x 2 l_b,
     * the driven wheels as uniform discs of radius R. */
    r->body_izz_kgm2 = 120.5 * (1.6 * 1.6 + 1.6 * 1.6) / 12.0;
    r->load_izz_kgm2 = 0.0;
    r->wheel_spin_kgm2 = 0.5 * 1.55 * 0.18 * 0.18;
    r->wheel_diam_kgm2 = 0.25 * 1.55 * 0.18 * 0.18;

    out->weights.actuator = 1.0;
    out->weights.contact = 1.0;

    wmr_control *c = &out->control;
    c->control_point_m = 0.8;
    c->kp_1_s2 = 25.0; /* omega_n = 5 rad/s */
    c->kd_1_s = 10.0;  /* 2 omega_n: critically damped */
    c->scaling = WMR_SCALING_ONLINE;
    c->feedback_margin_nm = 3.0;
    c->max_speed_m_s = 3.0;
    c->max_accel_m_s2 = 6.0;
    c->stop_decel_m_s2 = 2.0;
    c->paper_eta_exact = 0;
    c->settle_s = 1.0;
    c->max_tracking_error_m = 0.5;
    c->goal_tolerance_m = 0.05; /* docs/control.md, "Exit" */
    c->rate_accel_1_s = 0.5;
    c->rate_decel_1_s = 0.3;
    c->min_rate = 0.02;
    c->feedback_filter_s = 0.05;

    wmr_drive *d = &out->drive;
    d->encoder_counts_per_rev = 16384;
    /* drive_counts_per_rev 0 (as encoder_counts_per_rev), pdo_mapping dynamic,
     * no extra SDO writes: the memset above */
    d->node_id[0] = 1;
    d->node_id[1] = 2;
    d->mode = WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE;
    d->heartbeat_ms = 50;
    d->heartbeat_timeout_ms = 150;
    d->tpdo_timeout_cycles = 3;
    d->motor_sign[0] = 1;
    d->motor_sign[1] = 1;
    /* the drives' watchdog on the master, argued in docs/can.md ("Master heartbeat") */
    d->master_node_id = 127;
    d->master_heartbeat_ms = 10;
    d->master_heartbeat_timeout_ms = 50;
    d->abort_connection[0] = 3; /* CiA 402 0x6007: 3 = quick stop */
    d->abort_connection[1] = 3;
    d->watchdog_objects[0] = 1;
    d->watchdog_objects[1] = 1;
    d->rpdo_timeout_ms = 45; /* docs/can.md, "Master heartbeat": above the loop's 40 ms max_cycle_gap_s */
    d->rpdo_deadline[0] = 1;
    d->rpdo_deadline[1] = 1;
    d->sync_watch[0] = 1;
    d->sync_watch[1] = 1;
    d->follow_timeout_cycles = 10; /* docs/can.md, "The drive does what it was told": 10 ms at 1 kHz */

    out->loop.rate_hz = 1000.0;
    out->loop.rt_priority = 80;
    out->loop.log_rate_hz = 100.0;
    out->loop.status_rate_hz = 10.0;
    /* docs/control.md, "Late cycles": 40 ms is the longest stall the drives'
     * watchdog lets pass (consumer time 50 ms less a heartbeat period); with the
     * torque held it moves the controlled point off by at most
     * 2 a_max L^2 / 2 = 9.6 mm (1.9 % of max_tracking_error_m); 4 such within the
     * PD's 1 s settling add up to 38 mm, whose feedback (2.3 N m) still fits
     * the 3 N m feedback margin */
    out->loop.max_cycle_gap_s = 0.040;
    out->loop.max_late_stalls = 4;
    out->loop.late_window_s = 1.0;
}

static void set_err(char *err, size_t err_len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void set_err(char *err, size_t err_len, const char *fmt, ...)
{
    if (err == NULL || err_len == 0u) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(err, err_len, fmt, ap);
    va_end(ap);
}

typedef struct parse_ctx {
    wmr_params work; /* parsed into a copy: nothing half-applied */
    unsigned char seen[KEY_COUNT];
    char msg[WMR_ERR_LEN]; /* first error, without the line prefix */
    int failed;
    const char *next; /* the text not yet handed to inih (read_line) */
    int lineno;       /* number of the line inih is parsing */
    int err_line;     /* line of msg */
} parse_ctx;

static int parse_double(const char *text, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return -EINVAL;
    }
    *out = v;
    return 0;
}

static int parse_enum(const key_def *k, const char *value, double *out)
{
    if (k->type == KEY_SCALING) {
        wmr_scaling_mode m;
        if (wmr_scaling_mode_parse(value, &m) != 0) {
            return -EINVAL;
        }
        *out = (double)m;
        return 0;
    }
    if (k->type == KEY_PDO_MAPPING) {
        if (strcmp(value, "dynamic") == 0 || strcmp(value, "fixed") == 0) {
            *out = value[0] == 'f' ? (double)WMR_PDO_MAPPING_FIXED : (double)WMR_PDO_MAPPING_DYNAMIC;
            return 0;
        }
        return -EINVAL;
    }
    if (strcmp(value, "cst") == 0) {
        *out = (double)WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE;
        return 0;
    }
    if (strcmp(value, "pt") == 0) {
        *out = (double)WMR_DRIVE_MODE_PROFILE_TORQUE;
        return 0;
    }
    return -EINVAL;
}

static void store(const key_def *k, wmr_params *p, double v)
{
    unsigned char *base = (unsigned char *)p + k->offset;
    switch (k->type) {
    case KEY_DOUBLE:
    case KEY_WHOLE: memcpy(base, &v, sizeof v); break;
    case KEY_I32: {
        const int32_t i = (int32_t)v;
        memcpy(base, &i, sizeof i);
        break;
    }
    case KEY_U8: {
        const uint8_t u = (uint8_t)v;
        memcpy(base, &u, sizeof u);
        break;
    }
    case KEY_U16: {
        const uint16_t u = (uint16_t)v;
        memcpy(base, &u, sizeof u);
        break;
    }
    case KEY_SCALING: {
        const wmr_scaling_mode m = (wmr_scaling_mode)(int)v;
        memcpy(base, &m, sizeof m);
        break;
    }
    case KEY_DRIVE_MODE: {
        const wmr_drive_mode m = (wmr_drive_mode)(int)v;
        memcpy(base, &m, sizeof m);
        break;
    }
    case KEY_PDO_MAPPING: *base = (uint8_t)v; break;
    case KEY_SDO_WRITE: break; /* parse_sdo_write stores it */
    }
}

/* Hex digits only, 1..max_digits of them, then the end of text or stop. */
static int parse_hex_field(const char *text, unsigned max_digits, char stop, unsigned long *out, const char **rest)
{
    char *end = NULL;
    if (strncmp(text, "0x", 2) == 0 || strncmp(text, "0X", 2) == 0) {
        text += 2;
    }
    if (!((text[0] >= '0' && text[0] <= '9') || (text[0] >= 'a' && text[0] <= 'f') ||
          (text[0] >= 'A' && text[0] <= 'F'))) {
        return -EINVAL;
    }
    errno = 0;
    *out = strtoul(text, &end, 16);
    if (errno != 0 || (size_t)(end - text) > max_digits || *end != stop) {
        return -EINVAL;
    }
    *rest = end;
    return 0;
}

/* "INDEX:SUB SIZE VALUE" (index and sub hex, as CiA 301 writes them; size
 * 1, 2 or 4; value decimal or 0x hex, negative for a signed object) or
 * "none". The reason in why on failure. */
static int parse_sdo_write(const char *value, wmr_sdo_write *w, const char **why)
{
    unsigned long index = 0;
    unsigned long sub = 0;
    const char *p = value;
    char *end = NULL;
    memset(w, 0, sizeof *w);
    if (strcmp(value, "none") == 0) {
        return 0;
    }
    *why = "not of the form " SDO_WRITE_FORM;
    if (parse_hex_field(p, 4, ':', &index, &p) != 0 || parse_hex_field(p + 1, 2, ' ', &sub, &p) != 0) {
        return -EINVAL;
    }
    errno = 0;
    const unsigned long size = strtoul(p, &end, 10);
    if (end == p || errno != 0 || (*end != ' ' && *end != '\t')) {
        return -EINVAL;
    }
    p = end;
    while (*p == ' ' || *p == '\t') {
        ++p;
    }
    if (*p == '\0') {
        return -EINVAL;
    }
    errno = 0;
    const long long v = strtoll(p, &end, 0);
    if (*end != '\0' || errno != 0) {
        return -EINVAL;
    }
    if (size != 1u && size != 2u && size != 4u) {
        *why = "size must be 1, 2 or 4 bytes";
        return -EINVAL;
    }
    const long long top = (long long)((1ull << (8u * size)) - 1u);
    if (v > top || v < -(top / 2) - 1) {
        *why = "value does not fit the size";
        return -EINVAL;
    }
    const char *reserved = wmr_sdo_index_reserved((uint16_t)index);
    if (reserved != NULL) {
        *why = reserved;
        return -EINVAL;
    }
    w->index = (uint16_t)index;
    w->subindex = (uint8_t)sub;
    w->size = (uint8_t)size;
    w->value = (uint32_t)((unsigned long long)v & (unsigned long long)top);
    return 0;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    parse_ctx *ctx = user;
    if (ctx->failed) {
        return 0;
    }
    const key_def *k = NULL;
    size_t idx = 0;
    int section_known = 0;
    for (size_t i = 0; i < KEY_COUNT; ++i) {
        if (strcmp(KEYS[i].section, section) == 0) {
            section_known = 1;
            if (strcmp(KEYS[i].key, name) == 0) {
                k = &KEYS[i];
                idx = i;
                break;
            }
        }
    }
    ctx->failed = 1;
    ctx->err_line = ctx->lineno;
    if (section[0] == '\0') {
        set_err(ctx->msg, sizeof ctx->msg, "key '%s' before any [section]", name);
        return 0;
    }
    if (!section_known) {
        set_err(ctx->msg, sizeof ctx->msg, "unknown section [%s] (key '%s')", section, name);
        return 0;
    }
    if (k == NULL && strcmp(section, "drive") == 0 && strcmp(name, "rated_torque_nm") == 0) {
        set_err(ctx->msg, sizeof ctx->msg,
                "[drive] rated_torque_nm is not a key: the rated torque is each drive's 0x6076, read at boot "
                "(docs/can.md, \"Drive description\")");
        return 0;
    }
    if (k == NULL) {
        set_err(ctx->msg, sizeof ctx->msg, "unknown key '%s' in section [%s]", name, section);
        return 0;
    }
    if (ctx->seen[idx]) {
        set_err(ctx->msg, sizeof ctx->msg, "key [%s] %s given twice", section, name);
        return 0;
    }
    if (k->type == KEY_SDO_WRITE) {
        wmr_sdo_write w;
        const char *why = "";
        if (parse_sdo_write(value, &w, &why) != 0) {
            set_err(ctx->msg, sizeof ctx->msg, "[%s] %s = '%s': %s", section, name, value, why);
            return 0;
        }
        memcpy((unsigned char *)&ctx->work + k->offset, &w, sizeof w);
        ctx->seen[idx] = 1;
        ctx->failed = 0;
        return 1;
    }
    double v = 0.0;
    const int rc = (k->type == KEY_SCALING || k->type == KEY_DRIVE_MODE || k->type == KEY_PDO_MAPPING)
                       ? parse_enum(k, value, &v)
                       : parse_double(value, &v);
    if (rc != 0) {
        set_err(ctx->msg, sizeof ctx->msg, "[%s] %s = '%s': not a valid value (%s)", section, name, value, k->unit);
        return 0;
    }
    const int integral = k->type == KEY_I32 || k->type == KEY_U8 || k->type == KEY_U16;
    if ((integral || k->type == KEY_WHOLE) && (v < floor(v) || v > floor(v))) {
        if (integral) {
            set_err(ctx->msg, sizeof ctx->msg, "[%s] %s = '%s': not an integer", section, name, value);
        } else {
            set_err(ctx->msg, sizeof ctx->msg,
                    "[%s] %s = '%s': not a whole number of %s (the loop rate is set in whole %s: "
                    "config/default.ini)",
                    section, name, value, k->unit, k->unit);
        }
        return 0;
    }
    if (v < k->min || v > k->max) {
        set_err(ctx->msg, sizeof ctx->msg, "[%s] %s = %s out of range [%g, %g] %s", section, name, value, k->min,
                k->max, k->unit);
        return 0;
    }
    if ((k->offset == P(drive.drive_counts_per_rev[0]) || k->offset == P(drive.drive_counts_per_rev[1])) && v > 0.0 &&
        v < 4.0) {
        set_err(ctx->msg, sizeof ctx->msg, "[%s] %s = %s: must be 0 (as encoder_counts_per_rev) or >= 4", section, name,
                value);
        return 0;
    }
    store(k, &ctx->work, v);
    ctx->seen[idx] = 1;
    ctx->failed = 0;
    return 1;
}

int wmr_config_validate(const wmr_params *p, const char *name, char *err, size_t err_len)
{
    const wmr_robot *r = &p->robot;
    if (!(r->tau_min_nm < 0.0 && r->tau_max_nm > 0.0)) {
        set_err(err, err_len, "%s: [robot] tau_min_nm = %g, tau_max_nm = %g: need tau_min < 0 < tau_max", name,
                r->tau_min_nm, r->tau_max_nm);
        return -EINVAL;
    }
    if (!(r->friction_margin < r->friction_coeff)) {
        set_err(err, err_len, "%s: [floor] friction_margin = %g must be below friction_coeff = %g", name,
                r->friction_margin, r->friction_coeff);
        return -EINVAL;
    }
    if (r->load_mass_kg <= 0.0 && r->load_izz_kgm2 > 0.0) {
        set_err(err, err_len, "%s: [robot] load_izz_kgm2 = %g with load_mass_kg = 0", name, r->load_izz_kgm2);
        return -EINVAL;
    }
    if (p->drive.heartbeat_timeout_ms <= p->drive.heartbeat_ms) {
        set_err(err, err_len, "%s: [drive] heartbeat_timeout_ms = %u must exceed heartbeat_ms = %u", name,
                (unsigned)p->drive.heartbeat_timeout_ms, (unsigned)p->drive.heartbeat_ms);
        return -EINVAL;
    }
    if (p->drive.node_id[0] == p->drive.node_id[1]) {
        set_err(err, err_len, "%s: [drive] node_id_right = node_id_left = %u: ids must differ", name,
                (unsigned)p->drive.node_id[0]);
        return -EINVAL;
    }
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        if (p->drive.master_node_id == p->drive.node_id[i]) {
            set_err(err, err_len,
                    "%s: [drive] master_node_id = node_id_%s = %u: the master's id must differ from the drives'", name,
                    i == 0 ? "right" : "left", (unsigned)p->drive.master_node_id);
            return -EINVAL;
        }
    }
    if (p->drive.master_heartbeat_timeout_ms <= p->drive.master_heartbeat_ms) {
        set_err(err, err_len, "%s: [drive] master_heartbeat_timeout_ms = %u must exceed master_heartbeat_ms = %u", name,
                (unsigned)p->drive.master_heartbeat_timeout_ms, (unsigned)p->drive.master_heartbeat_ms);
        return -EINVAL;
    }
    if ((double)p->drive.rpdo_timeout_ms <= p->loop.max_cycle_gap_s * 1000.0) {
        set_err(err, err_len,
                "%s: [drive] rpdo_timeout_ms = %u must exceed [loop] max_cycle_gap_s = %g s: the drives would stop "
                "on a cycle gap the loop tolerates",
                name, (unsigned)p->drive.rpdo_timeout_ms, p->loop.max_cycle_gap_s);
        return -EINVAL;
    }
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        if (p->drive.motor_sign[i] != 1 && p->drive.motor_sign[i] != -1) {
            set_err(err, err_len, "%s: [drive] motor_sign_%s = %ld: must be +1 or -1", name, i == 0 ? "right" : "left",
                    (long)p->drive.motor_sign[i]);
            return -EINVAL;
        }
    }
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const int32_t cpr = p->drive.drive_counts_per_rev[i];
        if (cpr != 0 && cpr < 4) {
            set_err(err, err_len,
                    "%s: [drive] encoder_counts_per_rev_%s = %ld: must be 0 (as encoder_counts_per_rev) or >= 4", name,
                    i == 0 ? "right" : "left", (long)cpr);
            return -EINVAL;
        }
    }
    if (p->loop.log_rate_hz > p->loop.rate_hz) {
        set_err(err, err_len, "%s: [loop] log_rate_hz = %g exceeds rate_hz = %g", name, p->loop.log_rate_hz,
                p->loop.rate_hz);
        return -EINVAL;
    }
    return 0;
}

/* The longest line, without its "\n" or "\r\n", that inih reads whole.
 * inih reads a line into a buffer of ini_max_line bytes (INI_MAX_LINE, 200 in
 * Debian's build) and reads the rest of a longer line as a new line; ini.h
 * asks for 3 bytes more than the longest line ('\r', '\n', '\0'). */
static size_t longest_line(void)
{
    return ini_max_line > 3 ? (size_t)ini_max_line - 3u : 0u;
}

/* Refuse the first line longer than longest_line(): parsed, its tail would be
 * read as a line of its own (a comment ending in "tau_max_nm = 25" would set
 * the key) and every later line number would be off by one. */
static int check_line_lengths(const char *text, const char *name, char *err, size_t err_len)
{
    const size_t limit = longest_line();
    size_t lineno = 1;
    for (const char *line = text;; ++lineno) {
        const char *nl = strchr(line, '\n');
        size_t len = nl != NULL ? (size_t)(nl - line) : strlen(line);
        if (len > 0u && line[len - 1u] == '\r') {
            --len;
        }
        if (len > limit) {
            set_err(err, err_len,
                    "%s:%zu: line is %zu bytes long; the longest line the INI parser reads whole "
                    "is %zu bytes",
                    name, lineno, len, limit);
            return -EINVAL;
        }
        if (nl == NULL) {
            return 0;
        }
        line = nl + 1;
    }
}

/* inih's reader (fgets-like): hands inih one line at a time and counts the
 * lines, so that on_key knows the line it is called for. Lines fit in the
 * buffer (check_line_lengths), so a read is always a whole line. */
static char *read_line(char *str, int num, void *stream)
{
    parse_ctx *ctx = stream;
    if (*ctx->next == '\0' || num < 2) {
        return NULL;
    }
    const size_t cap = (size_t)num - 1u;
    size_t n = 0;
    while (n < cap && ctx->next[n] != '\0') {
        if (ctx->next[n++] == '\n') {
            break;
        }
    }
    memcpy(str, ctx->next, n);
    str[n] = '\0';
    ctx->next += n;
    ++ctx->lineno;
    return str;
}

/* The message for a line inih could not parse (line lineno of text). */
static void malformed(const char *text, int lineno, const char *name, char *err, size_t err_len)
{
    const char *line = text;
    for (int i = 1; i < lineno && line != NULL; ++i) {
        line = strchr(line, '\n');
        line = line != NULL ? line + 1 : NULL;
    }
    if (line != NULL && lineno == 1 && strncmp(line, "\xEF\xBB\xBF", 3) == 0) {
        line += 3; /* UTF-8 byte order mark, skipped by inih */
    }
    while (line != NULL && (*line == ' ' || *line == '\t')) {
        ++line;
    }
    if (line != NULL && *line == '[') {
        const int len = (int)strcspn(line, "\r\n");
        set_err(err, err_len, "%s:%d: section header '%.*s' lacks its closing ']'", name, lineno, len > 64 ? 64 : len,
                line);
        return;
    }
    set_err(err, err_len, "%s:%d: malformed line (expected 'key = value' or '[section]')", name, lineno);
}

int wmr_config_parse(const char *text, const char *name, wmr_params *out, char *err, size_t err_len)
{
    if (check_line_lengths(text, name, err, err_len) != 0) {
        return -EINVAL;
    }
    static parse_ctx ctx_storage; /* large; parsing is not reentrant-critical, see below */
    parse_ctx *ctx = &ctx_storage;
    /* A static context keeps the stack small on the robot; configuration is
     * parsed once, before the loop starts, from one thread. */
    memset(ctx, 0, sizeof *ctx);
    wmr_config_defaults(&ctx->work);
    ctx->next = text;
    /* inih returns the first line in error: a line it could not parse, or
     * the line on_key failed on (err_line), whichever comes first. */
    const int line = ini_parse_stream(read_line, ctx, on_key, ctx);
    if (line != 0 || ctx->failed) {
        if (ctx->failed && (line == 0 || line == ctx->err_line)) {
            set_err(err, err_len, "%s:%d: %s", name, ctx->err_line, ctx->msg);
        } else {
            malformed(text, line, name, err, err_len);
        }
        return -EINVAL;
    }
    if (wmr_config_validate(&ctx->work, name, err, err_len) != 0) {
        return -EINVAL;
    }
    *out = ctx->work;
    return 0;
}

static const char *file_kind(mode_t mode)
{
    if (S_ISFIFO(mode)) {
        return "a FIFO";
    }
    if (S_ISCHR(mode)) {
        return "a character device";
    }
    if (S_ISBLK(mode)) {
        return "a block device";
    }
    if (S_ISSOCK(mode)) {
        return "a socket";
    }
    return "not a file";
}

/* Reads up to cap bytes; returns the count or -errno. */
static ssize_t read_all(int fd, char *buf, size_t cap)
{
    size_t n = 0;
    while (n < cap) {
        const ssize_t r = read(fd, buf + n, cap - n);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r < 0) {
            return -errno;
        }
        if (r == 0) {
            break;
        }
        n += (size_t)r;
    }
    return (ssize_t)n;
}

int wmr_config_load(const char *path, wmr_params *out, char *err, size_t err_len)
{
    /* O_NONBLOCK: a FIFO without a writer must not block the open; it is
     * refused below like any file that is not a regular one. */
    const int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int e = errno;
        set_err(err, err_len, "%s: cannot open configuration: %s", path, strerror(e));
        return e == ENOENT ? -ENOENT : -EIO;
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        const int e = errno;
        (void)close(fd);
        set_err(err, err_len, "%s: cannot stat configuration: %s", path, strerror(e));
        return -EIO;
    }
    if (S_ISDIR(st.st_mode)) {
        (void)close(fd);
        set_err(err, err_len, "%s: is a directory, not a configuration file", path);
        return -EISDIR;
    }
    if (!S_ISREG(st.st_mode)) {
        (void)close(fd);
        set_err(err, err_len, "%s: not a regular file (%s): not a configuration file", path, file_kind(st.st_mode));
        return -EINVAL;
    }
    enum { MAX_CONFIG_BYTES = 1 << 20 };
    static char text[MAX_CONFIG_BYTES + 1];
    const ssize_t got = read_all(fd, text, MAX_CONFIG_BYTES + 1);
    (void)close(fd);
    if (got < 0) {
        set_err(err, err_len, "%s: read error: %s", path, strerror((int)-got));
        return -EIO;
    }
    const size_t n = (size_t)got;
    if (n > MAX_CONFIG_BYTES) {
        set_err(err, err_len, "%s: larger than %d bytes: not a configuration file", path, MAX_CONFIG_BYTES);
        return -EINVAL;
    }
    if (memchr(text, '\0', n) != NULL) {
        set_err(err, err_len, "%s: contains a NUL byte: not a text configuration file", path);
        return -EINVAL;
    }
    text[n] = '\0';
    return wmr_config_parse(text, path, out, err, err_len);
}

static const char *enum_name(const key_def *k, const wmr_params *p)
{
    if (k->type == KEY_SCALING) {
        return wmr_scaling_mode_name(p->control.scaling);
    }
    if (k->type == KEY_PDO_MAPPING) {
        const unsigned char *base = (const unsigned char *)p + k->offset;
        return *base == WMR_PDO_MAPPING_FIXED ? "fixed" : "dynamic";
    }
    return p->drive.mode == WMR_DRIVE_MODE_PROFILE_TORQUE ? "pt" : "cst";
}

static void format_sdo_write(const wmr_sdo_write *w, char *value, size_t len)
{
    if (w->size == 0u) {
        (void)snprintf(value, len, "none");
        return;
    }
    (void)snprintf(value, len, "0x%04X:%02X %u 0x%lX", (unsigned)w->index & 0xFFFFu, (unsigned)w->subindex & 0xFFu,
                   (unsigned)w->size & 7u, (unsigned long)w->value & 0xFFFFFFFFul);
}

int wmr_config_format(const wmr_params *p, char *buf, size_t buf_len)
{
    size_t used = 0;
    const char *section = "";
    for (size_t i = 0; i < KEY_COUNT; ++i) {
        const key_def *k = &KEYS[i];
        const unsigned char *base = (const unsigned char *)p + k->offset;
        char value[64];
        switch (k->type) {
        case KEY_DOUBLE:
        case KEY_WHOLE: {
            double v;
            memcpy(&v, base, sizeof v);
            (void)snprintf(value, sizeof value, "%.17g", v);
            break;
        }
        case KEY_I32: {
            int32_t v;
            memcpy(&v, base, sizeof v);
            (void)snprintf(value, sizeof value, "%ld", (long)v);
            break;
        }
        case KEY_U8: (void)snprintf(value, sizeof value, "%u", (unsigned)*base); break;
        case KEY_U16: {
            uint16_t v;
            memcpy(&v, base, sizeof v);
            (void)snprintf(value, sizeof value, "%u", (unsigned)v);
            break;
        }
        case KEY_SCALING:
        case KEY_DRIVE_MODE:
        case KEY_PDO_MAPPING: (void)snprintf(value, sizeof value, "%s", enum_name(k, p)); break;
        case KEY_SDO_WRITE: {
            wmr_sdo_write w;
            memcpy(&w, base, sizeof w);
            format_sdo_write(&w, value, sizeof value);
            break;
        }
        }
        const int head = strcmp(section, k->section) != 0;
        const int n =
            snprintf(buf + used, used < buf_len ? buf_len - used : 0u, "%s%s%s%s%s = %s\n", head && i > 0 ? "\n" : "",
                     head ? "[" : "", head ? k->section : "", head ? "]\n" : "", k->key, value);
        if (n < 0) {
            return -EINVAL;
        }
        used += (size_t)n;
        section = k->section;
    }
    if (used >= buf_len) {
        return -ENOSPC;
    }
    return (int)used;
}
