/*
 * Plan files: the one definition of the format, written by the offline
 * planner (tools/planner) and read by the firmware. docs/plan-format.md gives
 * the byte layout; this header is the contract.
 *
 * A plan samples a path on a uniform grid of the body-centre arc length s
 * (sample k at s = k * ds_m). Per sample it stores the body's pose and its
 * first and second derivatives with respect to s, the nominal time law, the
 * time-optimal speed profile, the path-parameterised inverse
 * dynamics of each drive,
 *
 *     tau_i(s, sdot, sddot) = a_i(s) sddot + b_i(s) sdot^2 + c_i(s) sdot + d_i(s)   [N m, motor]
 *
 * valid for sdot >= 0 (forward travel along the path), the bound the
 * contacts (grip, normal forces) put on the progress rate of each profile and
 * which limit binds. From these the firmware evaluates the reference and the
 * feed-forward torque of any time scaling without matrix algebra.
 *
 * File layout (all little-endian, IEEE-754 binary64 doubles, no padding):
 *   wmr_plan_header (WMR_PLAN_HEADER_BYTES)
 *   sample_count x wmr_plan_sample (WMR_PLAN_SAMPLE_BYTES each)
 *   uint32 CRC-32 (IEEE 802.3, reflected, as zlib's crc32) of all bytes before it
 */
#ifndef WMR_PLAN_H
#define WMR_PLAN_H

#include <stddef.h>
#include <stdint.h>

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_PLAN_MAGIC       "WMRPLAN\x1a" /* 8 bytes, no NUL stored */
#define WMR_PLAN_VERSION     2u            /* 2: contact rates and binding limits (docs/plan-format.md) */
#define WMR_PLAN_MAX_SAMPLES 2000000u
#define WMR_PLAN_MIN_SAMPLES 2u

/* wmr_plan_header.flags */
#define WMR_PLAN_FLAG_HAS_OPTIMAL 0x1u /* sdot_opt_m_s is filled in */

/* The largest progress rate a plan stores: a sample no contact limit binds. */
#define WMR_PLAN_RATE_CAP 1e3

/* Which limit binds at a sample (wmr_plan_sample.limit_nominal,
 * limit_optimal): code = 4 x kind + where, where the wheel (0 right, 1 left)
 * or for WMR_LIMIT_NORMAL the contact (0 right wheel, 1 left wheel, 2 front
 * caster, 3 rear caster); 0 for the kinds without a place. docs/model.md,
 * "Contacts". */
typedef enum wmr_limit_kind {
    WMR_LIMIT_NONE = 0,       /* nothing binds (the rate cap; the end of the path) */
    WMR_LIMIT_SPEED_CAP = 1,  /* [control] max_speed_m_s */
    WMR_LIMIT_ACCEL_CAP = 2,  /* [control] max_accel_m_s2 */
    WMR_LIMIT_CURRENT = 3,    /* the drive's current limit tau_min / tau_max */
    WMR_LIMIT_MOTOR_LINE = 4, /* the motor's torque-speed line */
    WMR_LIMIT_GRIP = 5,       /* the driven wheel's friction on the floor */
    WMR_LIMIT_NORMAL = 6,     /* the least normal force of a contact */
    WMR_LIMIT_AHEAD = 7,      /* time-optimal: braking for a limit further on */
} wmr_limit_kind;
#define WMR_LIMIT_KINDS             8u
#define WMR_LIMIT_CODE(kind, where) (4u * (kind) + (where)) /* both unsigned */
#define WMR_LIMIT_CODE_MAX          (4u * WMR_LIMIT_KINDS - 1u)

typedef struct wmr_plan_header {
    char magic[8];             /* WMR_PLAN_MAGIC */
    uint32_t version;          /* WMR_PLAN_VERSION */
    uint32_t flags;            /* WMR_PLAN_FLAG_* ; unknown bits are an error */
    uint64_t model_hash;       /* wmr_model_hash() of the configuration it was made for */
    uint32_t sample_count;     /* samples that follow, in [WMR_PLAN_MIN_SAMPLES, WMR_PLAN_MAX_SAMPLES] */
    uint32_t reserved;         /* 0 */
    double ds_m;               /* grid spacing in s, > 0 */
    double length_m;           /* (sample_count - 1) * ds_m */
    double duration_nominal_s; /* T of the nominal time law */
    double eta_paper;          /* constant eta of the paper's rule (4-7): sqrt of the min eta^2 */
    double eta_exact;          /* largest constant eta keeping every sample inside the limits */
    double duration_optimal_s; /* time-optimal duration, 0 without WMR_PLAN_FLAG_HAS_OPTIMAL */
    double tau_max_nm;         /* the limits the plan was made for */
    double tau_min_nm;
    double start_pose[3]; /* x_m, y_m, theta_rad in F */
    double goal_pose[3];
    double contact_decel_1_s; /* the fall slope of the progress rate the contact rates reserve (>= 0):
                                 the firmware's [control] rate_decel_1_s must not exceed it */
} wmr_plan_header;

typedef struct wmr_plan_sample {
    double s_m;                      /* arc length of the body centre, = k * ds_m */
    double x_m, y_m, theta_rad;      /* body pose in F */
    double dx_ds, dy_ds;             /* d(x, y)/ds [-] (unit vector (-sin th, cos th)) */
    double dtheta_ds_1_m;            /* curvature kappa [1/m] */
    double d2x_ds2_1_m, d2y_ds2_1_m; /* second derivatives of the position [1/m] */
    double d2theta_ds2_1_m2;         /* d kappa / ds [1/m^2] */
    double t_nominal_s;              /* nominal time at which the path reaches s (strictly increasing) */
    double sdot_nominal_m_s;         /* nominal speed at s */
    double sddot_nominal_m_s2;       /* nominal acceleration at s */
    double sdot_opt_m_s;             /* time-optimal speed at s (0 if not computed) */
    double a_nm_s2_m[WMR_WHEELS];    /* inverse dynamics coefficient of sddot [N m s^2/m] */
    double b_nm_s2_m2[WMR_WHEELS];   /* coefficient of sdot^2 [N m s^2/m^2] */
    double c_nm_s_m[WMR_WHEELS];     /* coefficient of sdot [N m s/m] */
    double d_nm[WMR_WHEELS];         /* constant part [N m] */
    /* The contacts' bound on the progress rate lambda at this sample (grip of
     * the driven wheels, least normal force: docs/model.md, "Contacts"): the
     * largest lambda with sdot = lambda V, sddot = lambda^2 A (rate constant)
     * and sddot = lambda^2 A - contact_decel_1_s lambda V (rate falling)
     * keeping every contact row, for the profile's V, A; <= WMR_PLAN_RATE_CAP. */
    double contact_rate_nominal; /* profile: the nominal time law */
    double contact_rate_optimal; /* profile: sdot_opt_m_s (both stage accelerations); the cap without it */
    double limit_nominal;        /* WMR_LIMIT_CODE of the limit that bounds lambda here on the nominal law */
    double limit_optimal;        /* WMR_LIMIT_CODE of the limit that bounds the time-optimal stage from here */
} wmr_plan_sample;

#define WMR_PLAN_HEADER_DOUBLES 15u
#define WMR_PLAN_HEADER_BYTES   (8u + 4u + 4u + 8u + 4u + 4u + 8u * WMR_PLAN_HEADER_DOUBLES)
#define WMR_PLAN_SAMPLE_DOUBLES 26u
#define WMR_PLAN_SAMPLE_BYTES   (8u * WMR_PLAN_SAMPLE_DOUBLES)

/* A loaded plan. samples points at caller-owned storage (no heap in the
 * loader). */
typedef struct wmr_plan {
    wmr_plan_header header;
    const wmr_plan_sample *samples;
} wmr_plan;

/* Bytes of a serialised plan of n samples: 152 + 208 n + 4 (exact in size_t
 * for n <= WMR_PLAN_MAX_SAMPLES on 32-bit hosts too). O(1). */
size_t wmr_plan_file_size(uint32_t sample_count);

/* CRC-32 (IEEE) of len bytes, continuing from crc (start with 0). */
uint32_t wmr_crc32(uint32_t crc, const void *data, size_t len);

/* Zero *header and set magic and version: the start of every header a
 * writer fills in. O(1). */
void wmr_plan_header_init(wmr_plan_header *header);

/* Serialise header + samples into buf (at least wmr_plan_file_size() bytes).
 * Returns the bytes written, or -ENOSPC (buf_len too small) / -EINVAL (NULL
 * pointer, sample_count outside [WMR_PLAN_MIN_SAMPLES, WMR_PLAN_MAX_SAMPLES],
 * ds_m not finite and > 0, unknown flags, reserved != 0). The writer always
 * writes WMR_PLAN_MAGIC and WMR_PLAN_VERSION, sets length_m =
 * (sample_count - 1) * ds_m and appends the CRC; the caller fills the rest
 * (the writer does not run the parser's value checks: parse the result to
 * check it). O(n), no allocation. */
long wmr_plan_serialize(const wmr_plan_header *header, const wmr_plan_sample *samples, uint8_t *buf, size_t buf_len);

/* Check and decode only the header (the first WMR_PLAN_HEADER_BYTES of buf):
 * length, magic, version, flags, reserved and the sample_count range; no CRC
 * and no value checks (the file is not validated: use wmr_plan_parse). For a
 * loader that must learn sample_count before it allocates storage. Same codes
 * and messages as wmr_plan_parse; *out untouched on error. O(1). */
int wmr_plan_peek_header(const uint8_t *buf, size_t len, const char *name, wmr_plan_header *out, char *err,
                         size_t err_len);

/* Validate and decode a serialised plan. storage must hold at least
 * header.sample_count samples (capacity given in samples). expect, if not
 * NULL, is the configuration the plan must have been made for (hash and
 * torque limits). name is used in messages. On success returns 0 and fills
 * *out (samples -> storage); on error returns a negative errno-style code,
 * writes one message naming the file, the field and the value into err, and
 * leaves *out untouched. Codes: -EBADMSG (magic, CRC, a field's value),
 * -EPROTO (unsupported version), -ENODATA (truncated), -E2BIG (more samples
 * than storage or WMR_PLAN_MAX_SAMPLES), -ESTALE (made for another
 * configuration), -EINVAL (NULL buf/storage/out). Checked in this order:
 * length >= header, magic, version, flags, reserved, sample_count (range,
 * capacity), exact length (short: -ENODATA, long: -EBADMSG), CRC, header
 * values, each sample, then expect. storage may be partly written on a
 * failing sample check. name NULL means "<plan>". O(n), no allocation. */
int wmr_plan_parse(const uint8_t *buf, size_t len, const wmr_params *expect, const char *name, wmr_plan_sample *storage,
                   size_t capacity, wmr_plan *out, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif /* WMR_PLAN_H */
