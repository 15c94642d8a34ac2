/*
 * CiA 402 master for the two wheel drives: a pure, reactive state machine.
 *
 * It does no I/O and reads no clock (the style of Lely's can_net_t and of
 * libcanard): the caller passes the time in (now_ns, CLOCK_MONOTONIC), feeds
 * received frames in with wmr_cia402_master_on_frame(), and the master sends
 * through the callback given to wmr_cia402_master_init(). The callback must
 * not call back into the master (queue received frames and feed them later).
 * Storage is the caller's (no heap); every function is O(number of drives).
 *
 * Boot (wmr_cia402_master_boot, then frames and wmr_cia402_master_poll):
 *   NMT reset communication to each node; wait for its boot-up (0x700 + id);
 *   SDO configuration (docs/can.md lists every transfer; the mode, 0x60C2 and
 *   0x1006 are read back; each drive's description: a fixed PDO mapping read
 *   and checked instead of written, extra SDO writes each read back, the rated
 *   torque 0x6076 read and used as the scale, 0x6072 checked, docs/can.md
 *   "Drive description"; a new boot-up in the middle restarts it, at most
 *   timeouts.boot_restarts times); NMT start.
 * Cyclic (phases ENABLING .. STOPPING), every control period:
 *   wmr_cia402_master_sync()      sends SYNC (0x080)
 *   ... on_frame() with the TPDOs; cycle_complete() tells when all are in ...
 *   wmr_cia402_master_collect()   closes the cycle's receive window: TPDO and
 *                                 heartbeat timeouts, statusword checks, feedback
 *   wmr_cia402_master_command()   sends each drive's RPDO1 (controlword from the
 *                                 power state machine, target torque)
 * Faults (drive Fault, EMCY, heartbeat or TPDO timeout, bus-off, a drive
 * leaving Operation enabled, in CST a drive whose statusword bit 12 says it
 * ignores the target) latch; an EMCY without error bits is a warning
 * (emcy_warnings, emcy_warning_text; docs/can.md, "The drive does what it was
 * told"). On a fault the master goes to WMR_MASTER_FAULT and sends both
 * drives Quick stop with zero torque until stopped.
 */
#ifndef WMR_CIA402_MASTER_H
#define WMR_CIA402_MASTER_H

#include <stddef.h>
#include <stdint.h>

#include "wmr/canopen.h"
#include "wmr/hal.h"
#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Send one frame. Returns 0, or a negative errno-style code (-ENOBUFS when the
 * queue is full: the frame is dropped and counted, the master carries on). */
typedef int (*wmr_can_send_fn)(void *ctx, const wmr_can_frame *frame);

typedef enum wmr_master_phase {
    WMR_MASTER_INIT = 0,    /* initialised, boot not started */
    WMR_MASTER_BOOT,        /* NMT reset sent; waiting for boot-ups; SDO configuration */
    WMR_MASTER_ENABLING,    /* NMT started; controlwords walk the drives to Operation enabled */
    WMR_MASTER_OPERATIONAL, /* both drives Operation enabled; torques are applied */
    WMR_MASTER_QUICK_STOP,  /* the loop asked for quick stop (or gave a bad command) */
    WMR_MASTER_FAULT,       /* a fault latched: both drives are sent Quick stop */
    WMR_MASTER_STOPPING,    /* wmr_cia402_master_request_stop(): quick stop, disable voltage */
    WMR_MASTER_STOPPED,     /* drives disabled and sent NMT pre-operational */
    WMR_MASTER_FAILED,      /* boot or enable failed; wmr_cia402_master_error() says why */
} wmr_master_phase;

/* Timeouts the configuration does not carry; defaults from
 * wmr_cia402_master_init(), the caller may change them before boot. */
typedef struct wmr_cia402_timeouts {
    int64_t bootup_ns;      /* NMT reset -> boot-up of every drive (default 2 s) */
    int64_t sdo_ns;         /* SDO request -> reply (default 500 ms) */
    uint32_t sdo_tries;     /* sends of one SDO request before the boot fails (default 3);
                                   expedited transfers are idempotent, a late reply to an
                                   earlier try is ignored */
    uint32_t enable_cycles; /* NMT start -> both Operation enabled (default 500) */
    uint32_t stop_cycles;   /* stop request -> both disabled (default 100) */
    uint32_t fault_resets;  /* fault-reset attempts per drive while enabling (default 2) */
    uint32_t boot_restarts; /* script restarts per drive after a new boot-up during it (default 3);
                                   one more boot-up fails the boot (docs/can.md, "The drive does what it was told") */
} wmr_cia402_timeouts;

typedef struct wmr_cia402_drive {
    uint8_t node_id;
    int32_t sign; /* motor_sign: drive positive vs wheel forward */
    uint8_t booted, configured;
    uint8_t sdo_step; /* next entry of the SDO configuration script */
    uint8_t sdo_pending;
    uint8_t sdo_tries; /* sends of the pending request */
    int64_t sdo_sent_ns;
    int64_t heartbeat_ns; /* last heartbeat (or NMT start) */
    uint8_t nmt_state;    /* last heartbeat's state */
    uint16_t statusword;
    uint8_t status_known;
    uint8_t tpdo1_fresh, tpdo2_fresh;
    int32_t position_counts; /* as sent by the drive (before motor_sign) */
    int32_t velocity_counts_s;
    uint32_t tpdo_missing_cycles;
    uint16_t controlword; /* last sent */
    uint32_t fault_resets;
    uint16_t emcy_code;
    uint32_t rated_torque_mnm;    /* read from 0x6076 at boot: the per-mille scale of this drive's target */
    uint16_t max_torque_permille; /* read from 0x6072 at boot (per mille of 0x6076) */
    /* the drive description ([drive], docs/can.md "Drive description") */
    int32_t counts_per_rev;                      /* the drive's encoder increments per motor revolution */
    uint8_t pdo_fixed;                           /* 1: the drive's own PDO mapping, read back and checked */
    wmr_sdo_write sdo_write[WMR_SDO_WRITES_MAX]; /* extra writes after the script's own; size 0 unused */
    /* position in the loop's counts when counts_per_rev differs from the loop's */
    int64_t position_total_counts; /* the drive's position, unwrapped */
    int32_t position_last_counts;
    uint8_t position_known;
    uint8_t watchdog_objects; /* 1: 0x1016:01 and 0x6007 are written and read back at boot */
    int16_t abort_connection; /* 0x6007 written to the drive (CiA 402: 1 fault, 2 disable voltage, 3 quick stop) */
    uint8_t rpdo_deadline;    /* 1: the RPDO1 event timer 0x1400:05 is written and read back at boot */
    uint8_t sync_watch;       /* 1: 0x1006 (the SYNC period the drive watches) is written and read back */
    /* a boot-up during the SDO script (docs/can.md, "The drive does what it was told": vs a 0x00 heartbeat) */
    uint8_t heartbeat_written; /* 1: this run of the script has had 0x1017 acknowledged */
    uint8_t reboot_check_due;  /* 1: a 0x00 after 0x1017 was written: read 0x1017 back before going on */
    uint8_t reboot_checking;   /* 1: the pending request is that read of 0x1017 */
    uint8_t abandoned_valid;   /* 1: abandoned_* is a request of an abandoned run; its late reply is ignored */
    uint16_t abandoned_index;
    uint8_t abandoned_sub;
    uint32_t boot_restarts;        /* script restarts after a boot-up in the middle of it */
    uint32_t not_following_cycles; /* CST: consecutive Operation enabled cycles with statusword bit 12 clear */
} wmr_cia402_drive;

typedef struct wmr_cia402_master {
    wmr_master_phase phase;
    wmr_cia402_timeouts timeouts;
    wmr_cia402_drive drive[WMR_WHEELS];
    wmr_drive_mode mode;
    uint16_t heartbeat_ms;
    int64_t heartbeat_timeout_ns;
    uint32_t tpdo_timeout_cycles;
    int32_t loop_counts_per_rev;    /* [drive] encoder_counts_per_rev: the unit of the feedback */
    double max_torque_nm;           /* the loop's largest torque, max(|tau_max_nm|, |tau_min_nm|) */
    uint32_t period_us;             /* the loop's period, 1e6 / [loop] rate_hz rounded: 0x1006 */
    uint8_t ip_period_value;        /* 0x60C2:01 (CST): ip_period_value x 10^ip_period_index s = the period */
    int8_t ip_period_index;         /* 0x60C2:02, -3 (ms) where the period is whole ms */
    uint32_t follow_timeout_cycles; /* CST: bit 12 clear this many cycles in a row is NOT_FOLLOWING */
    uint16_t boot_emcy_allow[3];    /* EMCY codes a boot lets pass; 0 = unused */
    uint64_t emcy_warnings;         /* EMCY frames taken as warnings (logged, not faults) */
    char emcy_warning_text[160];    /* the last of them, names node, code and error register */
    /* The master's own heartbeat (CiA 301 producer, 0x700 + master_node_id,
     * state operational), which each drive consumes (0x1016:01) so that it
     * stops by 0x6007 when the master dies or hangs (docs/can.md). */
    uint8_t master_node_id;
    int64_t master_heartbeat_ns;  /* producer period */
    int64_t next_heartbeat_ns;    /* when the next one is due */
    uint8_t heartbeat_running;    /* from boot() on */
    uint16_t consumer_timeout_ms; /* 0x1016:01 time written to each drive */
    uint16_t rpdo_timeout_ms;     /* 0x1400:05 RPDO1 event timer (deadline) written to each drive */
    uint64_t heartbeats_sent;
    int64_t last_heartbeat_ns; /* when the last one went out */
    wmr_can_send_fn send;
    void *send_ctx;
    int64_t phase_start_ns;
    uint32_t phase_cycles;
    uint32_t fault_flags; /* WMR_HAL_FAULT_*, latched */
    uint8_t fault_drive_mask;
    uint64_t rx_time_ns; /* kernel stamp of the newest TPDO */
    uint64_t cycles;
    uint64_t tx_frames, tx_failed, rx_frames, unknown_frames, error_frames;
    int error;              /* negative errno of the failure, 0 if none */
    char error_text[192];   /* first fault or failure, names node, object and value */
    char warning_text[512]; /* set by init when a drive lacks a watchdog on the master ("" if none) */
} wmr_cia402_master;

/* Checks the drive configuration (node ids 1..127 and distinct, mode 4 or 10,
 * [loop] rate_hz 1..1e6 (its period in whole us is written to 0x1006 and 0x60C2),
 * the loop's torque limits finite and not zero, encoder counts per revolution
 * (loop's >= 1, each drive's 0 or >= 4), extra SDO writes (size 1, 2, 4; not an
 * object of the script), motor signs +-1, heartbeat settings, the
 * master's node id distinct from the drives', 0x6007 option 0..3) and
 * initialises *m in phase INIT. Returns 0, or -EINVAL with the reason in
 * err (which may be NULL); *m is then unusable. A drive configured without
 * the watchdog objects (watchdog_objects = 0), the RPDO deadline
 * (rpdo_deadline = 0) or 0x1006 (sync_watch = 0) is accepted, with the risk
 * stated in m->warning_text, which the caller must print at every start. */
int wmr_cia402_master_init(wmr_cia402_master *m, const wmr_params *params, wmr_can_send_fn send, void *send_ctx,
                           char *err, size_t err_len);

/* Starts the boot: NMT reset communication to each node. Phase BOOT. */
int wmr_cia402_master_boot(wmr_cia402_master *m, int64_t now_ns);

/* A received frame. now_ns: CLOCK_MONOTONIC at reception (for timeouts);
 * rx_stamp_ns: the kernel's receive timestamp (reported in the feedback).
 * Frames the master does not expect are counted (unknown_frames). */
void wmr_cia402_master_on_frame(wmr_cia402_master *m, const wmr_can_frame *f, int64_t now_ns, uint64_t rx_stamp_ns);

/* Timeouts of the boot phase (boot-up, SDO reply); sends the master's
 * heartbeat when due. Returns 0, or the negative error once the master has
 * FAILED. */
int wmr_cia402_master_poll(wmr_cia402_master *m, int64_t now_ns);

/* Cyclic phases only: opens a cycle and sends SYNC (after the master's
 * heartbeat when it is due). Returns 0, -EAGAIN outside the cyclic phases, or
 * the send error of the SYNC. */
int wmr_cia402_master_sync(wmr_cia402_master *m, int64_t now_ns);

/* 1 once both drives' TPDO1 and TPDO2 of this cycle have arrived. */
int wmr_cia402_master_cycle_complete(const wmr_cia402_master *m);

/* Closes the cycle's receive window and fills *fb (fresh_mask, positions and
 * velocities with motor_sign applied, statuswords, latched faults). */
void wmr_cia402_master_collect(wmr_cia402_master *m, int64_t now_ns, wmr_hal_feedback *fb);

/* Sends both RPDO1s. Torques are used only in OPERATIONAL; cmd->quick_stop
 * moves to QUICK_STOP. A command more than master_heartbeat_timeout_ms after
 * the master's last heartbeat (the process was stopped or stalled: the
 * drives' consumers have fired) latches HEARTBEAT for both drives and sends
 * Quick stop instead of its torques (docs/can.md, "Master heartbeat"). A non-finite torque sends Quick stop and returns -EINVAL
 * (nothing of the bad command is applied). cmd may be NULL (zero torque). */
int wmr_cia402_master_command(wmr_cia402_master *m, const wmr_hal_command *cmd, int64_t now_ns);

/* The master's heartbeat (0x700 + master_node_id, 0x05 operational) if it is
 * due at now_ns: the first at boot(), then every master_heartbeat_ms, on time
 * or at the first call after (a late one restarts the period, no burst).
 * poll() and sync() call it; a caller that waits elsewhere between cycles
 * calls it too. Returns 1 sent, 0 not due (or before boot), or the negative
 * send error (counted; the next call tries again). O(1). */
int wmr_cia402_master_heartbeat(wmr_cia402_master *m, int64_t now_ns);

/* Begin the stop sequence (Quick stop, then Disable voltage, then NMT
 * pre-operational), run by the following cycles. */
void wmr_cia402_master_request_stop(wmr_cia402_master *m, int64_t now_ns);

/* Per mille of the rated torque (the drive's 0x6076), rounded half away from
 * zero and clamped to int16 (0x6071). motor torque * sign / rated * 1000.
 * Non-finite -> 0. */
int16_t wmr_cia402_torque_permille(double torque_nm, double rated_torque_nm, int32_t sign);

const char *wmr_master_phase_name(wmr_master_phase p);

/* ---- A wmr_hal backend around the master over any CAN port ----
 * The SocketCAN backend (wmr/hal_socketcan.h) is this plus a socket; the tests
 * plug in an in-process bus. */
typedef struct wmr_can_port_ops {
    /* 0, -ENOBUFS/-EAGAIN (queue full: dropped, counted), or another negative error */
    int (*send)(void *ctx, const wmr_can_frame *f);
    /* Wait for one frame until deadline_ns (CLOCK_MONOTONIC) at most. Returns
     * 1 with *f and *rx_stamp_ns set, 0 at the deadline, or a negative error. */
    int (*recv)(void *ctx, wmr_can_frame *f, uint64_t *rx_stamp_ns, int64_t deadline_ns);
    int64_t (*now_ns)(void *ctx);                 /* CLOCK_MONOTONIC */
    void (*sleep_until)(void *ctx, int64_t t_ns); /* absolute, CLOCK_MONOTONIC */
    /* Called by start() once the node ids are known, to set receive filters. May be NULL. */
    int (*set_filter)(void *ctx, const uint32_t *ids, unsigned count);
    /* A warning the operator must see: a drive without a watchdog on the
     * master, given by every start(); an EMCY taken as a warning (docs/can.md,
     * "EMCY"), given once, by the call that took it in. May be NULL (then
     * nobody is told; the EMCY warnings are still counted in the stats). */
    void (*warn)(void *ctx, const char *text);
} wmr_can_port_ops;

typedef struct wmr_hal_cia402 {
    wmr_cia402_master master;
    const wmr_can_port_ops *port;
    void *port_ctx;
    int64_t period_ns;
    wmr_hal_stats stats;
    uint64_t emcy_warnings_told; /* master.emcy_warnings already given to port->warn */
    int started;
} wmr_hal_cia402;

/* Fills *hal with ops whose ctx is h. h must outlive hal. */
void wmr_hal_cia402_init(wmr_hal_cia402 *h, const wmr_can_port_ops *port, void *port_ctx, wmr_hal *hal);

/* The receive ids of the master for params (what set_filter gets): SYNC is not
 * among them. Returns the count (<= 16). */
unsigned wmr_cia402_rx_ids(const wmr_params *params, uint32_t *ids, unsigned max);

/* Text of the first fault or failure ("" if none). */
const char *wmr_hal_cia402_error(const wmr_hal_cia402 *h);

/* The master's configuration warning ("" if none), also given to port->warn
 * by every start(). */
const char *wmr_hal_cia402_warning(const wmr_hal_cia402 *h);

#ifdef __cplusplus
}
#endif

#endif /* WMR_CIA402_MASTER_H */
