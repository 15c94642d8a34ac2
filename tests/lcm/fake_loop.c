/*
 * wmr_fake_loop: a stand-in control loop for the logger's end-to-end tests and
 * benchmark. It runs at loop.rate_hz with absolute sleeps (CLOCK_MONOTONIC,
 * TIMER_ABSTIME), makes a synthetic cycle record (the robot driving a circle
 * of radius 2 m at 0.5 m/s, torques crossing the limits now and then), hands
 * it to the logger and at the end prints the run's summary as one JSON object
 * - the same keys tools/logtool computes from the log.
 *
 *   wmr_fake_loop [--config INI] [--lcm URL | --no-log] [--duration S]
 *                 [--stall-logger] [--summary-json FILE]
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "wmr/config.h"
#include "wmr/logger.h"

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static int64_t clock_ns(clockid_t c)
{
    struct timespec ts;
    clock_gettime(c, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + (int64_t)ts.tv_nsec;
}

static void synth(wmr_log_record *r, uint64_t cycle, double dt_s, const wmr_params *p)
{
    const double t = (double)cycle * dt_s;
    const double v = 0.5, radius = 2.0, w = v / radius;
    const double th = w * t;
    r->dt_s = dt_s;
    r->out.cycle = cycle + 1u; /* as wmr_step: calls since init, the first is 1 */
    r->out.time_s = t;
    r->out.run_state = WMR_RUN_RUNNING;
    r->out.scaling_mode = p->control.scaling;
    r->out.est_pose_f[0] = radius * (cos(th) - 1.0) + 0.001 * sin(7.0 * t);
    r->out.est_pose_f[1] = radius * sin(th);
    r->out.est_pose_f[2] = th;
    r->out.ref_pose_f[0] = radius * (cos(th) - 1.0);
    r->out.ref_pose_f[1] = radius * sin(th);
    r->out.ref_pose_f[2] = th;
    r->out.est_v_m_s = v + 0.01 * sin(3.0 * t);
    r->out.est_w_rad_s = w;
    r->out.ref_v_m_s = v;
    r->out.ref_w_rad_s = w;
    r->out.s_m = v * t;
    r->out.sdot_m_s = v;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double sign = (i == 0u) ? 1.0 : -1.0;
        r->out.wheel_speed_rad_s[i] = (v + sign * p->robot.half_width_m * w) / p->robot.wheel_radius_m;
        const double ff = 20.0 * sin(0.7 * t + (double)i);
        const double fb = 15.0 * sin(2.3 * t);
        const double demand = ff + fb;
        const double cmd = fmin(p->robot.tau_max_nm, fmax(p->robot.tau_min_nm, demand));
        r->out.torque_ff_nm[i] = ff;
        r->out.torque_fb_nm[i] = fb;
        r->out.torque_nm[i] = cmd;
        if (cmd < demand || cmd > demand) {
            r->out.saturated_mask = (uint8_t)(r->out.saturated_mask | (1u << i));
        }
        r->in.position_counts[i] = (int32_t)(int64_t)(r->out.wheel_speed_rad_s[i] * t * p->robot.gear_ratio *
                                                      p->drive.encoder_counts_per_rev / (2.0 * M_PI));
        r->in.statusword[i] = 0x0637; /* operation enabled */
    }
    r->in.fresh_mask = 3u;
    const double lb = p->control.control_point_m;
    r->out.point_est_f[0] = r->out.est_pose_f[0] - lb * sin(th);
    r->out.point_est_f[1] = r->out.est_pose_f[1] + lb * cos(th);
    r->out.point_ref_f[0] = r->out.ref_pose_f[0] - lb * sin(th);
    r->out.point_ref_f[1] = r->out.ref_pose_f[1] + lb * cos(th);
    r->out.point_error_m =
        hypot(r->out.point_ref_f[0] - r->out.point_est_f[0], r->out.point_ref_f[1] - r->out.point_est_f[1]);
    r->out.progress_rate = 1.0;
    r->out.progress_rate_limit = 1.0;
    r->out.margin_nm = p->control.feedback_margin_nm;
}

int main(int argc, char **argv)
{
    const char *config = NULL, *url = NULL, *summary_path = NULL;
    double duration_s = 2.0;
    int no_log = 0, stall = 0;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--config") == 0 && i + 1 < argc) {
            config = argv[++i];
        } else if (strcmp(argv[i], "--lcm") == 0 && i + 1 < argc) {
            url = argv[++i];
        } else if (strcmp(argv[i], "--duration") == 0 && i + 1 < argc) {
            duration_s = strtod(argv[++i], NULL);
        } else if (strcmp(argv[i], "--summary-json") == 0 && i + 1 < argc) {
            summary_path = argv[++i];
        } else if (strcmp(argv[i], "--no-log") == 0) {
            no_log = 1;
        } else if (strcmp(argv[i], "--stall-logger") == 0) {
            stall = 1;
        } else {
            fprintf(stderr,
                    "usage: %s [--config INI] [--lcm URL | --no-log] [--duration S] [--stall-logger] "
                    "[--summary-json FILE]\n",
                    argv[0]);
            return 2;
        }
    }
    if (!isfinite(duration_s) || duration_s <= 0.0) {
        fprintf(stderr, "wmr_fake_loop: --duration %g: expected > 0 s\n", duration_s);
        return 2;
    }
    wmr_params p;
    char err[WMR_ERR_LEN];
    wmr_config_defaults(&p);
    if (config != NULL && wmr_config_load(config, &p, err, sizeof err) != 0) {
        fprintf(stderr, "wmr_fake_loop: %s\n", err);
        return 1;
    }
    wmr_logger *lg = NULL;
    if (!no_log && wmr_logger_open(&lg, url, &p, err, sizeof err) != 0) {
        fprintf(stderr, "wmr_fake_loop: %s\n", err);
        return 1;
    }
    if (stall && lg != NULL) {
        wmr_logger_pause(lg, 1);
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    const double dt_s = 1.0 / p.loop.rate_hz;
    const int64_t period_ns = (int64_t)llround(1e9 / p.loop.rate_hz);
    const uint64_t cycles = (uint64_t)llround(duration_s * p.loop.rate_hz);
    int64_t lat_min = INT64_MAX, lat_max = INT64_MIN;
    double lat_sum = 0.0;
    uint64_t overruns = 0, saturated = 0, drops = 0;
    double max_abs_torque_nm = 0.0;
    wmr_log_record rec;
    memset(&rec, 0, sizeof rec);
    int64_t next = clock_ns(CLOCK_MONOTONIC) + period_ns;
    uint64_t c = 0;
    for (; c < cycles && !g_stop; ++c) {
        struct timespec ts = {(time_t)(next / 1000000000), (long)(next % 1000000000)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR && !g_stop) {
        }
        const int64_t woke = clock_ns(CLOCK_MONOTONIC);
        const int64_t lat = woke - next;
        lat_min = lat < lat_min ? lat : lat_min;
        lat_max = lat > lat_max ? lat : lat_max;
        lat_sum += (double)lat;
        memset(&rec.out, 0, sizeof rec.out);
        rec.sample_utime = clock_ns(CLOCK_REALTIME) / 1000;
        synth(&rec, c, dt_s, &p);
        if (rec.out.saturated_mask != 0u) {
            ++saturated;
        }
        rec.out.saturation_count = (uint32_t)saturated;
        max_abs_torque_nm = fmax(max_abs_torque_nm, fmax(fabs(rec.out.torque_nm[0]), fabs(rec.out.torque_nm[1])));
        rec.loop.wake_latency_ns = lat;
        rec.loop.wake_latency_min_ns = lat_min;
        rec.loop.wake_latency_max_ns = lat_max;
        rec.loop.wake_latency_mean_ns = lat_sum / (double)(c + 1u);
        rec.loop.overruns = overruns;
        rec.hal.tx_frames = 3u * (c + 1u);
        rec.hal.rx_frames = 2u * (c + 1u);
        rec.loop.cycle_exec_ns = clock_ns(CLOCK_MONOTONIC) - woke;
        if (lg != NULL && wmr_logger_push(lg, &rec) != 0) {
            ++drops;
        }
        next += period_ns;
        if (clock_ns(CLOCK_MONOTONIC) > next) {
            ++overruns;
        }
    }
    wmr_logger_stats st;
    memset(&st, 0, sizeof st);
    if (lg != NULL) {
        wmr_logger_get_stats(lg, &st);
    }
    const int close_rc = wmr_logger_close(lg);
    const double *pose = rec.out.est_pose_f;
    char summary[1024];
    /* loop_overruns: as of the last record (the one logged); drops: ring drops */
    snprintf(summary, sizeof summary,
             "{\"cycles\": %llu, \"final_pose_f_x_m\": %.9g, \"final_pose_f_y_m\": %.9g, "
             "\"final_pose_f_theta_rad\": %.9g, \"saturated_cycles\": %llu, \"loop_overruns\": %llu, "
             "\"wake_latency_min_ns\": %lld, \"wake_latency_mean_ns\": %.9g, \"wake_latency_max_ns\": %lld, "
             "\"ring_drops\": %llu, \"max_abs_torque_nm\": %.9g, \"controller_time_s\": %.9g}",
             (unsigned long long)c, pose[0], pose[1], pose[2], (unsigned long long)saturated,
             (unsigned long long)rec.loop.overruns, (long long)rec.loop.wake_latency_min_ns,
             rec.loop.wake_latency_mean_ns, (long long)rec.loop.wake_latency_max_ns, (unsigned long long)drops,
             max_abs_torque_nm, rec.out.time_s);
    printf("%s\n", summary);
    if (summary_path != NULL) {
        FILE *f = fopen(summary_path, "w");
        if (f == NULL || fprintf(f, "%s\n", summary) < 0 || fclose(f) != 0) {
            fprintf(stderr, "wmr_fake_loop: cannot write %s: %s\n", summary_path, strerror(errno));
            return 1;
        }
    }
    if (lg != NULL || !no_log) {
        fprintf(stderr, "wmr_fake_loop: logger: %llu pushed, %llu dropped, %llu published, %llu publish errors\n",
                (unsigned long long)st.pushed, (unsigned long long)st.dropped, (unsigned long long)st.published,
                (unsigned long long)st.publish_errors);
    }
    return close_rc == 0 ? 0 : 1;
}
