/* CiA 402 master: boot, SDO configuration, power state machine, cyclic PDOs,
 * heartbeat consumer, fault handling. Pure: see wmr/cia402_master.h. */
#include "wmr/cia402_master.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define NS_PER_MS 1000000LL

static const char *const phase_names[] = {
    "init", "boot", "enabling", "operational", "quick-stop", "fault", "stopping", "stopped", "failed",
};

const char *wmr_master_phase_name(wmr_master_phase p)
{
    const unsigned i = (unsigned)p;
    return i < sizeof phase_names / sizeof phase_names[0] ? phase_names[i] : "?";
}

static void set_text(char *buf, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void set_text(char *buf, size_t len, const char *fmt, ...)
{
    va_list ap;
    if (buf == NULL || len == 0) {
        return;
    }
    va_start(ap, fmt);
    (void)vsnprintf(buf, len, fmt, ap);
    va_end(ap);
}

static int send_frame(wmr_cia402_master *m, const wmr_can_frame *f)
{
    const int rc = m->send(m->send_ctx, f);
    if (rc < 0) {
        ++m->tx_failed;
    } else {
        ++m->tx_frames;
    }
    return rc;
}

static void fail(wmr_cia402_master *m, int err, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void fail(wmr_cia402_master *m, int err, const char *fmt, ...)
{
    va_list ap;
    if (m->phase == WMR_MASTER_FAILED) {
        return; /* keep the first reason */
    }
    m->phase = WMR_MASTER_FAILED;
    m->error = err;
    va_start(ap, fmt);
    (void)vsnprintf(m->error_text, sizeof m->error_text, fmt, ap);
    va_end(ap);
}

static int cyclic_phase(wmr_master_phase p)
{
    return p == WMR_MASTER_ENABLING || p == WMR_MASTER_OPERATIONAL || p == WMR_MASTER_QUICK_STOP ||
           p == WMR_MASTER_FAULT || p == WMR_MASTER_STOPPING;
}

/* Latch a fault. The first one's text is kept; ENABLING, OPERATIONAL and
 * QUICK_STOP go to FAULT (both drives quick stop from the next command). */
static void raise_fault(wmr_cia402_master *m, uint8_t drive_mask, uint32_t flags, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void raise_fault(wmr_cia402_master *m, uint8_t drive_mask, uint32_t flags, const char *fmt, ...)
{
    const uint32_t before = m->fault_flags;
    m->fault_flags |= flags;
    m->fault_drive_mask |= drive_mask;
    if (before == 0 && m->error_text[0] == '\0') {
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(m->error_text, sizeof m->error_text, fmt, ap);
        va_end(ap);
    }
    if (m->phase == WMR_MASTER_ENABLING || m->phase == WMR_MASTER_OPERATIONAL || m->phase == WMR_MASTER_QUICK_STOP) {
        m->phase = WMR_MASTER_FAULT;
        if (m->error == 0) {
            m->error = -EIO;
        }
    }
}

static int32_t s32_from_u32(uint32_t v)
{
    return (v <= 0x7FFFFFFFu) ? (int32_t)v : (int32_t)(v - 0x80000000u) - 0x7FFFFFFF - 1;
}

/* v * sign, wrapping like the encoder does (no overflow on INT32_MIN). */
static int32_t apply_sign(int32_t v, int32_t sign)
{
    return sign < 0 ? s32_from_u32(0u - (uint32_t)v) : v;
}

int16_t wmr_cia402_torque_permille(double torque_nm, double rated_torque_nm, int32_t sign)
{
    double pm;
    if (!isfinite(torque_nm) || !isfinite(rated_torque_nm) || !(rated_torque_nm > 0.0)) {
        return 0;
    }
    pm = torque_nm * (double)sign / rated_torque_nm * 1000.0;
    if (pm >= 32767.0) {
        return INT16_MAX;
    }
    if (pm <= -32768.0) {
        return INT16_MIN;
    }
    return (int16_t)lround(pm);
}

/* The master heartbeat and the drives' reaction to its loss (docs/can.md,
 * "Master heartbeat"). */
static int check_watchdog(const wmr_drive *d, char *err, size_t err_len)
{
    unsigned i;
    if (d->master_node_id < WMR_CANOPEN_NODE_MIN || d->master_node_id > WMR_CANOPEN_NODE_MAX) {
        set_text(err, err_len, "cia402: [drive] master_node_id is %u, must be 1..127", (unsigned)d->master_node_id);
        return -EINVAL;
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        if (d->master_node_id == d->node_id[i]) {
            set_text(err, err_len,
                     "cia402: [drive] master_node_id %u is also node_id_%s (wheel %u): the master's heartbeat "
                     "0x%03X would be that drive's",
                     (unsigned)d->master_node_id, i == 0 ? "right" : "left", i,
                     (unsigned)(WMR_COB_HEARTBEAT + d->master_node_id));
            return -EINVAL;
        }
        if (d->abort_connection[i] < 0 || d->abort_connection[i] > 3) {
            set_text(err, err_len, "cia402: [drive] 0x6007 abort_connection of wheel %u is %ld, must be 0..3", i,
                     (long)d->abort_connection[i]);
            return -EINVAL;
        }
    }
    if (d->rpdo_timeout_ms == 0) {
        set_text(err, err_len, "cia402: [drive] rpdo_timeout_ms is 0, must be 1..65535 (0x1400:05 of each drive)");
        return -EINVAL;
    }
    if (d->master_heartbeat_ms == 0 || d->master_heartbeat_timeout_ms <= d->master_heartbeat_ms) {
        set_text(err, err_len,
                 "cia402: [drive] master_heartbeat_ms is %u, master_heartbeat_timeout_ms %u: need 0 < period < timeout",
                 (unsigned)d->master_heartbeat_ms, (unsigned)d->master_heartbeat_timeout_ms);
        return -EINVAL;
    }
    return 0;
}

static const char *wheel_name(unsigned i)
{
    return i == 0 ? "right" : "left";
}

/* The per-node drive description (docs/can.md, "Drive description") and the
 * loop's torque range the rated torque read at boot is checked against. */
static int check_description(const wmr_params *params, char *err, size_t err_len)
{
    const wmr_drive *d = &params->drive;
    const double tmax = params->robot.tau_max_nm;
    const double tmin = params->robot.tau_min_nm;
    unsigned i;
    unsigned k;
    if (!isfinite(tmax) || !isfinite(tmin) || !(fmax(fabs(tmax), fabs(tmin)) > 0.0) ||
        fmax(fabs(tmax), fabs(tmin)) > 1.0e6) {
        set_text(err, err_len,
                 "cia402: [robot] tau_max_nm %g, tau_min_nm %g: the loop's largest torque must be "
                 "finite, > 0 and <= 1e6 N m",
                 tmax, tmin);
        return -EINVAL;
    }
    if (d->encoder_counts_per_rev < 1) {
        set_text(err, err_len, "cia402: [drive] encoder_counts_per_rev is %ld, must be >= 1",
                 (long)d->encoder_counts_per_rev);
        return -EINVAL;
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        if (d->drive_counts_per_rev[i] != 0 &&
            (d->drive_counts_per_rev[i] < 4 || d->drive_counts_per_rev[i] > (1 << 24))) {
            set_text(err, err_len, "cia402: [drive] encoder_counts_per_rev_%s is %ld, must be 0 or 4..2^24",
                     wheel_name(i), (long)d->drive_counts_per_rev[i]);
            return -EINVAL;
        }
        if (d->pdo_mapping[i] != WMR_PDO_MAPPING_DYNAMIC && d->pdo_mapping[i] != WMR_PDO_MAPPING_FIXED) {
            set_text(err, err_len, "cia402: [drive] pdo_mapping_%s is %u, must be dynamic (0) or fixed (1)",
                     wheel_name(i), (unsigned)d->pdo_mapping[i]);
            return -EINVAL;
        }
        for (k = 0; k < WMR_SDO_WRITES_MAX; ++k) {
            const wmr_sdo_write *w = &d->sdo_write[i][k];
            const char *reserved = wmr_sdo_index_reserved(w->index);
            if (w->size == 0u) {
                continue;
            }
            if (w->size != 1u && w->size != 2u && w->size != 4u) {
                set_text(err, err_len, "cia402: [drive] sdo_write_%s_%u: size %u, must be 1, 2 or 4", wheel_name(i),
                         k + 1u, (unsigned)w->size);
                return -EINVAL;
            }
            if (reserved != NULL) {
                set_text(err, err_len, "cia402: [drive] sdo_write_%s_%u: 0x%04X is %s", wheel_name(i), k + 1u,
                         (unsigned)w->index, reserved);
                return -EINVAL;
            }
        }
    }
    return 0;
}

/* The k-th thing a drive may lack of its watchdog on the master ([drive]
 * description keys, docs/can.md "Master heartbeat"), with its consequence;
 * NULL when it does not lack it. */
static const char *watchdog_gap(const wmr_cia402_drive *d, unsigned k)
{
    switch (k) {
    case 0:
        return !d->watchdog_objects ? "lacks 0x1016/0x6007 ([drive] watchdog_objects = 0): it keeps its last torque "
                                      "if the controller dies"
                                    : NULL;
    case 1:
        return d->watchdog_objects && d->abort_connection == 0
                   ? "has 0x6007 = 0 (no action): it keeps its last torque if the controller dies"
                   : NULL;
    case 2:
        return !d->rpdo_deadline ? "lacks the RPDO deadline 0x1400:05 ([drive] rpdo_deadline = 0): RPDOs that "
                                   "stop while the heartbeat goes on leave it on its last torque"
                                 : NULL;
    case 3:
        return !d->sync_watch ? "lacks 0x1006 ([drive] sync_watch = 0): a SYNC that stops while the heartbeat goes "
                                "on leaves it on its last torque"
                              : NULL;
    default: return NULL;
    }
}

static void watchdog_warning(wmr_cia402_master *m)
{
    unsigned i;
    unsigned k;
    size_t used = 0;
    m->warning_text[0] = '\0';
    for (i = 0; i < WMR_WHEELS; ++i) {
        for (k = 0; k < 4u; ++k) {
            const char *what = watchdog_gap(&m->drive[i], k);
            if (what != NULL && used < sizeof m->warning_text) {
                const int n = snprintf(m->warning_text + used, sizeof m->warning_text - used, "%snode %u %s",
                                       used ? "; " : "", (unsigned)m->drive[i].node_id, what);
                used += n > 0 ? (size_t)n : 0u;
            }
        }
    }
}

int wmr_cia402_master_heartbeat(wmr_cia402_master *m, int64_t now_ns)
{
    wmr_can_frame f;
    int rc;
    if (!m->heartbeat_running || now_ns < m->next_heartbeat_ns) {
        return 0;
    }
    /* on time: keep the grid; late (a stall): restart the period, no burst */
    m->next_heartbeat_ns += m->master_heartbeat_ns;
    if (m->next_heartbeat_ns <= now_ns) {
        m->next_heartbeat_ns = now_ns + m->master_heartbeat_ns;
    }
    wmr_heartbeat_encode(&f, m->master_node_id, WMR_NMT_STATE_OPERATIONAL);
    rc = send_frame(m, &f);
    if (rc < 0) {
        return rc;
    }
    ++m->heartbeats_sent;
    m->last_heartbeat_ns = now_ns;
    return 1;
}

/* 0x60C2 interpolation time period (CiA 402): value u8 x 10^index s = period_us.
 * Whole ms where it fits (index -3), else the coarsest exact unit, else the
 * nearest value at the finest unit that fits (docs/can.md, "The drive does what it was told"). */
static void ip_period(uint32_t period_us, uint8_t *value, int8_t *index)
{
    static const uint32_t unit_us[] = {1000u, 100u, 10u, 1u}; /* index -3 .. -6 */
    unsigned k;
    for (k = 0; k < 4u; ++k) {
        if (period_us % unit_us[k] == 0u && period_us / unit_us[k] <= 255u) {
            *value = (uint8_t)(period_us / unit_us[k]);
            *index = (int8_t)(-3 - (int)k);
            return;
        }
    }
    for (k = 4u; k-- > 0u;) {
        const uint32_t v = (period_us + unit_us[k] / 2u) / unit_us[k];
        if (v <= 255u) {
            *value = (uint8_t)v;
            *index = (int8_t)(-3 - (int)k);
            return;
        }
    }
    *value = 255u; /* longer than 255 ms: not reached, rate_hz >= 10 */
    *index = -3;
}

int wmr_cia402_master_init(wmr_cia402_master *m, const wmr_params *params, wmr_can_send_fn send, void *send_ctx,
                           char *err, size_t err_len)
{
    const wmr_drive *d = &params->drive;
    unsigned i;
    if (send == NULL) {
        set_text(err, err_len, "cia402: no send callback");
        return -EINVAL;
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        if (d->node_id[i] < WMR_CANOPEN_NODE_MIN || d->node_id[i] > WMR_CANOPEN_NODE_MAX) {
            set_text(err, err_len, "cia402: [drive] node id of wheel %u is %u, must be 1..127", i,
                     (unsigned)d->node_id[i]);
            return -EINVAL;
        }
        if (d->motor_sign[i] != 1 && d->motor_sign[i] != -1) {
            set_text(err, err_len, "cia402: [drive] motor_sign of wheel %u is %d, must be +1 or -1", i,
                     (int)d->motor_sign[i]);
            return -EINVAL;
        }
    }
    if (d->node_id[0] == d->node_id[1]) {
        set_text(err, err_len, "cia402: [drive] both wheels have node id %u", (unsigned)d->node_id[0]);
        return -EINVAL;
    }
    if (d->mode != WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE && d->mode != WMR_DRIVE_MODE_PROFILE_TORQUE) {
        set_text(err, err_len, "cia402: [drive] mode is %d, must be 10 (cst) or 4 (pt)", (int)d->mode);
        return -EINVAL;
    }
    if (check_description(params, err, err_len) < 0) {
        return -EINVAL;
    }
    if (d->tpdo_timeout_cycles == 0) {
        set_text(err, err_len, "cia402: [drive] tpdo_timeout_cycles is 0, must be >= 1");
        return -EINVAL;
    }
    if (check_watchdog(d, err, err_len) < 0) {
        return -EINVAL;
    }
    if (!isfinite(params->loop.rate_hz) || params->loop.rate_hz < 1.0 || params->loop.rate_hz > 1.0e6) {
        set_text(err, err_len, "cia402: [loop] rate_hz is %g, must be 1..1e6 (0x1006 is the period in us)",
                 params->loop.rate_hz);
        return -EINVAL;
    }
    if (d->follow_timeout_cycles == 0) {
        set_text(err, err_len, "cia402: [drive] follow_timeout_cycles is 0, must be >= 1");
        return -EINVAL;
    }
    memset(m, 0, sizeof *m);
    m->period_us = (uint32_t)lround(1.0e6 / params->loop.rate_hz);
    ip_period(m->period_us, &m->ip_period_value, &m->ip_period_index);
    m->follow_timeout_cycles = d->follow_timeout_cycles;
    memcpy(m->boot_emcy_allow, d->boot_emcy_allow, sizeof m->boot_emcy_allow);
    m->phase = WMR_MASTER_INIT;
    m->timeouts.bootup_ns = 2000 * NS_PER_MS;
    m->timeouts.sdo_ns = 500 * NS_PER_MS;
    m->timeouts.sdo_tries = 3;
    m->timeouts.enable_cycles = 500;
    m->timeouts.stop_cycles = 100;
    m->timeouts.fault_resets = 2;
    m->timeouts.boot_restarts = 3;
    m->mode = d->mode;
    m->heartbeat_ms = d->heartbeat_ms;
    m->heartbeat_timeout_ns = (int64_t)d->heartbeat_timeout_ms * NS_PER_MS;
    m->tpdo_timeout_cycles = d->tpdo_timeout_cycles;
    m->loop_counts_per_rev = d->encoder_counts_per_rev;
    m->max_torque_nm = fmax(fabs(params->robot.tau_max_nm), fabs(params->robot.tau_min_nm));
    m->master_node_id = d->master_node_id;
    m->master_heartbeat_ns = (int64_t)d->master_heartbeat_ms * NS_PER_MS;
    m->consumer_timeout_ms = d->master_heartbeat_timeout_ms;
    m->rpdo_timeout_ms = d->rpdo_timeout_ms;
    m->send = send;
    m->send_ctx = send_ctx;
    for (i = 0; i < WMR_WHEELS; ++i) {
        m->drive[i].node_id = d->node_id[i];
        m->drive[i].sign = d->motor_sign[i];
        m->drive[i].watchdog_objects = d->watchdog_objects[i];
        m->drive[i].abort_connection = (int16_t)d->abort_connection[i];
        m->drive[i].rpdo_deadline = d->rpdo_deadline[i];
        m->drive[i].sync_watch = d->sync_watch[i];
        m->drive[i].counts_per_rev =
            d->drive_counts_per_rev[i] != 0 ? d->drive_counts_per_rev[i] : d->encoder_counts_per_rev;
        m->drive[i].pdo_fixed = d->pdo_mapping[i] == WMR_PDO_MAPPING_FIXED;
        memcpy(m->drive[i].sdo_write, d->sdo_write[i], sizeof m->drive[i].sdo_write);
    }
    watchdog_warning(m);
    return 0;
}

int wmr_cia402_master_boot(wmr_cia402_master *m, int64_t now_ns)
{
    wmr_can_frame f;
    unsigned i;
    int rc = 0;
    const wmr_cia402_timeouts keep = m->timeouts;
    wmr_cia402_drive drives[WMR_WHEELS];
    memcpy(drives, m->drive, sizeof drives);
    /* a fresh start: forget every fault and counter of a previous run */
    m->phase = WMR_MASTER_BOOT;
    m->timeouts = keep;
    m->phase_start_ns = now_ns;
    m->phase_cycles = 0;
    m->fault_flags = 0;
    m->fault_drive_mask = 0;
    m->error = 0;
    m->error_text[0] = '\0';
    m->emcy_warning_text[0] = '\0';
    for (i = 0; i < WMR_WHEELS; ++i) {
        memset(&m->drive[i], 0, sizeof m->drive[i]);
        m->drive[i].node_id = drives[i].node_id;
        m->drive[i].sign = drives[i].sign;
        m->drive[i].watchdog_objects = drives[i].watchdog_objects;
        m->drive[i].abort_connection = drives[i].abort_connection;
        m->drive[i].rpdo_deadline = drives[i].rpdo_deadline;
        m->drive[i].sync_watch = drives[i].sync_watch;
        m->drive[i].counts_per_rev = drives[i].counts_per_rev;
        m->drive[i].pdo_fixed = drives[i].pdo_fixed;
        memcpy(m->drive[i].sdo_write, drives[i].sdo_write, sizeof m->drive[i].sdo_write);
    }
    /* the master's heartbeat runs from boot on: a drive's consumer starts at
     * the first one it hears after 0x1016 is written */
    m->heartbeat_running = 1;
    m->next_heartbeat_ns = now_ns;
    {
        const int r = wmr_cia402_master_heartbeat(m, now_ns);
        if (r < 0) {
            rc = r;
        }
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        wmr_nmt_encode(&f, WMR_NMT_RESET_COMMUNICATION, m->drive[i].node_id);
        const int r = send_frame(m, &f);
        if (r < 0 && rc == 0) {
            rc = r;
        }
    }
    return rc;
}

/* ---- SDO configuration script (docs/can.md, "Boot") ---- */
enum {
    STEP_IP_FIRST = 2, /* 0x60C2 steps: CST only */
    STEP_IP_LAST = 5,
    STEP_SYNC_WATCH_FIRST = 6, /* 0x1006 steps: skipped for a drive that lacks it */
    STEP_SYNC_WATCH_LAST = 7,
    STEP_HEARTBEAT = 8, /* 0x1017: from its acknowledgement on the drive produces heartbeats */
    STEP_WATCHDOG_FIRST = 29,
    STEP_WATCHDOG_LAST = 32,
    STEP_RPDO_DEADLINE_FIRST = 33, /* 0x1400:05 steps: skipped for a drive that lacks it */
    STEP_RPDO_DEADLINE_LAST = 34,
    STEP_EXTRA_FIRST = 35, /* the description's extra writes: write, read back, per entry */
    STEP_EXTRA_LAST = STEP_EXTRA_FIRST + 2 * WMR_SDO_WRITES_MAX - 1,
    STEP_MODE_DISPLAY, /* then the drive's own values: 0x6061, 0x6076, 0x6072 */
    STEP_RATED_TORQUE,
    STEP_MAX_TORQUE,
};

/* The mapping the loop needs (docs/can.md, "Drive description"): with a
 * fixed mapping these are read and must match exactly; with a dynamic one
 * they are written. */
typedef struct mapping_entry {
    uint16_t index;
    uint8_t sub;
    uint32_t value;
    const char *what;
} mapping_entry;

static const mapping_entry kMapping[] = {
    {0x1600, 0, 2, "RPDO1 entries"},
    {0x1600, 1, 0x60400010u, "RPDO1 entry 1: controlword 0x6040, 16 bit"},
    {0x1600, 2, 0x60710010u, "RPDO1 entry 2: target torque 0x6071, 16 bit"},
    {0x1A00, 0, 2, "TPDO1 entries"},
    {0x1A00, 1, 0x60410010u, "TPDO1 entry 1: statusword 0x6041, 16 bit"},
    {0x1A00, 2, 0x60640020u, "TPDO1 entry 2: position actual value 0x6064, 32 bit"},
    {0x1A01, 0, 1, "TPDO2 entries"},
    {0x1A01, 1, 0x606C0020u, "TPDO2 entry 1: velocity actual value 0x606C, 32 bit"},
};

static const mapping_entry *mapping_needed(uint16_t index, uint8_t sub)
{
    unsigned k;
    for (k = 0; k < sizeof kMapping / sizeof kMapping[0]; ++k) {
        if (kMapping[k].index == index && kMapping[k].sub == sub) {
            return &kMapping[k];
        }
    }
    return NULL;
}

/* 1: step is a fixed-mapping read (the PDO mapping steps of a drive with
 * pdo_mapping = fixed); *s is that read, or the step is skipped (-1). */
static int fixed_mapping_step(unsigned step, wmr_sdo *s)
{
    /* the dynamic mapping's "sub 0 = count" steps (14, 21, 27) have no read */
    static const struct {
        uint8_t step;
        uint16_t index;
        uint8_t sub;
    } reads[] = {
        {11, 0x1600, 0}, {12, 0x1600, 1}, {13, 0x1600, 2}, {14, 0, 0},      {18, 0x1A00, 0}, {19, 0x1A00, 1},
        {20, 0x1A00, 2}, {21, 0, 0},      {25, 0x1A01, 0}, {26, 0x1A01, 1}, {27, 0, 0},
    };
    unsigned k;
    for (k = 0; k < sizeof reads / sizeof reads[0]; ++k) {
        if (reads[k].step == step) {
            if (reads[k].index == 0) {
                return -1;
            }
            s->kind = WMR_SDO_UPLOAD_REQ;
            s->index = reads[k].index;
            s->subindex = reads[k].sub;
            s->size = 0;
            s->value = 0;
            return 1;
        }
    }
    return 0;
}

/* The description's extra write of step (write, then its read back); -1 for
 * an unused entry. */
static int extra_step(const wmr_cia402_drive *d, unsigned step, wmr_sdo *s)
{
    const wmr_sdo_write *w = &d->sdo_write[(step - STEP_EXTRA_FIRST) / 2u];
    if (w->size == 0u) {
        return -1;
    }
    s->index = w->index;
    s->subindex = w->subindex;
    if ((step - STEP_EXTRA_FIRST) % 2u == 0u) {
        s->size = w->size;
        s->value = w->value;
    } else {
        s->kind = WMR_SDO_UPLOAD_REQ;
    }
    return 1;
}

/* 0x1016:01, heartbeat consumer: producer node id in bits 16..23, time [ms] in 0..15 */
static uint32_t consumer_entry(const wmr_cia402_master *m)
{
    return ((uint32_t)m->master_node_id << 16) | (uint32_t)m->consumer_timeout_ms;
}

/* 1: the entry of the script, -1: skipped for this drive (no watchdog
 * objects; 0x60C2 outside CST), 0: past the end */
static int script_step(const wmr_cia402_master *m, const wmr_cia402_drive *d, unsigned step, wmr_sdo *s)
{
    const uint32_t n = d->node_id;
    memset(s, 0, sizeof *s);
    s->node_id = d->node_id;
    s->kind = WMR_SDO_DOWNLOAD_REQ;
#define W(idx, sub, sz, val)                                                                                           \
    do {                                                                                                               \
        s->index = (idx);                                                                                              \
        s->subindex = (sub);                                                                                           \
        s->size = (sz);                                                                                                \
        s->value = (val);                                                                                              \
    } while (0)
#define R(idx, sub)                                                                                                    \
    do {                                                                                                               \
        s->kind = WMR_SDO_UPLOAD_REQ;                                                                                  \
        s->index = (idx);                                                                                              \
        s->subindex = (sub);                                                                                           \
    } while (0)
    switch (step) {
    case 0: R(0x1000, 0); break; /* device type: profile 402 */
    case 1:
        W(0x6060, 0, 1, (uint32_t)m->mode);
        break; /* modes of operation */
    /* interpolation time period (cyclic synchronous modes): the loop's period */
    case 2: W(0x60C2, 1, 1, m->ip_period_value); break;
    case 3: W(0x60C2, 2, 1, (uint8_t)m->ip_period_index); break;
    case 4: R(0x60C2, 1); break;
    case 5: R(0x60C2, 2); break;
    case 6: W(0x1006, 0, 4, m->period_us); break; /* communication cycle period [us] */
    case 7: R(0x1006, 0); break;
    case 8:
        W(0x1017, 0, 2, m->heartbeat_ms);
        break; /* heartbeat producer time */
    /* RPDO1: controlword + target torque, synchronous */
    case 9: W(0x1400, 1, 4, 0x80000000u | (WMR_COB_RPDO1 + n)); break;
    case 10: W(0x1400, 2, 1, 1); break;
    case 11: W(0x1600, 0, 1, 0); break;
    case 12: W(0x1600, 1, 4, 0x60400010u); break;
    case 13: W(0x1600, 2, 4, 0x60710010u); break;
    case 14: W(0x1600, 0, 1, 2); break;
    case 15: W(0x1400, 1, 4, WMR_COB_RPDO1 + n); break;
    /* TPDO1: statusword + position actual, on every SYNC */
    case 16: W(0x1800, 1, 4, 0x80000000u | (WMR_COB_TPDO1 + n)); break;
    case 17: W(0x1800, 2, 1, 1); break;
    case 18: W(0x1A00, 0, 1, 0); break;
    case 19: W(0x1A00, 1, 4, 0x60410010u); break;
    case 20: W(0x1A00, 2, 4, 0x60640020u); break;
    case 21: W(0x1A00, 0, 1, 2); break;
    case 22: W(0x1800, 1, 4, WMR_COB_TPDO1 + n); break;
    /* TPDO2: velocity actual, on every SYNC */
    case 23: W(0x1801, 1, 4, 0x80000000u | (WMR_COB_TPDO2 + n)); break;
    case 24: W(0x1801, 2, 1, 1); break;
    case 25: W(0x1A01, 0, 1, 0); break;
    case 26: W(0x1A01, 1, 4, 0x606C0020u); break;
    case 27: W(0x1A01, 0, 1, 1); break;
    case 28: W(0x1801, 1, 4, WMR_COB_TPDO2 + n); break;
    /* the drive's watchdog on this master, each read back (docs/can.md, "Master heartbeat") */
    case 29: W(0x1016, 1, 4, consumer_entry(m)); break; /* consumer heartbeat time */
    case 30: R(0x1016, 1); break;
    case 31: W(0x6007, 0, 2, (uint16_t)d->abort_connection); break; /* abort connection option code */
    case 32: R(0x6007, 0); break;
    case 33: W(0x1400, 5, 2, m->rpdo_timeout_ms); break; /* RPDO1 event timer: its deadline [ms] */
    case 34: R(0x1400, 5); break;
    /* modes of operation display, late: a drive may take a while to switch modes */
    case STEP_MODE_DISPLAY: R(0x6061, 0); break;
    case STEP_RATED_TORQUE: R(0x6076, 0); break; /* motor rated torque [mN m]: the scale */
    case STEP_MAX_TORQUE: R(0x6072, 0); break;   /* max torque [per mille of 0x6076] */
    default:
        if (step >= STEP_EXTRA_FIRST && step <= STEP_EXTRA_LAST) {
            return extra_step(d, step, s);
        }
        return 0;
    }
#undef W
#undef R
    if (d->pdo_fixed) {
        const int k = fixed_mapping_step(step, s);
        if (k != 0) {
            return k;
        }
    }
    if (!d->watchdog_objects && step >= STEP_WATCHDOG_FIRST && step <= STEP_WATCHDOG_LAST) {
        return -1;
    }
    if (!d->rpdo_deadline && step >= STEP_RPDO_DEADLINE_FIRST && step <= STEP_RPDO_DEADLINE_LAST) {
        return -1;
    }
    if (!d->sync_watch && step >= STEP_SYNC_WATCH_FIRST && step <= STEP_SYNC_WATCH_LAST) {
        return -1;
    }
    if (m->mode != WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE && step >= STEP_IP_FIRST && step <= STEP_IP_LAST) {
        return -1;
    }
    return 1;
}

/* A read-back: the value (index, sub) must give because the script wrote it
 * (its width in bits), and its name for the message. */
typedef struct readback {
    uint32_t value;
    unsigned bits;
    const char *name;
} readback;

static int written_value(const wmr_cia402_master *m, const wmr_cia402_drive *d, uint16_t index, uint8_t sub,
                         readback *rb)
{
    rb->bits = 32;
    if (index == 0x1016 && sub == 1) {
        rb->value = consumer_entry(m);
        rb->name = "consumer heartbeat time";
    } else if (index == 0x6007 && sub == 0) {
        rb->value = (uint16_t)d->abort_connection;
        rb->bits = 16;
        rb->name = "abort connection option code";
    } else if (index == 0x60C2 && sub == 1) {
        rb->value = m->ip_period_value;
        rb->bits = 8;
        rb->name = "interpolation time period value";
    } else if (index == 0x60C2 && sub == 2) {
        rb->value = (uint8_t)m->ip_period_index;
        rb->bits = 8;
        rb->name = "interpolation time index";
    } else if (index == 0x1006 && sub == 0) {
        rb->value = m->period_us;
        rb->name = "communication cycle period [us]";
    } else if (index == 0x1400 && sub == 5) {
        rb->value = m->rpdo_timeout_ms;
        rb->bits = 16;
        rb->name = "RPDO1 event timer [ms]";
    } else {
        return 0;
    }
    return 1;
}

static void send_request(wmr_cia402_master *m, wmr_cia402_drive *d, const wmr_sdo *s, int64_t now_ns)
{
    wmr_can_frame f;
    wmr_sdo_encode(&f, s, 1);
    d->sdo_pending = 1;
    ++d->sdo_tries;
    d->sdo_sent_ns = now_ns;
    if (send_frame(m, &f) < 0) {
        /* retried by the SDO timeout: fail there with a clear message */
    }
}

/* The request a drive's reply must answer: the reboot check's read of 0x1017,
 * or the script's step. 1, or 0 past the end of the script. */
static int pending_request(const wmr_cia402_master *m, const wmr_cia402_drive *d, wmr_sdo *s)
{
    if (d->reboot_checking) {
        memset(s, 0, sizeof *s);
        s->node_id = d->node_id;
        s->kind = WMR_SDO_UPLOAD_REQ;
        s->index = 0x1017;
        return 1;
    }
    return script_step(m, d, d->sdo_step, s) != 0 ? 1 : 0;
}

static void sdo_send_step(wmr_cia402_master *m, wmr_cia402_drive *d, int64_t now_ns)
{
    wmr_sdo s;
    int k;
    if (d->reboot_checking) {
        (void)pending_request(m, d, &s);
        send_request(m, d, &s, now_ns);
        return;
    }
    while ((k = script_step(m, d, d->sdo_step, &s)) < 0) {
        ++d->sdo_step;
    }
    if (k == 0) {
        d->configured = 1;
        d->sdo_pending = 0;
        return;
    }
    send_request(m, d, &s, now_ns);
}

/* The pending request is given up (a boot-up came): a late reply to it is
 * ignored rather than taken for the next request's. */
static void abandon_pending(const wmr_cia402_master *m, wmr_cia402_drive *d)
{
    wmr_sdo s;
    if (d->sdo_pending && pending_request(m, d, &s) > 0) {
        d->abandoned_valid = 1;
        d->abandoned_index = s.index;
        d->abandoned_sub = s.subindex;
    }
    d->sdo_pending = 0;
    d->sdo_tries = 0;
}

/* A boot-up in the middle of the script: start it again, at most
 * timeouts.boot_restarts times (docs/can.md, "The drive does what it was told"). */
static void restart_script(wmr_cia402_master *m, wmr_cia402_drive *d, int64_t now_ns)
{
    wmr_sdo s;
    if (d->boot_restarts >= m->timeouts.boot_restarts) {
        char at[24] = "at its end";
        if (pending_request(m, d, &s) > 0) {
            set_text(at, sizeof at, "at 0x%04X:%02X", (unsigned)s.index, (unsigned)s.subindex);
        }
        fail(m, -ECONNRESET,
             "node %u: boot-up (0x%03X, 0x00) again during its SDO configuration %s after %u restarts "
             "(limit %u)",
             (unsigned)d->node_id, (unsigned)(WMR_COB_HEARTBEAT + d->node_id), at, (unsigned)d->boot_restarts,
             (unsigned)m->timeouts.boot_restarts);
        return;
    }
    abandon_pending(m, d);
    ++d->boot_restarts;
    d->configured = 0;
    d->sdo_step = 0;
    d->heartbeat_written = 0;
    d->reboot_checking = 0;
    sdo_send_step(m, d, now_ns);
}

/* A 0x00 after 0x1017 was written: a boot-up, or a heartbeat of a node that
 * reports 0x00 until started. Read 0x1017 back: a reset has cleared it. */
static void start_reboot_check(wmr_cia402_master *m, wmr_cia402_drive *d, int64_t now_ns)
{
    abandon_pending(m, d);
    d->configured = 0;
    d->reboot_checking = 1;
    sdo_send_step(m, d, now_ns);
}

static void start_enabling(wmr_cia402_master *m, int64_t now_ns)
{
    wmr_can_frame f;
    unsigned i;
    for (i = 0; i < WMR_WHEELS; ++i) {
        wmr_nmt_encode(&f, WMR_NMT_START, m->drive[i].node_id);
        (void)send_frame(m, &f);
        m->drive[i].heartbeat_ns = now_ns;
        m->drive[i].controlword = WMR_CW_DISABLE_VOLTAGE;
        m->drive[i].tpdo_missing_cycles = 0;
    }
    m->phase = WMR_MASTER_ENABLING;
    m->phase_start_ns = now_ns;
    m->phase_cycles = 0;
}

static void all_configured(wmr_cia402_master *m, int64_t now_ns)
{
    unsigned j;
    for (j = 0; j < WMR_WHEELS; ++j) {
        if (!m->drive[j].configured) {
            return;
        }
    }
    start_enabling(m, now_ns);
}

/* The loop's largest torque in per mille of rated_mnm. */
static double loop_permille(const wmr_cia402_master *m, uint32_t rated_mnm)
{
    return m->max_torque_nm * 1.0e6 / (double)rated_mnm;
}

/* 0x6076 and 0x6072: the scale and the range of the drive (docs/can.md,
 * "Drive description", why these bounds). */
static int check_torque_range(wmr_cia402_master *m, wmr_cia402_drive *d, const wmr_sdo *req, uint32_t value)
{
    if (req->index == 0x6076) {
        d->rated_torque_mnm = value;
        if (value == 0u || loop_permille(m, value) > 32767.0 || loop_permille(m, value) < 100.0) {
            fail(m, -EINVAL,
                 "node %u: 0x6076 motor rated torque is %u mN m: the loop's largest torque %g N m would "
                 "be %.0f per mille of it, must be 100..32767 (int16 target 0x6071, 1 %% resolution)",
                 (unsigned)d->node_id, (unsigned)value, m->max_torque_nm,
                 value == 0u ? HUGE_VAL : loop_permille(m, value));
            return -1;
        }
    } else if (req->index == 0x6072) {
        const double need = loop_permille(m, d->rated_torque_mnm);
        d->max_torque_permille = (uint16_t)(value & 0xFFFFu);
        if ((double)d->max_torque_permille + 0.5 < need) {
            fail(m, -EINVAL,
                 "node %u: 0x6072 max torque is %u per mille of 0x6076 %u mN m, below the loop's largest "
                 "torque %g N m (%.0f per mille): the drive would clip it",
                 (unsigned)d->node_id, (unsigned)d->max_torque_permille, (unsigned)d->rated_torque_mnm,
                 m->max_torque_nm, need);
            return -1;
        }
    }
    return 0;
}

/* What a read tells of the drive description: a fixed mapping's entry, an
 * extra write's read-back, the torque scale and range. 0, or -1 failed. */
static int check_drive_reply(wmr_cia402_master *m, unsigned i, const wmr_sdo *req, const wmr_sdo *s)
{
    wmr_cia402_drive *d = &m->drive[i];
    const mapping_entry *e = mapping_needed(req->index, req->subindex);
    if (req->kind != WMR_SDO_UPLOAD_REQ) {
        return 0;
    }
    if (d->pdo_fixed && e != NULL) {
        const uint32_t got = req->subindex == 0 ? (s->value & 0xFFu) : s->value;
        if (got != e->value) {
            fail(m, -EINVAL, "node %u: fixed PDO mapping 0x%04X:%02X is 0x%08X, the loop needs 0x%08X (%s)",
                 (unsigned)d->node_id, (unsigned)req->index, (unsigned)req->subindex, (unsigned)got, (unsigned)e->value,
                 e->what);
            return -1;
        }
        return 0;
    }
    if (d->sdo_step >= STEP_EXTRA_FIRST && d->sdo_step <= STEP_EXTRA_LAST) {
        const unsigned k = (d->sdo_step - STEP_EXTRA_FIRST) / 2u;
        const wmr_sdo_write *w = &d->sdo_write[k];
        const uint32_t mask = w->size >= 4u ? 0xFFFFFFFFu : ((1u << (8u * w->size)) - 1u);
        if ((s->value & mask) != w->value) {
            fail(m, -EINVAL, "node %u: 0x%04X:%02X reads back 0x%08X after writing 0x%08X ([drive] sdo_write_%s_%u)",
                 (unsigned)d->node_id, (unsigned)req->index, (unsigned)req->subindex, (unsigned)(s->value & mask),
                 (unsigned)w->value, wheel_name(i), k + 1u);
            return -1;
        }
        return 0;
    }
    return check_torque_range(m, d, req, s->value);
}

/* 1: s answers the step sent before the pending one (a late reply to a retry
 * of it). With same_object, only when both steps are on s's object and s is
 * of the previous step's kind, not the pending one's (a write, then its
 * read-back). */
static int late_reply_of_previous(const wmr_cia402_master *m, const wmr_cia402_drive *d, const wmr_sdo *s,
                                  int same_object)
{
    wmr_sdo prev;
    wmr_sdo cur;
    unsigned p = d->sdo_step;
    int k = 0;
    while (p > 0 && (k = script_step(m, d, --p, &prev)) < 0) {
        /* the previous step sent: skip the ones this drive leaves out */
    }
    if (k <= 0 || s->index != prev.index || s->subindex != prev.subindex) {
        return 0;
    }
    if (!same_object) {
        return 1;
    }
    if (script_step(m, d, d->sdo_step, &cur) <= 0 || cur.kind == prev.kind) {
        return 0;
    }
    return (prev.kind == WMR_SDO_DOWNLOAD_REQ && s->kind == WMR_SDO_DOWNLOAD_RESP) ||
           (prev.kind == WMR_SDO_UPLOAD_REQ && s->kind == WMR_SDO_UPLOAD_RESP);
}

static void on_sdo_reply(wmr_cia402_master *m, unsigned i, const wmr_sdo *s, int64_t now_ns)
{
    wmr_cia402_drive *d = &m->drive[i];
    wmr_sdo req;
    readback rb;
    if (m->phase != WMR_MASTER_BOOT || !d->sdo_pending || pending_request(m, d, &req) <= 0) {
        ++m->unknown_frames;
        return;
    }
    if (d->abandoned_valid && s->index == d->abandoned_index && s->subindex == d->abandoned_sub &&
        s->kind == (req.kind == WMR_SDO_UPLOAD_REQ ? WMR_SDO_DOWNLOAD_RESP : WMR_SDO_UPLOAD_RESP)) {
        ++m->unknown_frames; /* the abandoned request's late reply, of the other kind than this one's */
        return;
    }
    if (s->index != req.index || s->subindex != req.subindex) {
        if (d->abandoned_valid && s->index == d->abandoned_index && s->subindex == d->abandoned_sub) {
            ++m->unknown_frames; /* the reply to a request given up at a boot-up */
            return;
        }
        if (late_reply_of_previous(m, d, s, 0)) {
            ++m->unknown_frames; /* a late reply to a retried request of the previous step */
            return;
        }
        fail(m, -EPROTO, "node %u: SDO reply for 0x%04X:%02X, expected 0x%04X:%02X", (unsigned)d->node_id,
             (unsigned)s->index, (unsigned)s->subindex, (unsigned)req.index, (unsigned)req.subindex);
        return;
    }
    if (d->reboot_checking) {
        d->reboot_checking = 0;
        d->sdo_pending = 0;
        d->sdo_tries = 0;
        if (s->kind == WMR_SDO_UPLOAD_RESP && (s->value & 0xFFFFu) == m->heartbeat_ms) {
            /* a heartbeat of 0x00, not a reset: the script goes on; past the
             * write of 0x1017 if that was the one given up for the check (it
             * holds the value: writing it again would start the heartbeat again) */
            if (d->sdo_step == STEP_HEARTBEAT) {
                ++d->sdo_step;
            }
            sdo_send_step(m, d, now_ns);
            all_configured(m, now_ns);
        } else {
            restart_script(m, d, now_ns); /* 0x1017 lost (or refused): the drive was reset */
        }
        return;
    }
    if (s->kind == WMR_SDO_ABORT && d->sdo_step >= STEP_EXTRA_FIRST && d->sdo_step <= STEP_EXTRA_LAST) {
        const unsigned k = (d->sdo_step - STEP_EXTRA_FIRST) / 2u;
        fail(m, -EIO, "node %u: SDO abort 0x%08X on %s 0x%04X:%02X = 0x%08X, [drive] sdo_write_%s_%u",
             (unsigned)d->node_id, (unsigned)s->value, req.kind == WMR_SDO_UPLOAD_REQ ? "read back of" : "write of",
             (unsigned)req.index, (unsigned)req.subindex, (unsigned)d->sdo_write[k].value, wheel_name(i), k + 1u);
        return;
    }
    if (s->kind == WMR_SDO_ABORT) {
        fail(m, -EIO, "node %u: SDO abort 0x%08X on %s 0x%04X:%02X", (unsigned)d->node_id, (unsigned)s->value,
             req.kind == WMR_SDO_UPLOAD_REQ ? "read of" : "write of", (unsigned)req.index, (unsigned)req.subindex);
        return;
    }
    if (!d->reboot_checking && s->kind != WMR_SDO_ABORT && late_reply_of_previous(m, d, s, 1)) {
        ++m->unknown_frames; /* the write's late reply while its read-back is pending (same object) */
        return;
    }
    if ((req.kind == WMR_SDO_DOWNLOAD_REQ && s->kind != WMR_SDO_DOWNLOAD_RESP) ||
        (req.kind == WMR_SDO_UPLOAD_REQ && s->kind != WMR_SDO_UPLOAD_RESP)) {
        fail(m, -EPROTO, "node %u: SDO reply of the wrong kind (%d) to 0x%04X:%02X", (unsigned)d->node_id, (int)s->kind,
             (unsigned)req.index, (unsigned)req.subindex);
        return;
    }
    if (req.index == 0x1000 && (s->value & 0xFFFFu) != 402u) {
        fail(m, -ENODEV, "node %u: 0x1000 device type is 0x%08X, not a CiA 402 drive (low word 402)",
             (unsigned)d->node_id, (unsigned)s->value);
        return;
    }
    if (req.kind == WMR_SDO_UPLOAD_REQ && d->sdo_step < STEP_EXTRA_FIRST &&
        written_value(m, d, req.index, req.subindex, &rb)) {
        const uint32_t got = rb.bits < 32u ? (s->value & ((1u << rb.bits) - 1u)) : s->value;
        if (got != rb.value) {
            fail(m, -EINVAL, "node %u: 0x%04X:%02X %s reads back 0x%08X after writing 0x%08X", (unsigned)d->node_id,
                 (unsigned)req.index, (unsigned)req.subindex, rb.name, (unsigned)got, (unsigned)rb.value);
            return;
        }
    }
    if (req.index == 0x6061) {
        const int got = (int)s32_from_u32((s->value & 0x80u) ? (s->value | 0xFFFFFF00u) : (s->value & 0xFFu));
        if (got != (int)m->mode) {
            fail(m, -EINVAL, "node %u: 0x6061 modes of operation display is %d after writing 0x6060 = %d (%s)",
                 (unsigned)d->node_id, got, (int)m->mode, m->mode == WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE ? "cst" : "pt");
            return;
        }
    }
    if (check_drive_reply(m, i, &req, s) < 0) {
        return;
    }
    if (d->sdo_step == STEP_HEARTBEAT) {
        d->heartbeat_written = 1; /* a 0x00 may now be a heartbeat (docs/can.md, "The drive does what it was told") */
    }
    d->sdo_pending = 0;
    d->sdo_tries = 0;
    ++d->sdo_step;
    sdo_send_step(m, d, now_ns);
    all_configured(m, now_ns);
}

static int drive_of_node(const wmr_cia402_master *m, uint8_t node)
{
    unsigned i;
    for (i = 0; i < WMR_WHEELS; ++i) {
        if (m->drive[i].node_id == node) {
            return (int)i;
        }
    }
    return -1;
}

static void on_heartbeat(wmr_cia402_master *m, unsigned i, wmr_nmt_state st, int64_t now_ns)
{
    wmr_cia402_drive *d = &m->drive[i];
    const uint8_t prev = d->nmt_state;
    d->heartbeat_ns = now_ns;
    d->nmt_state = (uint8_t)st;
    if (m->phase == WMR_MASTER_BOOT) {
        /* docs/can.md, "The drive does what it was told": a 0x00 is a new boot-up when it follows another
         * state or comes before 0x1017 was written (no heartbeat yet); after
         * that it may be the heartbeat of a node that reports 0x00 until
         * started, and the read-back of 0x1017 decides */
        if (st != WMR_NMT_STATE_BOOTUP) {
            return;
        }
        if (!d->booted) {
            d->booted = 1;
            d->sdo_step = 0;
            d->sdo_tries = 0;
            sdo_send_step(m, d, now_ns);
        } else if (prev == (uint8_t)WMR_NMT_STATE_BOOTUP && !d->heartbeat_written && !d->reboot_checking &&
                   d->sdo_pending && d->sdo_step == STEP_HEARTBEAT) {
            /* a 0x00 while 0x1017 is being written: the drive's first heartbeat
             * before its reply (python canopen's LocalNode), or a reset. The
             * script starts again with 0x1017 taken as written: its later 0x00s
             * are told by reading 0x1017 back, and a reset loses nothing */
            restart_script(m, d, now_ns);
            d->heartbeat_written = 1;
        } else if (prev != (uint8_t)WMR_NMT_STATE_BOOTUP || !d->heartbeat_written) {
            restart_script(m, d, now_ns);
        } else if (!d->reboot_checking) {
            start_reboot_check(m, d, now_ns);
        }
        return;
    }
    if (m->phase == WMR_MASTER_OPERATIONAL || m->phase == WMR_MASTER_QUICK_STOP) {
        if (st != WMR_NMT_STATE_OPERATIONAL) {
            raise_fault(m, (uint8_t)(1u << i), WMR_HAL_FAULT_NOT_ENABLED,
                        "node %u: heartbeat reports NMT state 0x%02X, not operational (0x05)", (unsigned)d->node_id,
                        (unsigned)st);
        }
    }
}

/* docs/can.md, "The drive does what it was told": during boot a register without error bits (0x00, or
 * bit 7 manufacturer-specific alone) or a code of [drive] boot_emcy_allow_*
 * is a warning; from enabling on only register 0x00. */
static int emcy_is_warning(const wmr_cia402_master *m, const wmr_emcy *e)
{
    unsigned k;
    if (m->phase != WMR_MASTER_BOOT) {
        return e->error_register == 0u;
    }
    if ((e->error_register & 0x7Fu) == 0u) {
        return 1;
    }
    for (k = 0; k < sizeof m->boot_emcy_allow / sizeof m->boot_emcy_allow[0]; ++k) {
        if (m->boot_emcy_allow[k] != 0u && m->boot_emcy_allow[k] == e->error_code) {
            return 1;
        }
    }
    return 0;
}

void wmr_cia402_master_on_frame(wmr_cia402_master *m, const wmr_can_frame *f, int64_t now_ns, uint64_t rx_stamp_ns)
{
    uint8_t node = 0;
    int i;
    ++m->rx_frames;
    if (f->id & WMR_CAN_ERR_FLAG) {
        wmr_can_error e;
        ++m->error_frames;
        if (wmr_can_error_decode(f, &e) == 0) {
            const uint32_t faults = wmr_can_error_faults(&e);
            if (faults != 0 && cyclic_phase(m->phase)) {
                raise_fault(m, (uint8_t)((1u << WMR_WHEELS) - 1u), faults,
                            "CAN error frame: classes 0x%03X controller 0x%02X (tx errors %u, rx errors %u)",
                            (unsigned)e.classes, (unsigned)e.controller, (unsigned)e.tx_errors, (unsigned)e.rx_errors);
            } else if (faults != 0 && m->phase == WMR_MASTER_BOOT) {
                fail(m, -ENETDOWN, "CAN error frame during boot: classes 0x%03X controller 0x%02X", (unsigned)e.classes,
                     (unsigned)e.controller);
            }
        }
        return;
    }
    if (f->id >= WMR_COB_TPDO1 + 1u && f->id <= WMR_COB_TPDO1 + WMR_CANOPEN_NODE_MAX) {
        wmr_tpdo1 p;
        if (wmr_tpdo1_decode(f, &node, &p) == 0 && (i = drive_of_node(m, node)) >= 0 && cyclic_phase(m->phase)) {
            wmr_cia402_drive *d = &m->drive[i];
            d->statusword = p.statusword;
            d->status_known = 1;
            d->position_counts = p.position_counts;
            d->tpdo1_fresh = 1;
            if (rx_stamp_ns > m->rx_time_ns) {
                m->rx_time_ns = rx_stamp_ns;
            }
            return;
        }
    } else if (f->id >= WMR_COB_TPDO2 + 1u && f->id <= WMR_COB_TPDO2 + WMR_CANOPEN_NODE_MAX) {
        int32_t v;
        if (wmr_tpdo2_decode(f, &node, &v) == 0 && (i = drive_of_node(m, node)) >= 0 && cyclic_phase(m->phase)) {
            m->drive[i].velocity_counts_s = v;
            m->drive[i].tpdo2_fresh = 1;
            if (rx_stamp_ns > m->rx_time_ns) {
                m->rx_time_ns = rx_stamp_ns;
            }
            return;
        }
    } else if (f->id >= WMR_COB_HEARTBEAT + 1u && f->id <= WMR_COB_HEARTBEAT + WMR_CANOPEN_NODE_MAX) {
        wmr_nmt_state st;
        if (wmr_heartbeat_decode(f, &node, &st) == 0 && (i = drive_of_node(m, node)) >= 0) {
            on_heartbeat(m, (unsigned)i, st, now_ns);
            return;
        }
    } else if (f->id >= WMR_COB_SDO_TX + 1u && f->id <= WMR_COB_SDO_TX + WMR_CANOPEN_NODE_MAX) {
        wmr_sdo s;
        int to_server = 0;
        if (wmr_sdo_decode(f, &s, &to_server) == 0 && !to_server && (i = drive_of_node(m, s.node_id)) >= 0) {
            on_sdo_reply(m, (unsigned)i, &s, now_ns);
            return;
        }
    } else if (f->id >= WMR_COB_EMCY + 1u && f->id <= WMR_COB_EMCY + WMR_CANOPEN_NODE_MAX) {
        wmr_emcy e;
        if (wmr_emcy_decode(f, &e) == 0 && (i = drive_of_node(m, e.node_id)) >= 0) {
            if (e.error_code != 0 && emcy_is_warning(m, &e)) {
                ++m->emcy_warnings;
                set_text(m->emcy_warning_text, sizeof m->emcy_warning_text,
                         "node %u: EMCY 0x%04X (error register 0x%02X) during %s: a warning, not a fault",
                         (unsigned)e.node_id, (unsigned)e.error_code, (unsigned)e.error_register,
                         wmr_master_phase_name(m->phase));
            } else if (e.error_code != 0) {
                m->drive[i].emcy_code = e.error_code;
                if (m->phase == WMR_MASTER_BOOT) {
                    fail(m, -EIO, "node %u: EMCY 0x%04X (error register 0x%02X) during boot", (unsigned)e.node_id,
                         (unsigned)e.error_code, (unsigned)e.error_register);
                } else {
                    raise_fault(m, (uint8_t)(1u << (unsigned)i), WMR_HAL_FAULT_EMCY,
                                "node %u: EMCY 0x%04X (error register 0x%02X)", (unsigned)e.node_id,
                                (unsigned)e.error_code, (unsigned)e.error_register);
                }
            }
            return;
        }
    }
    ++m->unknown_frames;
}

int wmr_cia402_master_poll(wmr_cia402_master *m, int64_t now_ns)
{
    (void)wmr_cia402_master_heartbeat(m, now_ns); /* a failed send is counted; the next poll retries */
    if (m->phase == WMR_MASTER_BOOT) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const wmr_cia402_drive *d = &m->drive[i];
            if (!d->booted && now_ns - m->phase_start_ns > m->timeouts.bootup_ns) {
                fail(m, -ETIMEDOUT, "node %u: no boot-up (id 0x%03X) within %lld ms of NMT reset communication",
                     (unsigned)d->node_id, (unsigned)(WMR_COB_HEARTBEAT + d->node_id),
                     (long long)(m->timeouts.bootup_ns / NS_PER_MS));
                break;
            }
            if (d->sdo_pending && now_ns - d->sdo_sent_ns > m->timeouts.sdo_ns) {
                wmr_sdo s;
                if (d->sdo_tries < m->timeouts.sdo_tries) {
                    sdo_send_step(m, &m->drive[i], now_ns); /* try again */
                    continue;
                }
                (void)pending_request(m, d, &s);
                fail(m, -ETIMEDOUT, "node %u: no SDO reply (id 0x%03X) to 0x%04X:%02X within %lld ms, %u tries",
                     (unsigned)d->node_id, (unsigned)(WMR_COB_SDO_TX + d->node_id), (unsigned)s.index,
                     (unsigned)s.subindex, (long long)(m->timeouts.sdo_ns / NS_PER_MS), (unsigned)d->sdo_tries);
                break;
            }
        }
    }
    return m->phase == WMR_MASTER_FAILED ? (m->error != 0 ? m->error : -EIO) : 0;
}

/* 1 when the master resumes after a stop or stall longer than the drives'
 * consumer time: they have reacted by 0x6007, what it was about to send is
 * stale and must never re-enable them (docs/can.md, "Master heartbeat").
 * Latches HEARTBEAT, naming what came late. */
static int stalled(wmr_cia402_master *m, int64_t now_ns, const char *what)
{
    if (!m->heartbeat_running || now_ns - m->last_heartbeat_ns <= (int64_t)m->consumer_timeout_ms * NS_PER_MS) {
        return 0;
    }
    raise_fault(m, (uint8_t)((1u << WMR_WHEELS) - 1u), WMR_HAL_FAULT_HEARTBEAT,
                "master: %s %lld ms after its last heartbeat 0x%03X (drives' consumer time %u ms): stalled or stopped",
                what, (long long)((now_ns - m->last_heartbeat_ns) / NS_PER_MS),
                (unsigned)(WMR_COB_HEARTBEAT + m->master_node_id), (unsigned)m->consumer_timeout_ms);
    return 1;
}

int wmr_cia402_master_sync(wmr_cia402_master *m, int64_t now_ns)
{
    wmr_can_frame f;
    unsigned i;
    if ((m->phase == WMR_MASTER_ENABLING || m->phase == WMR_MASTER_OPERATIONAL) && stalled(m, now_ns, "SYNC")) {
        /* now FAULT: the command is a quick stop RPDO1 to every drive, sent
         * before the heartbeat and SYNC. A synchronous RPDO is applied at SYNC
         * with the data received last, so it replaces a stale one that a stop
         * in the middle of write() let out after the resume. */
        (void)wmr_cia402_master_command(m, NULL, now_ns);
    }
    (void)wmr_cia402_master_heartbeat(m, now_ns); /* before the cycle's SYNC; a failed send is counted */
    if (!cyclic_phase(m->phase)) {
        return -EAGAIN;
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        m->drive[i].tpdo1_fresh = 0;
        m->drive[i].tpdo2_fresh = 0;
    }
    ++m->cycles;
    wmr_sync_encode(&f);
    return send_frame(m, &f);
}

int wmr_cia402_master_cycle_complete(const wmr_cia402_master *m)
{
    unsigned i;
    for (i = 0; i < WMR_WHEELS; ++i) {
        if (!m->drive[i].tpdo1_fresh || !m->drive[i].tpdo2_fresh) {
            return 0;
        }
    }
    return 1;
}

/* CST (CiA 402 cyclic synchronous modes): statusword bit 12 is 1 while the
 * drive follows the command value, 0 while it ignores the target. Profile
 * torque defines no such bit (docs/can.md, "The drive does what it was told"). */
static void check_following(wmr_cia402_master *m, wmr_cia402_drive *d, uint8_t bit)
{
    if (m->mode != WMR_DRIVE_MODE_CYCLIC_SYNC_TORQUE) {
        return;
    }
    if (d->statusword & 0x1000u) {
        d->not_following_cycles = 0;
        return;
    }
    ++d->not_following_cycles;
    if (d->not_following_cycles >= m->follow_timeout_cycles) {
        raise_fault(m, bit, WMR_HAL_FAULT_NOT_FOLLOWING,
                    "node %u: statusword 0x%04X: bit 12 clear (target torque ignored) %u cycles in CST (limit %u)",
                    (unsigned)d->node_id, (unsigned)d->statusword, (unsigned)d->not_following_cycles,
                    (unsigned)m->follow_timeout_cycles);
    }
}

/* The drive's position in the loop's counts (encoder_counts_per_rev): the
 * same number when the drive counts as the loop does; else the drive's
 * position unwrapped (int64) and scaled, then wrapped to int32 as a counter
 * (exact for 2^39 / 2^24 increments, docs/can.md "Drive description"). */
static int32_t loop_position(const wmr_cia402_master *m, wmr_cia402_drive *d)
{
    if (d->counts_per_rev == m->loop_counts_per_rev) {
        return d->position_counts;
    }
    if (!d->position_known) {
        d->position_total_counts = d->position_counts;
        d->position_known = 1;
    } else {
        d->position_total_counts += s32_from_u32((uint32_t)d->position_counts - (uint32_t)d->position_last_counts);
    }
    d->position_last_counts = d->position_counts;
    return s32_from_u32((uint32_t)(uint64_t)(d->position_total_counts * m->loop_counts_per_rev / d->counts_per_rev));
}

static int32_t loop_velocity(const wmr_cia402_master *m, const wmr_cia402_drive *d)
{
    double v;
    if (d->counts_per_rev == m->loop_counts_per_rev) {
        return d->velocity_counts_s;
    }
    v = (double)d->velocity_counts_s * (double)m->loop_counts_per_rev / (double)d->counts_per_rev;
    return v >= 2147483647.0 ? INT32_MAX : v <= -2147483648.0 ? INT32_MIN : (int32_t)lround(v);
}

void wmr_cia402_master_collect(wmr_cia402_master *m, int64_t now_ns, wmr_hal_feedback *fb)
{
    unsigned i;
    const int checking = m->phase == WMR_MASTER_ENABLING || m->phase == WMR_MASTER_OPERATIONAL ||
                         m->phase == WMR_MASTER_QUICK_STOP || m->phase == WMR_MASTER_FAULT;
    int all_enabled = 1;
    memset(fb, 0, sizeof *fb);
    for (i = 0; i < WMR_WHEELS; ++i) {
        wmr_cia402_drive *d = &m->drive[i];
        const uint8_t bit = (uint8_t)(1u << i);
        const wmr_cia402_state st = wmr_cia402_decode_statusword(d->statusword);
        if (d->tpdo1_fresh) {
            d->tpdo_missing_cycles = 0;
            fb->fresh_mask |= bit;
        } else if (checking) {
            ++d->tpdo_missing_cycles;
            if (d->tpdo_missing_cycles >= m->tpdo_timeout_cycles) {
                raise_fault(m, bit, WMR_HAL_FAULT_TPDO_TIMEOUT,
                            "node %u: TPDO1 (id 0x%03X) missing %u cycles (limit %u)", (unsigned)d->node_id,
                            (unsigned)(WMR_COB_TPDO1 + d->node_id), (unsigned)d->tpdo_missing_cycles,
                            (unsigned)m->tpdo_timeout_cycles);
            }
        }
        if (checking && m->heartbeat_timeout_ns > 0 && now_ns - d->heartbeat_ns > m->heartbeat_timeout_ns) {
            raise_fault(m, bit, WMR_HAL_FAULT_HEARTBEAT,
                        "node %u: no heartbeat (id 0x%03X) for %lld ms (limit %lld ms)", (unsigned)d->node_id,
                        (unsigned)(WMR_COB_HEARTBEAT + d->node_id), (long long)((now_ns - d->heartbeat_ns) / NS_PER_MS),
                        (long long)(m->heartbeat_timeout_ns / NS_PER_MS));
        }
        if (checking && d->status_known && d->tpdo1_fresh) {
            if (st == WMR_CIA402_FAULT || st == WMR_CIA402_FAULT_REACTION_ACTIVE) {
                if (m->phase != WMR_MASTER_ENABLING) {
                    raise_fault(m, bit, WMR_HAL_FAULT_DRIVE_FAULT, "node %u: statusword 0x%04X (%s)",
                                (unsigned)d->node_id, (unsigned)d->statusword, wmr_cia402_state_name(st));
                } else if (d->fault_resets >= m->timeouts.fault_resets && d->controlword == WMR_CW_FAULT_RESET) {
                    raise_fault(m, bit, WMR_HAL_FAULT_DRIVE_FAULT,
                                "node %u: statusword 0x%04X (%s) after %u fault resets", (unsigned)d->node_id,
                                (unsigned)d->statusword, wmr_cia402_state_name(st), (unsigned)d->fault_resets);
                }
            } else if (m->phase == WMR_MASTER_OPERATIONAL && st != WMR_CIA402_OPERATION_ENABLED) {
                raise_fault(m, bit, WMR_HAL_FAULT_NOT_ENABLED,
                            "node %u: left Operation enabled: statusword 0x%04X (%s)", (unsigned)d->node_id,
                            (unsigned)d->statusword, wmr_cia402_state_name(st));
            } else if (m->phase == WMR_MASTER_OPERATIONAL) {
                check_following(m, d, bit);
            }
        }
        if (!(d->status_known && d->tpdo1_fresh && st == WMR_CIA402_OPERATION_ENABLED)) {
            all_enabled = 0;
        }
        fb->position_counts[i] = apply_sign(loop_position(m, d), d->sign);
        fb->velocity_counts_s[i] = apply_sign(loop_velocity(m, d), d->sign);
        fb->statusword[i] = d->statusword;
        fb->emcy_code[i] = d->emcy_code;
    }
    fb->velocity_valid = (uint8_t)((m->drive[0].tpdo2_fresh && m->drive[1].tpdo2_fresh) ? 1 : 0);
    if (m->phase == WMR_MASTER_ENABLING) {
        ++m->phase_cycles;
        if (all_enabled) {
            m->phase = WMR_MASTER_OPERATIONAL;
            m->phase_cycles = 0;
        } else if (m->phase_cycles >= m->timeouts.enable_cycles) {
            for (i = 0; i < WMR_WHEELS; ++i) {
                const wmr_cia402_drive *d = &m->drive[i];
                if (wmr_cia402_decode_statusword(d->statusword) != WMR_CIA402_OPERATION_ENABLED || !d->tpdo1_fresh) {
                    raise_fault(m, (uint8_t)(1u << i), WMR_HAL_FAULT_NOT_ENABLED,
                                "node %u: not Operation enabled after %u cycles: statusword 0x%04X (%s)",
                                (unsigned)d->node_id, (unsigned)m->phase_cycles, (unsigned)d->statusword,
                                wmr_cia402_state_name(wmr_cia402_decode_statusword(d->statusword)));
                    break;
                }
            }
        }
    }
    fb->fault_flags = m->fault_flags;
    fb->fault_drive_mask = m->fault_drive_mask;
    fb->rx_time_ns = m->rx_time_ns;
}

/* Controlword that moves a drive from its statusword state towards Operation
 * enabled (CiA 402 transitions 2, 3, 4; 15 fault reset on a rising edge). */
static uint16_t enabling_controlword(wmr_cia402_drive *d, uint32_t max_resets)
{
    switch (wmr_cia402_decode_statusword(d->statusword)) {
    case WMR_CIA402_SWITCH_ON_DISABLED: return WMR_CW_SHUTDOWN;
    case WMR_CIA402_READY_TO_SWITCH_ON: return WMR_CW_SWITCH_ON;
    case WMR_CIA402_SWITCHED_ON:
    case WMR_CIA402_OPERATION_ENABLED: return WMR_CW_ENABLE_OPERATION;
    case WMR_CIA402_QUICK_STOP_ACTIVE: return WMR_CW_DISABLE_VOLTAGE; /* transition 12 to Switch on disabled */
    case WMR_CIA402_FAULT:
        if (d->controlword == WMR_CW_FAULT_RESET || d->fault_resets >= max_resets) {
            return WMR_CW_DISABLE_VOLTAGE; /* bit 7 low again: the next reset is an edge */
        }
        ++d->fault_resets;
        return WMR_CW_FAULT_RESET;
    case WMR_CIA402_NOT_READY:
    case WMR_CIA402_FAULT_REACTION_ACTIVE:
    case WMR_CIA402_UNKNOWN:
    default: return WMR_CW_DISABLE_VOLTAGE;
    }
}

/* Stop sequence: Operation enabled -> Quick stop; Quick stop active and the
 * switched-on states -> Disable voltage; done in Switch on disabled or Fault. */
static uint16_t stopping_controlword(const wmr_cia402_drive *d, int *done)
{
    switch (wmr_cia402_decode_statusword(d->statusword)) {
    case WMR_CIA402_OPERATION_ENABLED: *done = 0; return WMR_CW_QUICK_STOP;
    case WMR_CIA402_QUICK_STOP_ACTIVE:
    case WMR_CIA402_READY_TO_SWITCH_ON:
    case WMR_CIA402_SWITCHED_ON:
    case WMR_CIA402_FAULT_REACTION_ACTIVE:
    case WMR_CIA402_UNKNOWN: *done = 0; return WMR_CW_DISABLE_VOLTAGE;
    case WMR_CIA402_SWITCH_ON_DISABLED:
    case WMR_CIA402_NOT_READY:
    case WMR_CIA402_FAULT:
    default: *done = 1; return WMR_CW_DISABLE_VOLTAGE;
    }
}

void wmr_cia402_master_request_stop(wmr_cia402_master *m, int64_t now_ns)
{
    if (cyclic_phase(m->phase) && m->phase != WMR_MASTER_STOPPING) {
        m->phase = WMR_MASTER_STOPPING;
        m->phase_start_ns = now_ns;
        m->phase_cycles = 0;
    } else if (m->phase == WMR_MASTER_BOOT) {
        m->phase = WMR_MASTER_STOPPED;
    }
}

int wmr_cia402_master_command(wmr_cia402_master *m, const wmr_hal_command *cmd, int64_t now_ns)
{
    wmr_can_frame f;
    wmr_rpdo1 p[WMR_WHEELS];
    unsigned i;
    int rc = 0;
    int all_done = 1;
    if (!cyclic_phase(m->phase)) {
        return -EAGAIN;
    }
    if (m->phase == WMR_MASTER_OPERATIONAL) {
        (void)stalled(m, now_ns, "command");
    }
    if (cmd != NULL && m->phase == WMR_MASTER_OPERATIONAL) {
        for (i = 0; i < WMR_WHEELS; ++i) {
            if (!isfinite(cmd->torque_nm[i])) {
                m->phase = WMR_MASTER_QUICK_STOP;
                if (m->error_text[0] == '\0') {
                    set_text(m->error_text, sizeof m->error_text, "command: torque_nm[%u] is %g: quick stop", i,
                             cmd->torque_nm[i]);
                }
                rc = -EINVAL;
                break;
            }
        }
        if (rc == 0 && cmd->quick_stop) {
            m->phase = WMR_MASTER_QUICK_STOP;
        }
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        wmr_cia402_drive *d = &m->drive[i];
        int done = 1;
        p[i].target_torque_permille = 0;
        switch (m->phase) {
        case WMR_MASTER_ENABLING: p[i].controlword = enabling_controlword(d, m->timeouts.fault_resets); break;
        case WMR_MASTER_OPERATIONAL:
            p[i].controlword = WMR_CW_ENABLE_OPERATION;
            if (cmd != NULL) {
                p[i].target_torque_permille =
                    wmr_cia402_torque_permille(cmd->torque_nm[i], (double)d->rated_torque_mnm / 1000.0, d->sign);
            }
            break;
        case WMR_MASTER_STOPPING:
            p[i].controlword = stopping_controlword(d, &done);
            all_done = all_done && done && d->tpdo1_fresh;
            break;
        case WMR_MASTER_QUICK_STOP:
        case WMR_MASTER_FAULT:
        default: p[i].controlword = WMR_CW_QUICK_STOP; break;
        }
    }
    for (i = 0; i < WMR_WHEELS; ++i) {
        int r;
        m->drive[i].controlword = p[i].controlword;
        wmr_rpdo1_encode(&f, m->drive[i].node_id, &p[i]);
        r = send_frame(m, &f);
        if (r < 0 && rc == 0) {
            rc = r;
        }
    }
    if (m->phase == WMR_MASTER_STOPPING) {
        ++m->phase_cycles;
        if (all_done || m->phase_cycles >= m->timeouts.stop_cycles) {
            for (i = 0; i < WMR_WHEELS; ++i) {
                wmr_nmt_encode(&f, WMR_NMT_ENTER_PREOPERATIONAL, m->drive[i].node_id);
                (void)send_frame(m, &f);
            }
            m->phase = WMR_MASTER_STOPPED;
        }
    }
    return rc;
}
