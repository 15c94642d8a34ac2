/*
 * wmr-controller: the fixed-rate control loop. It wires the HAL, the
 * pure step function (wmr/step.h) and the logger around a clock:
 *
 *     every period (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)):
 *         HAL read -> wmr_step -> HAL write -> cycle record to the sink
 *
 * The sink never blocks (the LCM logger's ring drops and counts when full).
 * docs/control.md describes the options, the statistics and the summary.
 */
#define _GNU_SOURCE

#include <errno.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "file_guard.h"
#include "hal_ideal.h"
#include "loop.h"
#include "run_marker.h"
#include "wmr/config.h"
#include "wmr/hal.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
#include "wmr/plan_synth.h"
#include "wmr/step.h"

#ifdef WMR_HAVE_LOG
#include "wmr/logger.h"
#else
/* Without LCM there is no logger library: the same cycle record, locally. */
typedef struct wmr_log_record {
    int64_t sample_utime;
    double dt_s;
    wmr_step_inputs in;
    wmr_step_outputs out;
} wmr_log_record;
#endif
#ifdef WMR_HAVE_SOCKETCAN
#include "wmr/hal_socketcan.h"
#endif

/* The logger hand-off: a function that takes the cycle's record and returns
 * at once (it must not block, allocate or take a lock the logger holds). */
typedef struct cycle_sink {
    void (*fn)(void *ctx, const wmr_log_record *rec);
    void *ctx;
} cycle_sink;

/* The exit status of a run that a terminating signal stopped (docs/control.md,
 * "Signals and exit status"): the drives were stopped by the controller. Not
 * 128 + signal: a shell reports a process killed by a signal so, and this one
 * was not killed. */
#define WMR_EXIT_SIGNAL 3

/* The signals that end a run (each as SIGTERM does): the loop's next cycle
 * sends WMR_CMD_QUICK_STOP, logs it and leaves. */
static const int STOP_SIGNALS[] = {SIGHUP, SIGINT, SIGQUIT, SIGTERM};

static volatile sig_atomic_t g_stop_signal;

static void on_signal(int sig)
{
    if (g_stop_signal == 0) { /* the first one is the one reported */
        g_stop_signal = sig;
    }
}

static const char *stop_signal_name(int sig)
{
    switch (sig) {
    case SIGHUP: return "SIGHUP";
    case SIGINT: return "SIGINT";
    case SIGQUIT: return "SIGQUIT";
    case SIGTERM: return "SIGTERM";
    default: return "signal";
    }
}

static int64_t now_ns(clockid_t clk)
{
    struct timespec ts;
    clock_gettime(clk, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static struct timespec to_ts(int64_t ns)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(ns / 1000000000);
    ts.tv_nsec = (long)(ns % 1000000000);
    return ts;
}

/* ---- wake-up latency statistics ---------------------------------------------------- */

#define HIST_BINS 12
static const int64_t HIST_EDGES_US[HIST_BINS - 1] = {1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 5000};

typedef struct latency_stats {
    uint64_t n;
    int64_t min_ns, max_ns;
    double sum_ns;
    uint64_t hist[HIST_BINS];
} latency_stats;

static void lat_add(latency_stats *l, int64_t ns)
{
    if (l->n == 0u || ns < l->min_ns) {
        l->min_ns = ns;
    }
    if (l->n == 0u || ns > l->max_ns) {
        l->max_ns = ns;
    }
    l->n++;
    l->sum_ns += (double)ns;
    unsigned b = 0;
    while (b < HIST_BINS - 1 && ns >= HIST_EDGES_US[b] * 1000) {
        ++b;
    }
    l->hist[b]++;
}

static double lat_mean(const latency_stats *l)
{
    return l->n ? l->sum_ns / (double)l->n : 0.0;
}

/* ---- the program ---------------------------------------------------------------------- */

typedef struct run_stats {
    uint64_t cycles, overruns, skipped_periods, hal_read_errors, hal_write_errors;
    uint64_t fault_cycle;     /* loop cycles from 0 (docs/faults.md maps them to SYNCs) */
    uint64_t fault_log_cycle; /* the same cycle as the log and the messages number it: fault_cycle + 1 */
    latency_stats wake, exec;
    double min_rate, max_abs_torque_nm;
    double done_time_s;           /* controller time when the plan was completed (DONE), 0 if never */
    int has_fault;                /* fault_cycle and the fields below are valid */
    double fault_time_s;          /* controller time of the fault cycle */
    uint32_t fault_hal_flags;     /* the step's fault_flags input in that cycle (WMR_HAL_FAULT_*) */
    uint8_t fault_hal_drive_mask; /* the step's fault_drive_mask input in that cycle */
    long long fault_sync;         /* the CAN master's SYNC count in that cycle; -1: not a CAN HAL */
    char fault_hal_text[160];     /* the HAL's first fault text (node, id, value); "" if none */
    int has_hal_stats;
    wmr_hal_stats hal_stats; /* the HAL's counters at the end of the loop */
    int far_from_goal;       /* DONE beyond [control] goal_tolerance_m of the goal (estimate) */
    int stop_signal;         /* the signal whose quick-stop cycle ended the loop; 0: none */
    double wall_s;           /* the loop's wall time */
    uint64_t stop_log_cycle; /* that cycle as the log numbers it (wmr_step calls, from 1) */
} run_stats;

static void write_json(const char *path, const wmr_cli_options *o, const wmr_step_config *cfg,
                       const wmr_step_outputs *out, const run_stats *rs, const double err_f[3],
                       const double *true_err_m, double wall_s)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "wmr-controller: --summary-json %s: %s\n", path, strerror(errno));
        return;
    }
    fprintf(f, "{\n  \"plan\": \"%s\",\n  \"hal\": \"%s\",\n  \"mode\": \"%s\",\n", o->plan, o->hal,
            wmr_scaling_mode_name(cfg->mode));
    fprintf(f, "  \"paper_use_eta_exact\": %d,\n  \"rate_hz\": %.17g,\n  \"free_run\": %d,\n  \"rt\": %d,\n",
            cfg->paper_use_eta_exact, cfg->params.loop.rate_hz, o->free_run, o->rt);
    fprintf(f, "  \"run_state\": \"%s\",\n  \"fault\": \"%s\",\n", wmr_run_state_name(out->run_state),
            wmr_fault_name(out->fault_code));
    fprintf(f, "  \"cycles\": %llu,\n  \"controller_time_s\": %.9g,\n  \"wall_time_s\": %.9g,\n",
            (unsigned long long)rs->cycles, out->time_s, wall_s);
    fprintf(f, "  \"run_duration_s\": %.9g,\n", rs->done_time_s);
    if (rs->stop_signal != 0) {
        fprintf(f, "  \"stop_signal\": \"%s\",\n  \"stop_log_cycle\": %llu,\n", stop_signal_name(rs->stop_signal),
                (unsigned long long)rs->stop_log_cycle);
    } else {
        fprintf(f, "  \"stop_signal\": null,\n  \"stop_log_cycle\": -1,\n");
    }
    /* the fault cycle counts the loop's cycles from 0 (docs/faults.md maps it to the bus's SYNCs) */
    if (rs->has_fault) {
        fprintf(f, "  \"fault_cycle\": %llu,\n  \"fault_log_cycle\": %llu,\n  \"fault_time_s\": %.9g,\n",
                (unsigned long long)rs->fault_cycle, (unsigned long long)rs->fault_log_cycle, rs->fault_time_s);
    } else {
        fprintf(f, "  \"fault_cycle\": -1,\n  \"fault_log_cycle\": -1,\n  \"fault_time_s\": -1,\n");
    }
    fprintf(f, "  \"fault_hal_flags\": %lu,\n  \"fault_hal_drive_mask\": %u,\n", (unsigned long)rs->fault_hal_flags,
            (unsigned)rs->fault_hal_drive_mask);
    fprintf(f, "  \"fault_sync\": %lld,\n  \"fault_hal_text\": \"", rs->has_fault ? rs->fault_sync : -1LL);
    for (const char *p = rs->fault_hal_text; *p != '\0'; ++p) { /* JSON string: escape quotes, backslashes, controls */
        if (*p == '"' || *p == '\\') {
            fprintf(f, "\\%c", *p);
        } else if ((unsigned char)*p < 0x20u) {
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*p);
        } else {
            fputc(*p, f);
        }
    }
    fprintf(f, "\",\n");
    if (rs->has_hal_stats) {
        fprintf(f,
                "  \"hal_stats\": {\"tx_frames\": %llu, \"rx_frames\": %llu, \"tx_enobufs\": %llu, "
                "\"rx_deadline_misses\": %llu, \"error_frames\": %llu, \"unknown_frames\": %llu},\n",
                (unsigned long long)rs->hal_stats.tx_frames, (unsigned long long)rs->hal_stats.rx_frames,
                (unsigned long long)rs->hal_stats.tx_enobufs, (unsigned long long)rs->hal_stats.rx_deadline_misses,
                (unsigned long long)rs->hal_stats.error_frames, (unsigned long long)rs->hal_stats.unknown_frames);
    }
    fprintf(f, "  \"final_pose_est\": [%.9g, %.9g, %.9g],\n", out->est_pose_f[0], out->est_pose_f[1],
            out->est_pose_f[2]);
    fprintf(f, "  \"goal_pose\": [%.9g, %.9g, %.9g],\n", cfg->plan.header.goal_pose[0], cfg->plan.header.goal_pose[1],
            cfg->plan.header.goal_pose[2]);
    fprintf(f, "  \"final_error_est\": [%.9g, %.9g, %.9g],\n", err_f[0], err_f[1], err_f[2]);
    fprintf(f, "  \"final_position_error_est_m\": %.9g,\n", hypot(err_f[0], err_f[1]));
    fprintf(f, "  \"goal_tolerance_m\": %.9g,\n  \"far_from_goal\": %d,\n", cfg->params.control.goal_tolerance_m,
            rs->far_from_goal);
    if (true_err_m != NULL) {
        fprintf(f, "  \"final_position_error_true_m\": %.9g,\n", *true_err_m);
    }
    fprintf(f, "  \"nominal_duration_s\": %.9g,\n  \"eta_paper\": %.9g,\n  \"eta_exact\": %.9g,\n",
            cfg->plan.header.duration_nominal_s, cfg->plan.header.eta_paper, cfg->plan.header.eta_exact);
    fprintf(f, "  \"saturated_cycles\": %u,\n  \"max_abs_torque_nm\": %.9g,\n", out->saturation_count,
            rs->max_abs_torque_nm);
    if (isfinite(rs->min_rate)) { /* JSON has no infinity: null when the run never moved */
        fprintf(f, "  \"min_progress_rate\": %.9g,\n", rs->min_rate);
    } else {
        fprintf(f, "  \"min_progress_rate\": null,\n");
    }
    fprintf(f, "  \"overruns\": %llu,\n  \"skipped_periods\": %llu,\n  \"hal_read_errors\": %llu,\n",
            (unsigned long long)rs->overruns, (unsigned long long)rs->skipped_periods,
            (unsigned long long)rs->hal_read_errors);
    fprintf(f,
            "  \"late_cycles\": %u,\n  \"max_cycle_interval_s\": %.9g,\n  \"max_cycle_gap_s\": %.9g,\n"
            "  \"max_late_stalls\": %u,\n  \"late_window_s\": %.9g,\n",
            out->late_cycles, out->max_dt_s, out->dt_tolerance_s, cfg->max_late_stalls, cfg->late_window_s);
    fprintf(f, "  \"wake_latency_ns\": {\"min\": %lld, \"mean\": %.1f, \"max\": %lld, \"histogram_us\": [",
            (long long)rs->wake.min_ns, lat_mean(&rs->wake), (long long)rs->wake.max_ns);
    for (unsigned b = 0; b < HIST_BINS; ++b) {
        fprintf(f, "%s{\"below_us\": %lld, \"count\": %llu}", b ? ", " : "",
                b < HIST_BINS - 1 ? (long long)HIST_EDGES_US[b] : -1LL, (unsigned long long)rs->wake.hist[b]);
    }
    fprintf(f, "]},\n  \"cycle_exec_ns\": {\"min\": %lld, \"mean\": %.1f, \"max\": %lld}\n}\n",
            (long long)rs->exec.min_ns, lat_mean(&rs->exec), (long long)rs->exec.max_ns);
    fclose(f);
}

static void print_hist(const char *what, const latency_stats *l)
{
    printf("%s: min %.1f us, mean %.1f us, max %.1f us over %llu cycles\n", what, 1e-3 * (double)l->min_ns,
           1e-3 * lat_mean(l), 1e-3 * (double)l->max_ns, (unsigned long long)l->n);
    for (unsigned b = 0; b < HIST_BINS; ++b) {
        if (b < HIST_BINS - 1) {
            printf("  %s%5lld us: %llu\n", "< ", (long long)HIST_EDGES_US[b], (unsigned long long)l->hist[b]);
        } else {
            printf("  >=%5lld us: %llu\n", (long long)HIST_EDGES_US[b - 1], (unsigned long long)l->hist[b]);
        }
    }
}

/* An output that is an input (or the other output) under another spelling:
 * cli.c has compared the spellings, this compares the files. */
static int outputs_overwrite(const wmr_cli_options *o)
{
    wmr_cli_file out[2], in[2];
    const size_t no = wmr_cli_outputs(o, out), ni = wmr_cli_inputs(o, in);
    for (size_t a = 0; a < no; ++a) {
        for (size_t b = 0; b < ni; ++b) {
            if (wmr_same_file(out[a].path, in[b].path)) {
                fprintf(stderr,
                        "wmr-controller: %s %s and %s %s name the same file: the output would overwrite "
                        "the input\n",
                        out[a].option, out[a].path, in[b].option, in[b].path);
                return 1;
            }
        }
    }
    if (no == 2u && wmr_same_file(out[0].path, out[1].path)) {
        fprintf(stderr, "wmr-controller: %s %s and %s %s name the same file: one output would overwrite the other\n",
                out[0].option, out[0].path, out[1].option, out[1].path);
        return 1;
    }
    return 0;
}

/* The backend's resources (the ideal HAL has none of its own). */
static void destroy_hal(wmr_hal *hal, int is_ideal)
{
#ifdef WMR_HAVE_SOCKETCAN
    if (!is_ideal) {
        wmr_hal_socketcan_destroy(hal);
    }
#else
    (void)hal;
    (void)is_ideal;
#endif
}

#ifdef WMR_HAVE_SOCKETCAN
/* One controller per CAN interface (docs/deploy.md): the interface's lock
 * file, taken before the socket is opened. 0: locked (*fd holds it), or no
 * lock could be taken for another reason than a holder (warned); -1: another
 * process holds it (said, naming its pid). */
static int lock_can_iface(const char *iface, int *fd)
{
    char path[4096], msg[4200];
    *fd = -1;
    if (wmr_can_lock_path(iface, path, sizeof path) < 0) {
        fprintf(stderr,
                "wmr-controller: --hal socketcan:%s: no lock file name for this interface (WMR_LOCK_DIR '%s')\n", iface,
                getenv("WMR_LOCK_DIR") != NULL ? getenv("WMR_LOCK_DIR") : "");
        return -1;
    }
    pid_t holder = 0;
    const int rc = wmr_lock_file(path, fd, &holder, msg, sizeof msg);
    if (rc == -EWOULDBLOCK) {
        fprintf(stderr,
                "wmr-controller: --hal socketcan:%s: %s: another controller drives this interface; not started\n",
                iface, msg);
        return -1;
    }
    if (rc != 0) {
        fprintf(stderr,
                "wmr-controller: --hal socketcan:%s: warning: %s: running without the interface lock "
                "(WMR_LOCK_DIR names a writable directory, docs/deploy.md)\n",
                iface, msg);
    }
    return 0;
}
#endif

#ifdef WMR_HAVE_LOG
/* One writer per log file (docs/logging.md): the lock is taken before the
 * logger opens (and with mode=w truncates) the file. 0: locked (*fd holds
 * it); -1: refused, said (naming the holder's pid). */
static int lock_log_file(const char *url, const char *path, int *fd)
{
    char msg[WMR_CLI_PATH_MAX + 128u];
    pid_t holder = 0;
    const int rc = wmr_lock_file(path, fd, &holder, msg, sizeof msg);
    if (rc == -EWOULDBLOCK) {
        fprintf(stderr, "wmr-controller: --lcm %s: %s: another controller writes this log; not started\n", url, msg);
        return -1;
    }
    if (rc != 0) {
        fprintf(stderr, "wmr-controller: --lcm %s: %s: not started\n", url, msg);
        return -1;
    }
    return 0;
}
#endif

/* ---- the unclean-exit marker (docs/control.md, "Restart safety") ------------------------- */

/* The marker's text on one line, "pid 12; start_time ...; plan ...; hal ...",
 * into line (cut at line_len - 1). */
static void marker_one_line(const char *text, char *line, size_t line_len)
{
    size_t n = 0u;
    for (const char *p = text; *p != '\0' && n + 3u < line_len; ++p) {
        if (*p == '\n') {
            if (p[1] != '\0') {
                line[n++] = ';';
                line[n++] = ' ';
            }
        } else {
            line[n++] = ((unsigned char)*p < 0x20u) ? ' ' : *p;
        }
    }
    line[n] = '\0';
}

/* --ack-unclean-exit: says what the marker says, removes it. The exit status. */
static int ack_unclean_exit(const wmr_cli_options *o)
{
    char path[WMR_RUN_MARKER_PATH_MAX], text[WMR_RUN_MARKER_TEXT_MAX], err[WMR_RUN_MARKER_PATH_MAX + 128u];
    if (wmr_run_marker_path(o->state_dir, path, sizeof path) != 0) {
        fprintf(stderr, "wmr-controller: --ack-unclean-exit: the state directory's name is too long\n");
        return 2;
    }
    const int rc = wmr_run_marker_read(path, text, sizeof text);
    if (rc == -ENOENT) {
        printf("wmr-controller: no unclean-exit marker at %s: nothing to acknowledge\n", path);
        return 0;
    }
    if (rc != 0) {
        fprintf(stderr, "wmr-controller: --ack-unclean-exit: %s: cannot read the marker: %s\n", path, strerror(-rc));
        return 2;
    }
    char line[WMR_RUN_MARKER_TEXT_MAX + 64u];
    marker_one_line(text, line, sizeof line);
    if (wmr_run_marker_remove(path, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-controller: --ack-unclean-exit: %s\n", err);
        return 2;
    }
    printf("wmr-controller: acknowledged the unclean exit of the run recorded in %s (%s): marker removed; "
           "the next run takes the robot to stand at its plan's start pose\n",
           path, line);
    return 0;
}

/* The marker applies with a real robot always and with the simulated one when
 * --state-dir asks for it. 0: no marker is there (or it does not apply);
 * 2: refused, said. */
static int check_no_marker(const wmr_cli_options *o, int applies, char *path, size_t path_len)
{
    path[0] = '\0';
    if (!applies) {
        return 0;
    }
    if (wmr_run_marker_path(o->state_dir, path, path_len) != 0) {
        fprintf(stderr, "wmr-controller: --state-dir: the state directory's name is too long\n");
        return 2;
    }
    char text[WMR_RUN_MARKER_TEXT_MAX], dir[WMR_RUN_MARKER_PATH_MAX];
    (void)snprintf(dir, sizeof dir, "%.*s", (int)(strlen(path) - sizeof WMR_RUN_MARKER_NAME), path);
    const int rc = wmr_run_marker_read(path, text, sizeof text);
    if (rc == -ENOENT) {
        /* the marker must be possible before anything moves: said now, not after the HAL's set-up */
        if (access(dir, W_OK | X_OK) != 0) {
            fprintf(stderr,
                    "wmr-controller: state directory %s (%s): %s: the unclean-exit marker cannot be kept there; "
                    "not started (--state-dir DIR names a writable directory)\n",
                    dir, o->state_dir != NULL ? "--state-dir" : "$STATE_DIRECTORY or the default", strerror(errno));
            return 2;
        }
        return 0;
    }
    /* the acknowledge command as the operator types it: --state-dir unless the default */
    const int is_default = strcmp(dir, "/var/lib/wmr") == 0;
    if (rc != 0) {
        fprintf(stderr, "wmr-controller: %s: cannot read the unclean-exit marker: %s; not started\n", path,
                strerror(-rc));
        return 2;
    }
    char line[WMR_RUN_MARKER_TEXT_MAX + 64u];
    marker_one_line(text, line, sizeof line);
    fprintf(stderr,
            "wmr-controller: %s: unclean-exit marker (%s): that run did not end cleanly (crash, SIGKILL or "
            "power loss), the drives were not stopped by the controller and the robot's pose is unknown; "
            "not started. Check the robot, then acknowledge: wmr-controller --ack-unclean-exit%s%s\n",
            path, line, is_default ? "" : " --state-dir ", is_default ? "" : dir);
    return 2;
}

/* ---- main: load the plan, open the HAL and the log, set up real time, run, report ---- */

/* What main() wires together. */
typedef struct controller {
    wmr_cli_options o;
    wmr_params params;
    wmr_plan plan;
    wmr_plan_sample *storage; /* the plan's samples, allocated once before the loop */
    wmr_step_config cfg;
    char marker[WMR_RUN_MARKER_PATH_MAX]; /* the unclean-exit marker's path; "" when none applies */
    double period_s;
    int64_t period_ns;
    wmr_hal hal;
    int is_ideal;
    int can_lock_fd; /* held to the end: docs/deploy.md */
    cycle_sink sink;
#ifdef WMR_HAVE_LOG
    wmr_logger *logger;
    int log_lock_fd; /* held to the end: docs/logging.md */
#endif
} controller;

static wmr_step_state g_step; /* 6.5 kB: not on the stack */
static wmr_hal_ideal g_ideal; /* the in-process plant of --hal ideal */

/* Everything main() opened, in reverse order; safe on a partly opened one. */
static void release(controller *c)
{
#ifdef WMR_HAVE_LOG
    if (c->logger != NULL) {
        (void)wmr_logger_close(c->logger);
        c->logger = NULL;
    }
    if (c->log_lock_fd >= 0) {
        (void)close(c->log_lock_fd);
    }
#endif
    if (c->hal.ops != NULL) {
        destroy_hal(&c->hal, c->is_ideal);
    }
    if (c->can_lock_fd >= 0) {
        (void)close(c->can_lock_fd);
    }
    free(c->storage);
    c->storage = NULL;
}

/* The plan (the built-in one, or a file) and the step on it. 0, or -1 (said). */
static int load_plan(controller *c)
{
    char err[WMR_ERR_LEN];
    const wmr_cli_options *o = &c->o;
    if (o->plan_builtin) {
        wmr_synth_spec spec;
        wmr_synth_paper_spec(&spec, 4001u);
        c->storage = calloc(spec.sample_count, sizeof *c->storage);
        if (c->storage == NULL ||
            wmr_synth_plan(&c->params, &spec, c->storage, spec.sample_count, &c->plan, err, sizeof err) != 0) {
            fprintf(stderr, "wmr-controller: %s: %s\n", o->plan, c->storage ? err : "out of memory");
            return -1;
        }
    } else {
        wmr_plan_header h;
        if (wmr_plan_peek_file(o->plan, &h, err, sizeof err) != 0) {
            fprintf(stderr, "wmr-controller: %s\n", err);
            return -1;
        }
        c->storage = calloc(h.sample_count, sizeof *c->storage);
        if (c->storage == NULL) {
            fprintf(stderr, "wmr-controller: %s: out of memory for %u samples\n", o->plan, h.sample_count);
            return -1;
        }
        if (wmr_plan_load_file(o->plan, &c->params, c->storage, h.sample_count, &c->plan, err, sizeof err) != 0) {
            fprintf(stderr, "wmr-controller: %s\n", err);
            return -1;
        }
    }
    wmr_step_config_defaults(&c->cfg, &c->params, &c->plan);
    if (o->mode != NULL) {
        c->cfg.mode = o->scaling;
        c->cfg.paper_use_eta_exact = o->paper_use_eta_exact;
    }
    if (wmr_step_init(&g_step, &c->cfg, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-controller: %s (plan %s)\n", err, o->plan);
        return -1;
    }
    return 0;
}

/* The HAL backend: the in-process plant, or the CAN drives. 0, or -1 (said). */
static int open_hal(controller *c)
{
    const wmr_cli_options *o = &c->o;
    if (o->hal_kind == WMR_CLI_HAL_IDEAL) {
        wmr_params plant = c->params;
        if (o->has_load) {
            plant.robot.load_mass_kg = o->load_mass_kg;
        }
        wmr_hal_ideal_init(&g_ideal, &plant, c->plan.header.start_pose, c->period_s);
        c->hal.ops = wmr_hal_ideal_ops();
        c->hal.ctx = &g_ideal;
        c->is_ideal = 1;
        return 0;
    }
#ifdef WMR_HAVE_SOCKETCAN
    char err[WMR_ERR_LEN];
    if (lock_can_iface(o->can_iface, &c->can_lock_fd) != 0) {
        return -1;
    }
    if (wmr_hal_socketcan_create(&c->hal, o->can_iface, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-controller: --hal %s: %s\n", o->hal, err);
        c->hal.ops = NULL;
        return -1;
    }
    return 0;
#else
    fprintf(stderr, "wmr-controller: --hal %s: built without the SocketCAN backend\n", o->hal);
    return -1;
#endif
}

/* The LCM logger, unless --no-log. 0, or -1 (said): a log asked for and
 * not written is a start-up error, not a run without a log. */
static int open_log(controller *c)
{
    const wmr_cli_options *o = &c->o;
#ifdef WMR_HAVE_LOG
    if (!o->no_log && o->lcm_file[0] != '\0' && lock_log_file(o->lcm_url, o->lcm_file, &c->log_lock_fd) != 0) {
        return -1;
    }
    if (!o->no_log) {
        char err[WMR_ERR_LEN];
        if (wmr_logger_open(&c->logger, o->lcm_url, &c->params, err, sizeof err) != 0) {
            fprintf(stderr, "wmr-controller: %s: cannot log, not started (--no-log runs without a log)\n", err);
            c->logger = NULL;
            return -1;
        }
        c->sink.fn = wmr_logger_sink;
        c->sink.ctx = c->logger;
    }
#else
    if (!o->no_log) {
        fprintf(stderr, "wmr-controller: built without LCM: no logging (--no-log to silence this)\n");
    }
#endif
    return 0;
}

/* The stop signals, and with --rt SCHED_FIFO and locked memory (warned,
 * not fatal, when not permitted). */
static void setup_rt(const controller *c)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    for (size_t k = 0; k < sizeof STOP_SIGNALS / sizeof STOP_SIGNALS[0]; ++k) {
        (void)sigaction(STOP_SIGNALS[k], &sa, NULL);
    }
    if (!c->o.rt) {
        return;
    }
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = c->params.loop.rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        fprintf(stderr,
                "wmr-controller: --rt: SCHED_FIFO priority %d not permitted (%s): running with the "
                "normal scheduler. Run as root, give the binary CAP_SYS_NICE (setcap "
                "cap_sys_nice,cap_ipc_lock+ep) or raise RLIMIT_RTPRIO (/etc/security/limits.conf).\n",
                sp.sched_priority, strerror(errno));
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr,
                "wmr-controller: --rt: mlockall not permitted (%s): memory may be paged out "
                "(needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK).\n",
                strerror(errno));
    }
}

/* The HAL's start (the drives' boot: docs/can.md), with the marker saying a
 * run is on from here until the drives are stopped. 0, or -1 (said). */
static int start_drives(controller *c)
{
    char merr[WMR_RUN_MARKER_PATH_MAX + 160u]; /* the marker's messages (a path and the cause) */
    if (c->marker[0] != '\0' && wmr_run_marker_create(c->marker, c->o.plan, c->o.hal, merr, sizeof merr) != 0) {
        fprintf(stderr, "wmr-controller: %s; not started (--state-dir DIR names a writable directory)\n", merr);
        return -1;
    }
    if (c->hal.ops->start(c->hal.ctx, &c->params) == 0) {
        return 0;
    }
    const char *why = c->hal.ops->error_text(c->hal.ctx);
    fprintf(stderr, "wmr-controller: HAL %s: start failed%s%s\n", c->hal.ops->name, why[0] ? ": " : "", why);
    c->hal.ops->stop(c->hal.ctx);
    if (c->marker[0] != '\0' && wmr_run_marker_remove(c->marker, merr, sizeof merr) != 0) {
        fprintf(stderr, "wmr-controller: %s\n", merr);
    }
    return -1;
}

/* One step on a scratch copy touches the code and data pages the loop uses,
 * so that the first cycles are not late because of page faults. */
static void warm_up(const controller *c)
{
    static wmr_step_state scratch;
    scratch = g_step;
    wmr_step_inputs in0;
    memset(&in0, 0, sizeof in0);
    in0.fresh_mask = 3u;
    wmr_step_outputs o0;
    for (int k = 0; k < 3; ++k) {
        in0.command = (k == 1) ? WMR_CMD_START : WMR_CMD_NONE;
        wmr_step(&scratch, &c->cfg, &in0, c->period_s, &o0);
    }
}

/* The loop's schedule on CLOCK_MONOTONIC: the cycles' deadlines, and the
 * previous cycle's scheduled and actual instants. */
typedef struct schedule {
    int64_t t_start, next, prev_sched, prev_wake;
} schedule;

/* Waits for cycle c's deadline (not in --free-run) and returns its dt: the
 * time between the cycles' scheduled instants (wake-up jitter is latency,
 * counted, not a longer period), or for a late cycle (the measured interval
 * since the previous wake-up exceeds the scheduled one by more than half a
 * period: a late wake-up, or a cycle after a long one) the measured interval:
 * the wheels turned for that long (docs/control.md, "Late cycles"). */
static double wait_cycle(const controller *c, schedule *s, uint64_t cyc, run_stats *rs, int64_t *wake,
                         int64_t *wake_latency_ns)
{
    const int free_run = c->o.free_run;
    if (!free_run) {
        /* a signal does not cut the sleep short: its cycle comes at the
         * deadline, within a period, on the schedule the drives expect */
        const struct timespec ts = to_ts(s->next);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
    }
    *wake = now_ns(CLOCK_MONOTONIC);
    /* the wake-up latency against this cycle's deadline; an early return of the
     * sleep, should it return before the deadline, is no latency: 0, and not in the statistics */
    *wake_latency_ns = (free_run || *wake < s->next) ? 0 : *wake - s->next;
    if (!free_run && *wake >= s->next) {
        lat_add(&rs->wake, *wake_latency_ns);
    }
    const int64_t sched_ns = s->next - s->prev_sched, meas_ns = *wake - s->prev_wake;
    const int measured = cyc > 0 && !free_run && meas_ns - sched_ns > c->period_ns / 2;
    s->prev_sched = s->next;
    s->prev_wake = *wake;
    return (free_run || cyc == 0) ? c->period_s : 1e-9 * (double)(measured ? meas_ns : sched_ns);
}

/* The next deadline after a cycle that woke at wake (its deadline slot) and
 * ended at end: an overrun is a cycle that ended after the next one was due;
 * a late cycle re-anchors the schedule a period after its wake-up (or at its
 * end), so that the next interval is a whole period again, never a fraction
 * the step would take for a broken clock; the slots in between are skipped
 * (counted). */
static void reschedule(const controller *c, schedule *s, int64_t slot, int64_t wake, int64_t end, run_stats *rs)
{
    const int64_t p = c->period_ns;
    s->next += p;
    if (c->o.free_run) {
        return;
    }
    if (end > s->next) {
        rs->overruns++;
    }
    if (wake - slot > p / 2 || end > s->next + p) {
        const int64_t anchor = (wake + p > end) ? wake + p : end;
        if (anchor > s->next) {
            rs->skipped_periods += (uint64_t)((anchor - s->next) / p);
            s->next = anchor;
            s->prev_sched = s->next - p; /* the new grid's previous instant */
        }
    }
}

/* The cycle's record to the logger's sink (it never blocks). */
static void log_cycle(const controller *c, const wmr_loop_io *io, const wmr_step_outputs *out, double dt_s,
                      const run_stats *rs, uint64_t cyc, int64_t wake_latency_ns, int64_t exec_ns,
                      wmr_hal_stats *hal_stats_sample)
{
    wmr_log_record rec;
    memset(&rec, 0, sizeof rec);
    rec.sample_utime = now_ns(CLOCK_REALTIME) / 1000;
    rec.dt_s = dt_s;
    rec.in = io->in;
    rec.out = *out;
#ifdef WMR_HAVE_LOG
    rec.emcy_code[0] = io->fb.emcy_code[0];
    rec.emcy_code[1] = io->fb.emcy_code[1];
    rec.loop.wake_latency_ns = wake_latency_ns;
    rec.loop.cycle_exec_ns = exec_ns;
    rec.loop.wake_latency_min_ns = rs->wake.min_ns;
    rec.loop.wake_latency_max_ns = rs->wake.max_ns;
    rec.loop.wake_latency_mean_ns = lat_mean(&rs->wake);
    rec.loop.overruns = rs->overruns;
    /* the HAL's counters are sampled every 100th cycle (they are slow-changing
     * and the call walks the backend); every record carries the latest sample */
    if (c->hal.ops->get_stats != NULL && (cyc % 100u) == 0u) {
        c->hal.ops->get_stats(c->hal.ctx, hal_stats_sample);
    }
    rec.hal = *hal_stats_sample;
#else
    (void)rs;
    (void)cyc;
    (void)wake_latency_ns;
    (void)exec_ns;
    (void)hal_stats_sample;
#endif
    c->sink.fn(c->sink.ctx, &rec);
}

/* The first fault of the run (a quick stop asked for is not one): said,
 * with its cause, and recorded for the summary. */
static void note_fault(const controller *c, const wmr_loop_io *io, const wmr_step_outputs *out, double dt_s,
                       uint64_t cyc, run_stats *rs)
{
    /* the cycle as the log numbers it: wmr_step calls since init, from 1 (docs/control.md) */
    fprintf(stderr, "wmr-controller: FAULT %s at cycle %llu (t = %.3f s): zero torque, quick stop%s\n",
            wmr_fault_name(out->fault_code), (unsigned long long)out->cycle, out->time_s,
            c->o.duration_s > 0.0 ? "; the loop holds the safe state until --duration ends" : "");
    if (out->fault_code == WMR_FAULT_CYCLE_GAP) {
        fprintf(stderr,
                "wmr-controller: lateness beyond the tolerance: a cycle interval of %.3f ms, "
                "at most %.3f ms (loop.max_cycle_gap_s)\n",
                1e3 * dt_s, 1e3 * out->dt_tolerance_s);
    } else if (out->fault_code == WMR_FAULT_LATE_PERSISTENT) {
        fprintf(stderr,
                "wmr-controller: persistent lateness beyond the tolerance: %u late cycles whose "
                "drift adds up to %.2f stalls of %.3f ms, more than %u per %.3g s "
                "(loop.max_late_stalls per loop.late_window_s)\n",
                out->late_cycles, out->late_load, 1e3 * out->dt_tolerance_s, c->cfg.max_late_stalls,
                c->cfg.late_window_s);
    }
    rs->fault_cycle = cyc;
    rs->fault_log_cycle = out->cycle;
    rs->has_fault = 1;
    rs->fault_time_s = out->time_s;
    rs->fault_hal_flags = io->in.fault_flags;
    rs->fault_hal_drive_mask = io->in.fault_drive_mask;
    wmr_hal_stats hs;
    memset(&hs, 0, sizeof hs);
    if (c->hal.ops->get_stats != NULL) {
        c->hal.ops->get_stats(c->hal.ctx, &hs);
    }
    rs->fault_sync = (hs.sync_count > 0u) ? (long long)hs.sync_count : -1;
    const char *t = c->hal.ops->error_text(c->hal.ctx);
    snprintf(rs->fault_hal_text, sizeof rs->fault_hal_text, "%s", t);
    if (t[0] != '\0') {
        fprintf(stderr, "wmr-controller: HAL: %s\n", t);
    }
}

/* The run's statistics of one cycle. */
static void account(run_stats *rs, const wmr_step_outputs *out, int64_t exec_ns)
{
    lat_add(&rs->exec, exec_ns);
    rs->cycles++;
    if (out->run_state == WMR_RUN_RUNNING && out->sdot_m_s > 0.05) {
        rs->min_rate = fmin(rs->min_rate, out->progress_rate);
    }
    rs->max_abs_torque_nm = fmax(rs->max_abs_torque_nm, fmax(fabs(out->torque_nm[0]), fabs(out->torque_nm[1])));
}

/* The loop, at the fixed rate until the plan is done (and its hold released),
 * a fault (without --duration), --duration, or a stop signal. A stop signal
 * (or one before the loop) is answered by the next cycle, past --duration
 * too: zero torque and quick stop, logged, then the loop ends
 * (docs/control.md, "Signals and exit status"). Returns 1 after a fault, else 0. */
static int run_loop(controller *c, run_stats *rs, wmr_step_outputs *out)
{
    const double max_s = (c->o.duration_s > 0.0) ? c->o.duration_s : 600.0;
    /* the duration is schedule time: cycles run plus periods skipped */
    const int64_t max_ns = (int64_t)llround(1e9 * max_s);
    const int64_t read_timeout_ns = (c->o.read_timeout_ms > 0.0) ? (int64_t)llround(1e6 * c->o.read_timeout_ms)
                                                                 : (c->o.free_run ? 100000000 : c->period_ns / 2);
    schedule s;
    s.t_start = now_ns(CLOCK_MONOTONIC);
    s.next = s.t_start + c->period_ns;
    s.prev_sched = s.prev_wake = s.t_start;
    wmr_hal_stats hal_stats_sample;
    memset(&hal_stats_sample, 0, sizeof hal_stats_sample);
    int fault = 0;
    for (uint64_t cyc = 0; g_stop_signal != 0 || s.next - s.t_start <= max_ns; ++cyc) {
        const int64_t slot = s.next;
        int64_t wake = 0, wake_latency_ns = 0;
        const double dt_s = wait_cycle(c, &s, cyc, rs, &wake, &wake_latency_ns);
        const int stop_sig = (int)g_stop_signal; /* read once: this cycle is the stop cycle */
        if (c->is_ideal) {
            g_ideal.dt_s = dt_s; /* the simulated robot moves on during a late cycle, as a real one does */
        }
        /* the cycle's body (loop.c): read, the step's inputs, step, write */
        wmr_loop_io io;
        wmr_loop_sense(&c->hal, wake + read_timeout_ns, wmr_loop_command_at(cyc, stop_sig != 0), &io);
        rs->hal_read_errors += io.read_rc < 0;
        wmr_loop_act(&c->hal, &g_step, &c->cfg, dt_s, &io, out);
        rs->hal_write_errors += io.write_rc < 0;
        const int64_t end = now_ns(CLOCK_MONOTONIC);
        account(rs, out, end - wake);
        /* before the hand-off, so that the record counts this cycle's overrun */
        reschedule(c, &s, slot, wake, end, rs);
        if (c->sink.fn != NULL) {
            log_cycle(c, &io, out, dt_s, rs, cyc, wake_latency_ns, end - wake, &hal_stats_sample);
        }
        if (out->run_state == WMR_RUN_FAULT && out->fault_code != WMR_FAULT_QUICK_STOP && !fault) {
            note_fault(c, &io, out, dt_s, cyc, rs);
            fault = 1;
        }
        if (stop_sig != 0) {
            rs->stop_signal = stop_sig;
            rs->stop_log_cycle = out->cycle;
            break; /* the quick-stop cycle is sent and logged */
        }
        if (out->run_state == WMR_RUN_FAULT && !(c->o.duration_s > 0.0)) {
            break; /* without --duration the program ends in the safe state */
        }
        if (out->run_state == WMR_RUN_DONE && !(rs->done_time_s > 0.0)) {
            rs->done_time_s = out->time_s;
        }
        if (out->run_state == WMR_RUN_DONE && out->hold_released) {
            break;
        }
    }
    rs->wall_s = 1e-9 * (double)(now_ns(CLOCK_MONOTONIC) - s.t_start);
    return fault;
}

/* The clean shutdown: zero torque (a quick stop stays one), the HAL's stop,
 * the marker removed (the drives are in the safe state, stopped by the
 * controller: a clean end), the log closed. */
static void stop_drives(controller *c, run_stats *rs, const wmr_step_outputs *out)
{
    if (c->hal.ops->get_stats != NULL) {
        c->hal.ops->get_stats(c->hal.ctx, &rs->hal_stats);
        rs->has_hal_stats = 1;
    }
    const wmr_hal_command zero = {{0.0, 0.0}, out->quick_stop};
    (void)c->hal.ops->write(c->hal.ctx, &zero);
    c->hal.ops->stop(c->hal.ctx);
    if (rs->stop_signal != 0) {
        printf("wmr-controller: stopped by %s: zero torque and quick stop in cycle %llu (logged), drives stopped\n",
               stop_signal_name(rs->stop_signal), (unsigned long long)rs->stop_log_cycle);
    }
    char merr[WMR_RUN_MARKER_PATH_MAX + 160u];
    if (c->marker[0] != '\0' && wmr_run_marker_remove(c->marker, merr, sizeof merr) != 0) {
        fprintf(stderr, "wmr-controller: warning: %s: the next start will refuse until it is acknowledged\n", merr);
    }
#ifdef WMR_HAVE_LOG
    if (c->logger != NULL) {
        wmr_logger_stats ls;
        wmr_logger_get_stats(c->logger, &ls);
        (void)wmr_logger_close(c->logger);
        c->logger = NULL;
        printf("log: %llu records, %llu dropped, %llu messages published\n", (unsigned long long)ls.pushed,
               (unsigned long long)ls.dropped, (unsigned long long)ls.published);
    }
#endif
}

/* The summary on stdout (and --summary-json). A completed plan is judged by
 * where it ended: this holds with the tracking check off too (docs/control.md,
 * "Exit"). */
static void report(const controller *c, run_stats *rs, const wmr_step_outputs *out)
{
    const wmr_plan_header *ph = &c->plan.header;
    const double *g = ph->goal_pose;
    const double err_f[3] = {out->est_pose_f[0] - g[0], out->est_pose_f[1] - g[1], out->est_pose_f[2] - g[2]};
    const double deg = 57.29577951308232;
    printf("run: %s%s%s after %llu cycles, controller time %.3f s (nominal %.3f s, T/eta_paper %.3f s, "
           "T/eta_exact %.3f s), wall %.3f s\n",
           wmr_run_state_name(out->run_state), out->fault_code ? " " : "",
           out->fault_code ? wmr_fault_name(out->fault_code) : "", (unsigned long long)rs->cycles, out->time_s,
           ph->duration_nominal_s, ph->duration_nominal_s / ph->eta_paper, ph->duration_nominal_s / ph->eta_exact,
           rs->wall_s);
    if (rs->done_time_s > 0.0) {
        printf("plan completed in %.3f s (%.3f x nominal)\n", rs->done_time_s,
               rs->done_time_s / ph->duration_nominal_s);
    }
    printf("final pose estimate (%.4f m, %.4f m, %.3f deg), goal (%.4f m, %.4f m, %.3f deg)\n", out->est_pose_f[0],
           out->est_pose_f[1], out->est_pose_f[2] * deg, g[0], g[1], g[2] * deg);
    printf("final position error (estimate vs goal) %.3f mm: (%.3f, %.3f) mm, %.4f deg\n",
           1e3 * hypot(err_f[0], err_f[1]), 1e3 * err_f[0], 1e3 * err_f[1], err_f[2] * deg);
    rs->far_from_goal =
        out->run_state == WMR_RUN_DONE && hypot(err_f[0], err_f[1]) > c->params.control.goal_tolerance_m;
    if (rs->far_from_goal) {
        fprintf(stderr,
                "wmr-controller: plan completed far from the goal: final position error (estimate) %.3f m > "
                "[control] goal_tolerance_m = %.3f m: a failure (exit 1)\n",
                hypot(err_f[0], err_f[1]), c->params.control.goal_tolerance_m);
    }
    double true_err = 0.0;
    if (c->is_ideal) {
        true_err = hypot(g_ideal.pose_f[0] - g[0], g_ideal.pose_f[1] - g[1]);
        printf("final position error (simulated truth vs goal) %.3f mm\n", 1e3 * true_err);
    }
    printf("torques: max |command| %.2f N m, saturated cycles %u; scaler %s, min progress rate %.3f\n",
           rs->max_abs_torque_nm, out->saturation_count, wmr_scaling_mode_name(c->cfg.mode),
           isfinite(rs->min_rate) ? rs->min_rate : 1.0);
    printf("loop: %llu cycles, %llu overruns, %llu skipped periods, HAL read errors %llu, write errors %llu\n",
           (unsigned long long)rs->cycles, (unsigned long long)rs->overruns, (unsigned long long)rs->skipped_periods,
           (unsigned long long)rs->hal_read_errors, (unsigned long long)rs->hal_write_errors);
    printf("late cycles: %u (interval above 2 periods, run with the measured dt), largest interval %.3f ms, "
           "tolerance %.3f ms, drift of at most %u such stalls per %.3g s\n",
           out->late_cycles, 1e3 * out->max_dt_s, 1e3 * out->dt_tolerance_s, c->cfg.max_late_stalls,
           c->cfg.late_window_s);
    if (out->run_state == WMR_RUN_FAULT) {
        /* a stop signal's quick stop is numbered by its cycle, not as a fault */
        const uint64_t at = (rs->has_fault || rs->stop_signal == 0) ? rs->fault_log_cycle : rs->stop_log_cycle;
        printf("fault: %s at cycle %llu\n", wmr_fault_name(out->fault_code), (unsigned long long)at);
    }
    print_hist("cycle execution (read + step + write + log hand-off)", &rs->exec);
    if (!c->o.free_run) {
        print_hist("wake-up latency", &rs->wake);
    }
    if (c->o.summary_json != NULL) {
        write_json(c->o.summary_json, &c->o, &c->cfg, out, rs, err_f, c->is_ideal ? &true_err : NULL, rs->wall_s);
    }
}

/* docs/control.md, "Exit": 1 after a fault (also when a signal came
 * after it), WMR_EXIT_SIGNAL after a stop signal, 1 when the plan was not
 * completed (without --duration) or ended far from the goal, else 0. */
static int exit_status(const controller *c, const run_stats *rs, const wmr_step_outputs *out, int fault)
{
    if (fault) {
        return 1;
    }
    if (rs->stop_signal != 0) {
        return WMR_EXIT_SIGNAL;
    }
    if (!(out->run_state == WMR_RUN_DONE || c->o.duration_s > 0.0) || rs->far_from_goal) {
        return 1;
    }
    return 0;
}

/* The set-up before the loop: configuration, plan and step, the last run's
 * marker (checked before the logger truncates its log), the HAL, the log.
 * 0, or 2 (said; what was opened is released). */
static int set_up(controller *c)
{
    char err[WMR_ERR_LEN];
    wmr_config_defaults(&c->params);
    if (c->o.config != NULL && wmr_config_load(c->o.config, &c->params, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-controller: %s\n", err);
        return 2;
    }
    c->period_s = 1.0 / c->params.loop.rate_hz;
    c->period_ns = (int64_t)llround(1e9 * c->period_s);
    if (load_plan(c) != 0 ||
        check_no_marker(&c->o, c->o.hal_kind != WMR_CLI_HAL_IDEAL || c->o.state_dir != NULL, c->marker,
                        sizeof c->marker) != 0 ||
        open_hal(c) != 0 || open_log(c) != 0) {
        release(c);
        return 2;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static controller c; /* the plan's storage and the HAL: released by release() */
    char err[WMR_ERR_LEN];
    c.can_lock_fd = -1;
#ifdef WMR_HAVE_LOG
    c.log_lock_fd = -1;
#endif
    const int prc = wmr_cli_parse(argc, argv, &c.o, err, sizeof err);
    if (prc == 1) {
        wmr_cli_usage(stdout);
        return 0;
    }
    if (prc != 0) {
        fprintf(stderr, "wmr-controller: %s\n", err);
        return 2;
    }
    /* a closed LCM or CAN socket's peer is an error return, not the end of the run */
    (void)signal(SIGPIPE, SIG_IGN);
    if (c.o.ack_unclean_exit) {
        return ack_unclean_exit(&c.o);
    }
    if (outputs_overwrite(&c.o) || set_up(&c) != 0) { /* outputs checked before anything is written */
        return 2;
    }
    setup_rt(&c);
    if (start_drives(&c) != 0) {
        release(&c);
        return 2;
    }
    printf("wmr-controller: plan %s (%u samples, %.3f m, nominal %.3f s), mode %s%s, HAL %s, %.0f Hz%s%s\n", c.o.plan,
           c.plan.header.sample_count, c.plan.header.length_m, c.plan.header.duration_nominal_s,
           wmr_scaling_mode_name(c.cfg.mode), c.cfg.paper_use_eta_exact ? " (eta_exact)" : "", c.o.hal,
           c.params.loop.rate_hz, c.o.free_run ? ", free-run" : "", c.o.rt ? ", rt" : "");
    warm_up(&c);

    run_stats rs;
    memset(&rs, 0, sizeof rs);
    rs.min_rate = HUGE_VAL;
    wmr_step_outputs out;
    memset(&out, 0, sizeof out);
    const int fault = run_loop(&c, &rs, &out);
    stop_drives(&c, &rs, &out);
    report(&c, &rs, &out);
    release(&c);
    return exit_status(&c, &rs, &out, fault);
}
