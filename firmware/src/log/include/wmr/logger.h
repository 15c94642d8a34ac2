/*
 * The non-blocking LCM logger (docs/logging.md).
 *
 * The control loop pushes one wmr_log_record per cycle (wmr_logger_push: O(1),
 * no syscall, no lock, no allocation; a full ring drops the record and counts
 * it). A logger thread drains the ring and publishes, decimated by the cycle
 * number,
 *   fast channels every round(loop_rate_hz / log_rate_hz) cycles:
 *     WMR_STATE (wmr.loop_state_t), WMR_REFERENCE (wmr.reference_t),
 *     WMR_TORQUES (wmr.torques_t), WMR_SCALER (wmr.scaler_t);
 *   slow channels every round(loop_rate_hz / status_rate_hz) cycles:
 *     WMR_DRIVES (wmr.drives_t), WMR_STATS (wmr.stats_t, with the ring's drops);
 * and, at close, the last record on every channel whose last message was not
 * of it, so that a log always ends with the run's final state.
 *
 * URL: NULL or "" is WMR_LOG_DEFAULT_URL (LCM's standard multicast group, ttl=0:
 * the host only). `file://PATH?mode=w` (or mode=a) writes an LCM event log
 * (the format lcm-logger writes) directly, flushed at most flush_interval_s
 * after a message (`&flush_s=S` in the URL overrides the option), so the log of
 * a SIGKILLed controller is readable up to its last flush. Any other URL is
 * handed to lcm_create() (udpm://, memq://, ...).
 *
 * Threads: push from one thread (the loop); open/close/pause from one thread
 * (the program's main); get_stats from any.
 */
#ifndef WMR_LOGGER_H
#define WMR_LOGGER_H

#include <stddef.h>
#include <stdint.h>

#include "wmr/log_record.h"
#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_LOG_DEFAULT_URL              "udpm://239.255.76.67:7667?ttl=0"
#define WMR_LOG_DEFAULT_RING_CAPACITY    4096u /* records: 4 s at 1 kHz */
#define WMR_LOG_DEFAULT_FLUSH_INTERVAL_S 0.1
#define WMR_LOG_DEFAULT_POLL_INTERVAL_S  0.002

#define WMR_LOG_CHANNEL_STATE     "WMR_STATE"
#define WMR_LOG_CHANNEL_REFERENCE "WMR_REFERENCE"
#define WMR_LOG_CHANNEL_TORQUES   "WMR_TORQUES"
#define WMR_LOG_CHANNEL_SCALER    "WMR_SCALER"
#define WMR_LOG_CHANNEL_DRIVES    "WMR_DRIVES"
#define WMR_LOG_CHANNEL_STATS     "WMR_STATS"

typedef struct wmr_logger wmr_logger; /* opaque; one allocation at open */

typedef struct wmr_logger_options {
    const char *url;           /* NULL or "": WMR_LOG_DEFAULT_URL; copied at open */
    double loop_rate_hz;       /* loop.rate_hz: the rate records arrive at, > 0 */
    double log_rate_hz;        /* loop.log_rate_hz: fast channels, in (0, loop_rate_hz] */
    double status_rate_hz;     /* loop.status_rate_hz: slow channels, in (0, loop_rate_hz] */
    double tau_max_nm;         /* robot.tau_max_nm, copied into WMR_TORQUES */
    double tau_min_nm;         /* robot.tau_min_nm */
    double feedback_margin_nm; /* control.feedback_margin_nm, copied into WMR_SCALER */
    double half_width_m;       /* robot.half_width_m: reference wheel speeds (2-7) */
    double wheel_radius_m;     /* robot.wheel_radius_m */
    uint32_t ring_capacity;    /* records, power of two; 0: WMR_LOG_DEFAULT_RING_CAPACITY */
    double flush_interval_s;   /* file:// only, >= 0; 0 flushes after every message */
    double poll_interval_s;    /* logger thread's sleep when the ring is empty, in (0, 1] */
} wmr_logger_options;

typedef struct wmr_logger_stats {
    uint64_t pushed;     /* records accepted by the ring */
    uint64_t dropped;    /* records dropped: ring full */
    uint64_t consumed;   /* records the logger thread has processed */
    uint64_t high_water; /* most records ever waiting */
    uint32_t capacity;
    uint64_t published;      /* messages published, all channels */
    uint64_t publish_errors; /* publishes (or file writes) that failed */
    uint64_t flushes;        /* file:// flushes */
} wmr_logger_stats;

/* Options from a configuration (loop rates, limits, margin) and the defaults
 * above; url NULL. Cannot fail. */
void wmr_logger_default_options(wmr_logger_options *out, const wmr_params *params);

/* Open with the defaults of params and the given URL (NULL: default).
 * Same returns as wmr_logger_open_options. */
int wmr_logger_open(wmr_logger **out, const char *url, const wmr_params *params, char *err, size_t err_len);

/* Validate the options, open the transport, allocate the ring, start the
 * logger thread. Returns 0; -EINVAL (bad option or URL: the message in err
 * names the field and the value), -ENOMEM, or the negative errno of a failed
 * file open / LCM create / thread start. On error nothing stays open and *out
 * is untouched. Not real-time: call before the loop starts. */
int wmr_logger_open_options(wmr_logger **out, const wmr_logger_options *opt, char *err, size_t err_len);

/* Loop side: queue a copy of *rec. O(1), wait-free, no syscall, no lock, no
 * allocation. Returns 0, or -ENOBUFS if the ring was full (record dropped,
 * counted, published in WMR_STATS.ring_drops). */
int wmr_logger_push(wmr_logger *lg, const wmr_log_record *rec);

/* The same as a sink for a function pointer + context: ctx is the wmr_logger *. */
void wmr_logger_sink(void *ctx, const wmr_log_record *rec);

/* Diagnostics and tests: paused != 0 makes the logger thread stop draining
 * the ring (records then pile up and, once it is full, drop); 0 resumes. */
void wmr_logger_pause(wmr_logger *lg, int paused);

/* Any thread. */
void wmr_logger_get_stats(const wmr_logger *lg, wmr_logger_stats *out);

/* Stop: resume if paused, drain the ring, publish the final state, stop the
 * thread, flush and close the transport, free. No push may run during or after
 * it. NULL is allowed (returns 0). Returns 0, or -EIO if any publish failed
 * during the run (the log is still closed cleanly). */
int wmr_logger_close(wmr_logger *lg);

#ifdef __cplusplus
}
#endif

#endif /* WMR_LOGGER_H */
