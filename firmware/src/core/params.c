/* Derived quantities of the configuration and the model hash of plan files. */
#include <errno.h>
#include <string.h>

#include "wmr/params.h"

double wmr_total_mass_kg(const wmr_robot *robot)
{
    return robot->body_mass_kg + robot->load_mass_kg + 2.0 * robot->wheel_mass_kg;
}

double wmr_load_centre_height_m(const wmr_robot *robot)
{
    return robot->com_height_m + 0.5 * robot->body_height_m + 0.5 * robot->load_height_m;
}

static uint64_t fnv1a_double(uint64_t h, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    for (unsigned i = 0; i < 8u; ++i) { /* little-endian byte order on every host */
        h ^= (bits >> (8u * i)) & 0xffu;
        h *= 0x100000001b3ull;
    }
    return h;
}

uint64_t wmr_model_hash(const wmr_robot *robot, const wmr_weights *weights)
{
    const double fields[] = {
        robot->body_height_m,
        robot->load_height_m,
        robot->half_width_m,
        robot->half_length_m,
        robot->caster_y_offset_m,
        robot->wheel_z_offset_m,
        robot->caster_x_offset_m,
        robot->caster_z_offset_m,
        robot->caster_trail_m,
        robot->wheel_radius_m,
        robot->caster_radius_m,
        robot->body_mass_kg,
        robot->wheel_mass_kg,
        robot->load_mass_kg,
        robot->gear_ratio,
        robot->viscous_kg_s,
        robot->coulomb_nm,
        robot->rolling_coeff,
        robot->body_izz_kgm2,
        robot->load_izz_kgm2,
        robot->wheel_spin_kgm2,
        robot->wheel_diam_kgm2,
        robot->tau_max_nm,
        robot->tau_min_nm,
        robot->gravity_m_s2,
        weights->actuator,
        weights->contact,
        robot->com_height_m,
        robot->motor_stall_torque_nm,
        robot->motor_no_load_speed_rad_s,
        robot->friction_coeff,
        robot->friction_margin,
        robot->friction_feedback_share,
        robot->min_normal_force_n,
    };
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; ++i) {
        h = fnv1a_double(h, fields[i]);
    }
    return h;
}

static const char *const SCALING_NAMES[] = {"off", "paper", "online", "time-optimal"};

const char *wmr_scaling_mode_name(wmr_scaling_mode m)
{
    return ((unsigned)m < sizeof SCALING_NAMES / sizeof SCALING_NAMES[0]) ? SCALING_NAMES[m] : "unknown";
}

int wmr_scaling_mode_parse(const char *name, wmr_scaling_mode *out)
{
    for (unsigned i = 0; i < sizeof SCALING_NAMES / sizeof SCALING_NAMES[0]; ++i) {
        if (strcmp(name, SCALING_NAMES[i]) == 0) {
            *out = (wmr_scaling_mode)i;
            return 0;
        }
    }
    return -EINVAL;
}
