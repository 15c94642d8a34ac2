/* The LCM logger thread: see wmr/logger.h and docs/logging.md. */
#define _POSIX_C_SOURCE 200809L

#include "wmr/logger.h"

#include <errno.h>
#include <lcm/eventlog.h>

#define WMR_LOG_FILE_BUF (1u << 20) /* bytes: ~8 s of the default log rates */
#include <lcm/lcm.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "wmr/canopen.h"
#include "wmr/log_ring.h"
#include "wmr_drives_t.h"
#include "wmr_loop_state_t.h"
#include "wmr_reference_t.h"
#include "wmr_scaler_t.h"
#include "wmr_stats_t.h"
#include "wmr_torques_t.h"

#define WMR_LOG_URL_MAX 1024u
#define WMR_LOG_MSG_MAX 2048u /* bytes; every wmr type encodes to far less */

struct wmr_logger {
    wmr_logger_options opt;
    char url[WMR_LOG_URL_MAX];
    wmr_log_ring *ring;
    /* transport: exactly one of the two */
    lcm_t *lcm;
    lcm_eventlog_t *log;
    double flush_interval_s;

    uint64_t fast_div, slow_div; /* cycles per message */
    pthread_t thread;
    atomic_int stop;
    atomic_int paused;

    /* logger-thread state */
    atomic_uint_fast64_t consumed, published, publish_errors, flushes;
    int have_last;
    wmr_log_record last;
    uint64_t fast_bucket, slow_bucket; /* bucket of the last publish */
    int fast_sent, slow_sent;          /* any publish yet */
    uint64_t last_fast_cycle, last_slow_cycle;
    int dirty;            /* file: written since the last flush */
    size_t pending_bytes; /* file: bytes in the stdio buffer since the last flush */
    int64_t last_flush_ns;
    double peak_command_nm[WMR_WHEELS], peak_demand_nm[WMR_WHEELS]; /* over every record received */
    wmr_hal_stats hal;                                              /* per counter, the largest value received */
    int error_reported;
    uint8_t buf[WMR_LOG_MSG_MAX];
    /* file: the stdio buffer of the log. stdio writes a full buffer out by
     * itself, which can cut an event in two; with our own, larger buffer and
     * a flush before an event would not fit, the file only ever grows by
     * whole events, so a killed process leaves a log that ends on an event
     * boundary (docs/logging.md). */
    char file_buf[WMR_LOG_FILE_BUF];
};

static int64_t now_ns(clockid_t clk)
{
    struct timespec ts;
    clock_gettime(clk, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + (int64_t)ts.tv_nsec;
}

static void set_err(char *err, size_t err_len, const char *msg)
{
    if (err != NULL && err_len > 0u) {
        snprintf(err, err_len, "%s", msg);
    }
}

void wmr_logger_default_options(wmr_logger_options *out, const wmr_params *params)
{
    memset(out, 0, sizeof(*out));
    out->url = NULL;
    out->loop_rate_hz = params->loop.rate_hz;
    out->log_rate_hz = params->loop.log_rate_hz;
    out->status_rate_hz = params->loop.status_rate_hz;
    out->tau_max_nm = params->robot.tau_max_nm;
    out->tau_min_nm = params->robot.tau_min_nm;
    out->feedback_margin_nm = params->control.feedback_margin_nm;
    out->half_width_m = params->robot.half_width_m;
    out->wheel_radius_m = params->robot.wheel_radius_m;
    out->ring_capacity = WMR_LOG_DEFAULT_RING_CAPACITY;
    out->flush_interval_s = WMR_LOG_DEFAULT_FLUSH_INTERVAL_S;
    out->poll_interval_s = WMR_LOG_DEFAULT_POLL_INTERVAL_S;
}

/* file://PATH[?mode=w|a][&flush_s=S] -> path, mode, flush. */
static int parse_file_url(const char *url, char *path, size_t path_len, char *mode, double *flush_s, char *err,
                          size_t err_len)
{
    char msg[WMR_LOG_URL_MAX + 128u];
    const char *p = url + strlen("file://");
    const char *q = strchr(p, '?');
    const size_t n = (q != NULL) ? (size_t)(q - p) : strlen(p);
    if (n == 0u || n >= path_len) {
        snprintf(msg, sizeof msg, "logger: url '%s': path: %s", url, n == 0u ? "empty" : "too long");
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    memcpy(path, p, n);
    path[n] = '\0';
    *mode = 'w';
    while (q != NULL) {
        const char *key = q + 1;
        const char *amp = strchr(key, '&');
        const size_t kv_len = (amp != NULL) ? (size_t)(amp - key) : strlen(key);
        char kv[128];
        if (kv_len >= sizeof kv) {
            snprintf(msg, sizeof msg, "logger: url '%s': option too long", url);
            set_err(err, err_len, msg);
            return -EINVAL;
        }
        memcpy(kv, key, kv_len);
        kv[kv_len] = '\0';
        char *eq = strchr(kv, '=');
        if (eq == NULL) {
            snprintf(msg, sizeof msg, "logger: url '%s': option '%s': expected key=value", url, kv);
            set_err(err, err_len, msg);
            return -EINVAL;
        }
        *eq = '\0';
        const char *val = eq + 1;
        if (strcmp(kv, "mode") == 0) {
            if (strcmp(val, "w") != 0 && strcmp(val, "a") != 0) {
                snprintf(msg, sizeof msg, "logger: url '%s': mode = '%s': expected w or a", url, val);
                set_err(err, err_len, msg);
                return -EINVAL;
            }
            *mode = val[0];
        } else if (strcmp(kv, "flush_s") == 0) {
            char *end = NULL;
            const double v = strtod(val, &end);
            if (end == val || *end != '\0' || !isfinite(v) || v < 0.0 || v > 3600.0) {
                snprintf(msg, sizeof msg, "logger: url '%s': flush_s = '%s': expected seconds in [0, 3600]", url, val);
                set_err(err, err_len, msg);
                return -EINVAL;
            }
            *flush_s = v;
        } else {
            snprintf(msg, sizeof msg, "logger: url '%s': unknown option '%s' (known: mode, flush_s)", url, kv);
            set_err(err, err_len, msg);
            return -EINVAL;
        }
        q = amp;
    }
    return 0;
}

static int check_rate(const char *field, double v, double loop_rate_hz, char *err, size_t err_len)
{
    if (!isfinite(v) || v <= 0.0 || v > loop_rate_hz) {
        char msg[160];
        snprintf(msg, sizeof msg, "logger: %s = %g: expected in (0, loop.rate_hz = %g]", field, v, loop_rate_hz);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    return 0;
}

/* A text for an LCM type's char * field: LCM takes char * for what it only
 * reads (the names, the channel), so the const is dropped here, once. */
static char *lcm_text(const char *s)
{
    return (char *)(uintptr_t)s; /* NOLINT(performance-no-int-to-ptr): not written through */
}

static void publish(wmr_logger *lg, const char *channel, int len, int64_t publish_utime)
{
    int rc = len;
    if (len >= 0) {
        if (lg->lcm != NULL) {
            rc = lcm_publish(lg->lcm, channel, lg->buf, (unsigned int)len);
        } else {
            lcm_eventlog_event_t ev;
            ev.eventnum = 0; /* numbered by the eventlog */
            ev.timestamp = publish_utime;
            ev.channellen = (int32_t)strlen(channel);
            ev.datalen = len;
            ev.channel = lcm_text(channel);
            ev.data = lg->buf;
            /* the on-disk size of an event: 28 bytes of header, channel, data */
            const size_t event_bytes = 28u + (size_t)ev.channellen + (size_t)len;
            if (lg->pending_bytes + event_bytes > sizeof lg->file_buf) {
                if (fflush(lg->log->f) != 0) {
                    atomic_fetch_add_explicit(&lg->publish_errors, 1u, memory_order_relaxed);
                }
                lg->pending_bytes = 0;
            }
            rc = lcm_eventlog_write_event(lg->log, &ev);
            lg->pending_bytes += event_bytes;
            lg->dirty = 1;
        }
    }
    if (rc < 0) {
        atomic_fetch_add_explicit(&lg->publish_errors, 1u, memory_order_relaxed);
        if (!lg->error_reported) {
            lg->error_reported = 1;
            fprintf(stderr, "logger: publish on %s to '%s' failed (encode %d, rc %d); counting further failures\n",
                    channel, lg->url, len, rc);
        }
        return;
    }
    atomic_fetch_add_explicit(&lg->published, 1u, memory_order_relaxed);
}

/* Every message's header (the .lcm types of lcmtypes/): the record's time, the publish
 * time, the cycle and the controller time. */
#define WMR_STAMP(msg, r, pub)                                                                                         \
    do {                                                                                                               \
        (msg).sample_utime = (r)->sample_utime;                                                                        \
        (msg).publish_utime = (pub);                                                                                   \
        (msg).cycle = (int64_t)(r)->out.cycle;                                                                         \
        (msg).t_s = (r)->out.time_s;                                                                                   \
    } while (0)

#define WMR_PUBLISH(lg, type, channel, msgp, utime)                                                                    \
    publish((lg), (channel), type##_encode((lg)->buf, 0, (int)sizeof((lg)->buf), (msgp)), (utime))

static void publish_state(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    const wmr_step_outputs *o = &r->out;
    wmr_loop_state_t st;
    WMR_STAMP(st, r, pub);
    st.dt_s = r->dt_s;
    st.pose_f_x_m = o->est_pose_f[0];
    st.pose_f_y_m = o->est_pose_f[1];
    st.pose_f_theta_rad = o->est_pose_f[2];
    st.speed_b_y_m_s = o->est_v_m_s;
    st.yaw_rate_rad_s = o->est_w_rad_s;
    st.point_f_x_m = o->point_est_f[0];
    st.point_f_y_m = o->point_est_f[1];
    st.point_f_vx_m_s = o->point_est_vel_f[0];
    st.point_f_vy_m_s = o->point_est_vel_f[1];
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        st.wheel_speed_rad_s[i] = o->wheel_speed_rad_s[i];
        st.encoder_counts[i] = r->in.position_counts[i];
        st.encoder_unwrapped_counts[i] = o->wheel_counts[i];
    }
    st.velocity_source = (int8_t)o->velocity_source;
    st.fresh_mask = (int8_t)r->in.fresh_mask;
    st.run_state = (int8_t)o->run_state;
    st.run_state_name = lcm_text(wmr_run_state_name(o->run_state));
    st.fault_code = (int32_t)o->fault_code;
    st.fault_name = lcm_text(wmr_fault_name(o->fault_code));
    WMR_PUBLISH(lg, wmr_loop_state_t, WMR_LOG_CHANNEL_STATE, &st, pub);
}

static void publish_reference(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    const wmr_step_outputs *o = &r->out;
    wmr_reference_t ref;
    WMR_STAMP(ref, r, pub);
    ref.pose_f_x_m = o->ref_pose_f[0];
    ref.pose_f_y_m = o->ref_pose_f[1];
    ref.pose_f_theta_rad = o->ref_pose_f[2];
    ref.speed_b_y_m_s = o->ref_v_m_s;
    ref.yaw_rate_rad_s = o->ref_w_rad_s;
    /* (2-7) with v_x = 0: wheel 0 (right) (v + l_a w) / R, wheel 1 (v - l_a w) / R */
    ref.wheel_speed_rad_s[0] = (o->ref_v_m_s + lg->opt.half_width_m * o->ref_w_rad_s) / lg->opt.wheel_radius_m;
    ref.wheel_speed_rad_s[1] = (o->ref_v_m_s - lg->opt.half_width_m * o->ref_w_rad_s) / lg->opt.wheel_radius_m;
    ref.point_f_x_m = o->point_ref_f[0];
    ref.point_f_y_m = o->point_ref_f[1];
    ref.point_f_vx_m_s = o->point_ref_vel_f[0];
    ref.point_f_vy_m_s = o->point_ref_vel_f[1];
    ref.s_m = o->s_m;
    ref.sdot_m_s = o->sdot_m_s;
    ref.sddot_m_s2 = o->sddot_m_s2;
    ref.error_point_f_x_m = o->point_ref_f[0] - o->point_est_f[0];
    ref.error_point_f_y_m = o->point_ref_f[1] - o->point_est_f[1];
    ref.error_point_m = o->point_error_m;
    WMR_PUBLISH(lg, wmr_reference_t, WMR_LOG_CHANNEL_REFERENCE, &ref, pub);
}

static void publish_torques(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    const wmr_step_outputs *o = &r->out;
    wmr_torques_t tq;
    WMR_STAMP(tq, r, pub);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        tq.feedforward_nm[i] = o->torque_ff_nm[i];
        tq.feedback_nm[i] = o->torque_fb_nm[i];
        tq.demand_nm[i] = o->torque_ff_nm[i] + o->torque_fb_nm[i];
        tq.command_nm[i] = o->torque_nm[i];
        tq.saturated[i] = (int8_t)((o->saturated_mask >> i) & 1u);
        tq.peak_command_nm[i] = lg->peak_command_nm[i];
        tq.peak_demand_nm[i] = lg->peak_demand_nm[i];
    }
    tq.saturated_cycles = (int64_t)o->saturation_count;
    tq.quick_stop = (int8_t)(o->quick_stop != 0u);
    tq.tau_max_nm = lg->opt.tau_max_nm;
    tq.tau_min_nm = lg->opt.tau_min_nm;
    WMR_PUBLISH(lg, wmr_torques_t, WMR_LOG_CHANNEL_TORQUES, &tq, pub);
}

static void publish_scaler(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    const wmr_step_outputs *o = &r->out;
    wmr_scaler_t sc;
    WMR_STAMP(sc, r, pub);
    sc.mode = (int8_t)o->scaling_mode;
    sc.mode_name = lcm_text(wmr_scaling_mode_name(o->scaling_mode));
    sc.eta = o->progress_rate;
    sc.eta_limit = o->progress_rate_limit;
    sc.limited = (int8_t)(o->scaler_limited != 0u);
    sc.margin_nm = o->margin_nm;
    sc.margin_config_nm = lg->opt.feedback_margin_nm;
    WMR_PUBLISH(lg, wmr_scaler_t, WMR_LOG_CHANNEL_SCALER, &sc, pub);
}

/* The fast channels, at log_rate_hz. */
static void publish_fast(wmr_logger *lg, const wmr_log_record *r)
{
    const int64_t pub = now_ns(CLOCK_REALTIME) / 1000;
    publish_state(lg, r, pub);
    publish_reference(lg, r, pub);
    publish_torques(lg, r, pub);
    publish_scaler(lg, r, pub);
}

static void publish_drives(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    wmr_drives_t dr;
    WMR_STAMP(dr, r, pub);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const wmr_cia402_state s = wmr_cia402_decode_statusword(r->in.statusword[i]);
        dr.cia402_state[i] = (int8_t)((s == WMR_CIA402_UNKNOWN) ? -1 : (int)s); /* drives_t.lcm */
        dr.cia402_state_name[i] = lcm_text(wmr_cia402_state_name(s));
        dr.statusword[i] = r->in.statusword[i];
        dr.emcy_code[i] = r->emcy_code[i];
    }
    dr.fault_flags = (int32_t)r->in.fault_flags;
    dr.fault_drive_mask = (int8_t)r->in.fault_drive_mask;
    dr.fresh_mask = (int8_t)r->in.fresh_mask;
    WMR_PUBLISH(lg, wmr_drives_t, WMR_LOG_CHANNEL_DRIVES, &dr, pub);
}

static void publish_stats(wmr_logger *lg, const wmr_log_record *r, int64_t pub)
{
    wmr_log_ring_counters rc;
    wmr_log_ring_get_counters(lg->ring, &rc);
    wmr_stats_t s;
    WMR_STAMP(s, r, pub);
    s.bus_tx_frames = (int64_t)lg->hal.tx_frames;
    s.bus_rx_frames = (int64_t)lg->hal.rx_frames;
    s.bus_tx_enobufs = (int64_t)lg->hal.tx_enobufs;
    s.bus_rx_deadline_misses = (int64_t)lg->hal.rx_deadline_misses;
    s.bus_error_frames = (int64_t)lg->hal.error_frames;
    s.bus_unknown_frames = (int64_t)lg->hal.unknown_frames;
    s.loop_rate_hz = lg->opt.loop_rate_hz;
    s.loop_overruns = (int64_t)r->loop.overruns;
    s.wake_latency_min_ns = r->loop.wake_latency_min_ns;
    s.wake_latency_mean_ns = r->loop.wake_latency_mean_ns;
    s.wake_latency_max_ns = r->loop.wake_latency_max_ns;
    s.wake_latency_last_ns = r->loop.wake_latency_ns;
    s.cycle_exec_ns = r->loop.cycle_exec_ns;
    s.ring_pushed = (int64_t)rc.pushed;
    s.ring_drops = (int64_t)rc.dropped;
    s.ring_capacity = (int64_t)rc.capacity;
    s.ring_high_water = (int64_t)rc.high_water;
    s.published = (int64_t)atomic_load_explicit(&lg->published, memory_order_relaxed);
    s.publish_errors = (int64_t)atomic_load_explicit(&lg->publish_errors, memory_order_relaxed);
    WMR_PUBLISH(lg, wmr_stats_t, WMR_LOG_CHANNEL_STATS, &s, pub);
}

/* The slow channels, at status_rate_hz. */
static void publish_slow(wmr_logger *lg, const wmr_log_record *r)
{
    const int64_t pub = now_ns(CLOCK_REALTIME) / 1000;
    publish_drives(lg, r, pub);
    publish_stats(lg, r, pub);
}

static void handle(wmr_logger *lg, const wmr_log_record *r)
{
    /* Decimation by bucket: a message goes out for the first record of each
     * bucket of fast_div cycles that reaches the logger, so a dropped record
     * delays a message to the next record instead of losing it. */
    const uint64_t cycle = r->out.cycle;
    /* exact peaks: every record, not only the published ones */
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        lg->peak_command_nm[i] = fmax(lg->peak_command_nm[i], fabs(r->out.torque_nm[i]));
        lg->peak_demand_nm[i] = fmax(lg->peak_demand_nm[i], fabs(r->out.torque_ff_nm[i] + r->out.torque_fb_nm[i]));
    }
    /* The bus counters are cumulative: the largest value received is the
     * latest, so a loop may fill r->hal only every Nth record (a zero block
     * then means "not sampled this cycle", never a reset). */
    lg->hal.tx_frames = r->hal.tx_frames > lg->hal.tx_frames ? r->hal.tx_frames : lg->hal.tx_frames;
    lg->hal.rx_frames = r->hal.rx_frames > lg->hal.rx_frames ? r->hal.rx_frames : lg->hal.rx_frames;
    lg->hal.tx_enobufs = r->hal.tx_enobufs > lg->hal.tx_enobufs ? r->hal.tx_enobufs : lg->hal.tx_enobufs;
    lg->hal.rx_deadline_misses =
        r->hal.rx_deadline_misses > lg->hal.rx_deadline_misses ? r->hal.rx_deadline_misses : lg->hal.rx_deadline_misses;
    lg->hal.error_frames = r->hal.error_frames > lg->hal.error_frames ? r->hal.error_frames : lg->hal.error_frames;
    lg->hal.unknown_frames =
        r->hal.unknown_frames > lg->hal.unknown_frames ? r->hal.unknown_frames : lg->hal.unknown_frames;
    const uint64_t fb = cycle / lg->fast_div;
    if (!lg->fast_sent || fb != lg->fast_bucket) {
        publish_fast(lg, r);
        lg->fast_sent = 1;
        lg->fast_bucket = fb;
        lg->last_fast_cycle = cycle;
    }
    const uint64_t sb = cycle / lg->slow_div;
    if (!lg->slow_sent || sb != lg->slow_bucket) {
        publish_slow(lg, r);
        lg->slow_sent = 1;
        lg->slow_bucket = sb;
        lg->last_slow_cycle = cycle;
    }
    lg->last = *r;
    lg->have_last = 1;
    atomic_fetch_add_explicit(&lg->consumed, 1u, memory_order_relaxed);
}

static void maybe_flush(wmr_logger *lg, int force)
{
    if (lg->log == NULL || !lg->dirty) {
        return;
    }
    const int64_t t = now_ns(CLOCK_MONOTONIC);
    if (force || (double)(t - lg->last_flush_ns) >= lg->flush_interval_s * 1e9) {
        if (fflush(lg->log->f) != 0) {
            atomic_fetch_add_explicit(&lg->publish_errors, 1u, memory_order_relaxed);
        }
        lg->pending_bytes = 0;
        lg->dirty = 0;
        lg->last_flush_ns = t;
        atomic_fetch_add_explicit(&lg->flushes, 1u, memory_order_relaxed);
    }
}

static void *logger_main(void *arg)
{
    wmr_logger *lg = arg;
    wmr_log_record rec;
    const double poll_s = lg->opt.poll_interval_s;
    struct timespec poll;
    poll.tv_sec = (time_t)poll_s;
    poll.tv_nsec = (long)((poll_s - (double)poll.tv_sec) * 1e9);
    for (;;) {
        const int stopping = atomic_load_explicit(&lg->stop, memory_order_acquire);
        if (!atomic_load_explicit(&lg->paused, memory_order_acquire)) {
            while (wmr_log_ring_pop(lg->ring, &rec) == 1) {
                handle(lg, &rec);
                maybe_flush(lg, lg->flush_interval_s <= 0.0);
            }
            if (stopping) {
                break; /* the producer has stopped before close set stop: ring now empty */
            }
        }
        maybe_flush(lg, 0);
        nanosleep(&poll, NULL);
    }
    /* the run's final state on every channel */
    if (lg->have_last) {
        if (!lg->fast_sent || lg->last_fast_cycle != lg->last.out.cycle) {
            publish_fast(lg, &lg->last);
        }
        if (!lg->slow_sent || lg->last_slow_cycle != lg->last.out.cycle) {
            publish_slow(lg, &lg->last);
        }
    }
    maybe_flush(lg, 1);
    return NULL;
}

int wmr_logger_open(wmr_logger **out, const char *url, const wmr_params *params, char *err, size_t err_len)
{
    wmr_logger_options opt;
    wmr_logger_default_options(&opt, params);
    opt.url = url;
    return wmr_logger_open_options(out, &opt, err, err_len);
}

int wmr_logger_open_options(wmr_logger **out, const wmr_logger_options *opt, char *err, size_t err_len)
{
    char msg[WMR_LOG_URL_MAX + 160u];
    if (out == NULL || opt == NULL) {
        set_err(err, err_len, "logger: NULL argument");
        return -EINVAL;
    }
    if (!isfinite(opt->loop_rate_hz) || opt->loop_rate_hz <= 0.0) {
        snprintf(msg, sizeof msg, "logger: loop.rate_hz = %g: expected > 0", opt->loop_rate_hz);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    int rc = check_rate("loop.log_rate_hz", opt->log_rate_hz, opt->loop_rate_hz, err, err_len);
    if (rc == 0) {
        rc = check_rate("loop.status_rate_hz", opt->status_rate_hz, opt->loop_rate_hz, err, err_len);
    }
    if (rc != 0) {
        return rc;
    }
    if (!isfinite(opt->wheel_radius_m) || opt->wheel_radius_m <= 0.0 || !isfinite(opt->half_width_m) ||
        opt->half_width_m <= 0.0) {
        snprintf(msg, sizeof msg, "logger: robot.wheel_radius_m = %g, robot.half_width_m = %g: expected > 0",
                 opt->wheel_radius_m, opt->half_width_m);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    if (!isfinite(opt->flush_interval_s) || opt->flush_interval_s < 0.0 || opt->flush_interval_s > 3600.0) {
        snprintf(msg, sizeof msg, "logger: flush_interval_s = %g: expected in [0, 3600]", opt->flush_interval_s);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    if (!isfinite(opt->poll_interval_s) || opt->poll_interval_s <= 0.0 || opt->poll_interval_s > 1.0) {
        snprintf(msg, sizeof msg, "logger: poll_interval_s = %g: expected in (0, 1]", opt->poll_interval_s);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    const uint32_t cap = (opt->ring_capacity == 0u) ? WMR_LOG_DEFAULT_RING_CAPACITY : opt->ring_capacity;
    if (cap < WMR_LOG_RING_MIN_CAPACITY || cap > WMR_LOG_RING_MAX_CAPACITY || (cap & (cap - 1u)) != 0u) {
        snprintf(msg, sizeof msg, "logger: ring_capacity = %u: expected a power of two in [%u, %u]", cap,
                 WMR_LOG_RING_MIN_CAPACITY, WMR_LOG_RING_MAX_CAPACITY);
        set_err(err, err_len, msg);
        return -EINVAL;
    }
    const char *url = (opt->url == NULL || opt->url[0] == '\0') ? WMR_LOG_DEFAULT_URL : opt->url;
    if (strlen(url) >= WMR_LOG_URL_MAX) {
        set_err(err, err_len, "logger: url: longer than 1023 bytes");
        return -EINVAL;
    }

    wmr_logger *lg = calloc(1u, sizeof(*lg));
    if (lg == NULL) {
        set_err(err, err_len, "logger: out of memory");
        return -ENOMEM;
    }
    lg->opt = *opt;
    lg->opt.ring_capacity = cap;
    snprintf(lg->url, sizeof lg->url, "%s", url);
    lg->opt.url = lg->url;
    lg->flush_interval_s = opt->flush_interval_s;
    lg->fast_div = (uint64_t)fmax(1.0, round(opt->loop_rate_hz / opt->log_rate_hz));
    lg->slow_div = (uint64_t)fmax(1.0, round(opt->loop_rate_hz / opt->status_rate_hz));
    atomic_init(&lg->stop, 0);
    atomic_init(&lg->paused, 0);
    atomic_init(&lg->consumed, 0u);
    atomic_init(&lg->published, 0u);
    atomic_init(&lg->publish_errors, 0u);
    atomic_init(&lg->flushes, 0u);

    if (strncmp(url, "file://", 7u) == 0) {
        char path[WMR_LOG_URL_MAX];
        char mode = 'w';
        rc = parse_file_url(url, path, sizeof path, &mode, &lg->flush_interval_s, err, err_len);
        if (rc != 0) {
            free(lg);
            return rc;
        }
        const char mode_str[2] = {mode, '\0'};
        errno = 0;
        lg->log = lcm_eventlog_create(path, mode_str);
        if (lg->log == NULL) {
            rc = (errno != 0) ? -errno : -EIO;
            snprintf(msg, sizeof msg, "logger: url '%s': cannot open '%s' for writing: %s", url, path, strerror(-rc));
            set_err(err, err_len, msg);
            free(lg);
            return rc;
        }
        /* before any write: whole events only (see file_buf) */
        if (setvbuf(lg->log->f, lg->file_buf, _IOFBF, sizeof lg->file_buf) != 0) {
            snprintf(msg, sizeof msg, "logger: url '%s': cannot set the buffer of '%s'", url, path);
            set_err(err, err_len, msg);
            lcm_eventlog_destroy(lg->log);
            free(lg);
            return -EIO;
        }
    } else {
        lg->lcm = lcm_create(url);
        if (lg->lcm == NULL) {
            snprintf(msg, sizeof msg,
                     "logger: url '%s': lcm_create failed (bad URL, or no multicast route: "
                     "see docs/logging.md)",
                     url);
            set_err(err, err_len, msg);
            free(lg);
            return -EINVAL;
        }
    }
    rc = wmr_log_ring_create(&lg->ring, cap);
    if (rc == 0) {
        lg->last_flush_ns = now_ns(CLOCK_MONOTONIC);
        rc = -pthread_create(&lg->thread, NULL, logger_main, lg);
        if (rc != 0) {
            wmr_log_ring_destroy(lg->ring);
        }
    }
    if (rc != 0) {
        snprintf(msg, sizeof msg, "logger: cannot start: %s", strerror(-rc));
        set_err(err, err_len, msg);
        if (lg->lcm != NULL) {
            lcm_destroy(lg->lcm);
        }
        if (lg->log != NULL) {
            lcm_eventlog_destroy(lg->log);
        }
        free(lg);
        return rc;
    }
    *out = lg;
    return 0;
}

int wmr_logger_push(wmr_logger *lg, const wmr_log_record *rec)
{
    return wmr_log_ring_push(lg->ring, rec);
}

void wmr_logger_sink(void *ctx, const wmr_log_record *rec)
{
    (void)wmr_log_ring_push(((wmr_logger *)ctx)->ring, rec);
}

void wmr_logger_pause(wmr_logger *lg, int paused)
{
    atomic_store_explicit(&lg->paused, paused != 0, memory_order_release);
}

void wmr_logger_get_stats(const wmr_logger *lg, wmr_logger_stats *out)
{
    wmr_logger *l =
        (wmr_logger *)(uintptr_t)lg; /* NOLINT(performance-no-int-to-ptr): const dropped for C11 atomic loads only */
    wmr_log_ring_counters rc;
    wmr_log_ring_get_counters(l->ring, &rc);
    out->pushed = rc.pushed;
    out->dropped = rc.dropped;
    out->high_water = rc.high_water;
    out->capacity = rc.capacity;
    out->consumed = atomic_load_explicit(&l->consumed, memory_order_relaxed);
    out->published = atomic_load_explicit(&l->published, memory_order_relaxed);
    out->publish_errors = atomic_load_explicit(&l->publish_errors, memory_order_relaxed);
    out->flushes = atomic_load_explicit(&l->flushes, memory_order_relaxed);
}

int wmr_logger_close(wmr_logger *lg)
{
    if (lg == NULL) {
        return 0;
    }
    atomic_store_explicit(&lg->paused, 0, memory_order_release);
    atomic_store_explicit(&lg->stop, 1, memory_order_release);
    pthread_join(lg->thread, NULL);
    const uint64_t errors = atomic_load_explicit(&lg->publish_errors, memory_order_relaxed);
    if (lg->lcm != NULL) {
        lcm_destroy(lg->lcm);
    }
    if (lg->log != NULL) {
        lcm_eventlog_destroy(lg->log);
    }
    wmr_log_ring_destroy(lg->ring);
    free(lg);
    return (errors != 0u) ? -EIO : 0;
}
