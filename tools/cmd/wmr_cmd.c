/*
 * wmr-cmd: the operator's tool of the service mode (docs/service.md). Signs
 * one command with the key (wmr/auth.h), publishes it on WMR_CMD and waits
 * for the WMR_ACK of its seq; or prints WMR_SERVICE; or creates a key file.
 */
#define _DEFAULT_SOURCE /* realpath() */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "cmd_args.h"
#include "wmr/auth.h"
#include "wmr/plan_file.h"
#include "wmr/svc_channels.h"
#include "wmr_ack_t.h"
#include "wmr_command_t.h"
#include "wmr_service_status_t.h"

static volatile sig_atomic_t g_stop = 0; /* status --watch: SIGINT / SIGTERM */

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static int64_t realtime_us(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + (int64_t)(ts.tv_nsec / 1000);
}

static double monotonic_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- the plan of `run` ----------------------------------------------------------- */

/* The absolute path and CRC-32 of a valid plan file (wmr_plan_load_file_crc:
 * the same reader and checks as the controller's, without a configuration). */
static int plan_identity(const char *path, char abs[PATH_MAX], uint32_t *crc)
{
    char err[512];
    wmr_plan_header h;
    int rc = wmr_plan_peek_file(path, &h, err, sizeof err);
    wmr_plan_sample *storage = NULL;
    if (rc == 0) {
        storage = calloc(h.sample_count, sizeof *storage);
        rc = storage != NULL ? 0 : -ENOMEM;
        (void)snprintf(err, sizeof err, "%s: no memory for %" PRIu32 " samples", path, h.sample_count);
    }
    wmr_plan plan;
    if (rc == 0) {
        rc = wmr_plan_load_file_crc(path, NULL, storage, h.sample_count, &plan, crc, err, sizeof err);
    }
    free(storage);
    if (rc == 0 && realpath(path, abs) == NULL) {
        rc = -errno;
        (void)snprintf(err, sizeof err, "%s: cannot resolve its absolute path: %s", path, strerror(errno));
    }
    if (rc == 0 && strlen(abs) > WMR_AUTH_PLAN_PATH_MAX) {
        rc = -ENAMETOOLONG;
        (void)snprintf(err, sizeof err, "%s: absolute path longer than %u bytes", path, WMR_AUTH_PLAN_PATH_MAX);
    }
    if (rc != 0) {
        fprintf(stderr, "wmr-cmd: run: %s\n", err);
    }
    return rc;
}

/* ---- sending a command and waiting for its ack ----------------------------------- */

typedef struct ack_wait {
    int64_t seq;
    int8_t kind;
    bool answered;
    bool accepted;
    char reason[512];
    int64_t cycle;
} ack_wait;

static void on_ack(const lcm_recv_buf_t *rbuf, const char *channel, const wmr_ack_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    ack_wait *w = (ack_wait *)user;
    if (w->answered || msg->seq != w->seq) {
        return; /* another operator's ack, or a second one */
    }
    w->answered = true;
    w->accepted = msg->accepted != 0;
    (void)snprintf(w->reason, sizeof w->reason, "%s", msg->reason != NULL ? msg->reason : "");
    w->cycle = msg->cycle;
}

/* Handle LCM until done() or timeout_s; 0 done, 1 timed out, -1 LCM failed. */
static int handle_until(lcm_t *lcm, double timeout_s, const bool *done)
{
    const double deadline = monotonic_s() + timeout_s;
    while (!*done && !g_stop) {
        const double left_s = deadline - monotonic_s();
        if (left_s <= 0.0) {
            return 1;
        }
        const int ms = (int)ceil(fmin(left_s, 0.2) * 1000.0);
        if (lcm_handle_timeout(lcm, ms) < 0 && !g_stop) { /* a signal's EINTR is the stop, not a failure */
            return -1;
        }
    }
    return *done ? 0 : 1;
}

static void print_answer(const ack_wait *w)
{
    const char *name = wmr_cmd_kind_name(w->kind);
    if (w->accepted) {
        printf("accepted: %s seq %" PRId64 " (cycle %" PRId64 ")\n", name, w->seq, w->cycle);
    } else {
        printf("rejected: %s seq %" PRId64 ": %s\n", name, w->seq, w->reason[0] != '\0' ? w->reason : "(no reason)");
    }
    fflush(stdout);
}

static int send_and_wait(lcm_t *lcm, const wmr_cmd_args *a, const wmr_command_t *msg)
{
    ack_wait w = {.seq = msg->seq, .kind = msg->kind};
    wmr_ack_t_subscription_t *sub = wmr_ack_t_subscribe(lcm, WMR_CHANNEL_ACK, on_ack, &w);
    if (sub == NULL || wmr_command_t_publish(lcm, WMR_CHANNEL_CMD, msg) != 0) {
        fprintf(stderr, "wmr-cmd: lcm: cannot subscribe to %s or publish on %s\n", WMR_CHANNEL_ACK, WMR_CHANNEL_CMD);
        return WMR_CMD_EXIT_USAGE;
    }
    const int rc = handle_until(lcm, a->timeout_s, &w.answered);
    (void)wmr_ack_t_unsubscribe(lcm, sub);
    if (rc < 0) {
        fprintf(stderr, "wmr-cmd: lcm: receiving failed\n");
        return WMR_CMD_EXIT_USAGE;
    }
    if (rc > 0) {
        fprintf(stderr,
                "wmr-cmd: no answer: no %s for %s seq %" PRId64 " within %g s (is the service running, on %s?)\n",
                WMR_CHANNEL_ACK, wmr_cmd_kind_name(msg->kind), msg->seq, a->timeout_s,
                a->lcm_url != NULL ? a->lcm_url : "LCM's default URL");
        return WMR_CMD_EXIT_NO_ANSWER;
    }
    print_answer(&w);
    return w.accepted ? WMR_CMD_EXIT_ACCEPTED : WMR_CMD_EXIT_REJECTED;
}

static lcm_t *open_lcm(const char *url)
{
    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "wmr-cmd: --lcm-url '%s': LCM cannot open it\n", url != NULL ? url : "(LCM's default)");
    }
    return lcm;
}

/* Fill, sign and send the command; the exit status. */
static int run_command(const wmr_cmd_args *a)
{
    static char abs_path[PATH_MAX];
    uint32_t crc = 0;
    if (a->kind == WMR_COMMAND_T_RUN_PLAN && plan_identity(a->plan_path, abs_path, &crc) != 0) {
        return WMR_CMD_EXIT_USAGE;
    }
    const bool has_pose = a->kind == WMR_COMMAND_T_GOAL || a->kind == WMR_COMMAND_T_SET_POSE;
    wmr_auth_command cmd = {.seq = realtime_us(),
                            .kind = a->kind,
                            .plan_path = a->kind == WMR_COMMAND_T_RUN_PLAN ? abs_path : "",
                            .plan_crc = crc};
    for (int i = 0; i < 3; ++i) {
        cmd.pose[i] = has_pose ? a->pose[i] : 0.0;
    }
    wmr_auth_key key;
    char err[512];
    if (wmr_auth_key_load(a->key_path, &key, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-cmd: --key: %s\n", err);
        return WMR_CMD_EXIT_USAGE;
    }
    wmr_command_t msg = {.seq = cmd.seq, .kind = cmd.kind, .plan_path = (char *)"", .plan_crc = cmd.plan_crc};
    if (a->kind == WMR_COMMAND_T_RUN_PLAN) {
        msg.plan_path = abs_path;
    }
    memcpy(msg.pose, cmd.pose, sizeof msg.pose);
    const int sign_rc = wmr_auth_sign(&key, &cmd, msg.mac);
    wmr_auth_key_wipe(&key);
    if (sign_rc != 0) {
        fprintf(stderr, "wmr-cmd: signing failed: %s\n", strerror(-sign_rc));
        return WMR_CMD_EXIT_USAGE;
    }
    lcm_t *lcm = open_lcm(a->lcm_url);
    if (lcm == NULL) {
        return WMR_CMD_EXIT_USAGE;
    }
    const int rc = send_and_wait(lcm, a, &msg);
    lcm_destroy(lcm);
    return rc;
}

/* ---- status ---------------------------------------------------------------------- */

typedef struct status_wait {
    bool watch;
    bool got;
} status_wait;

static const char *state_name(int8_t state)
{
    static const char *const names[] = {"IDLE", "RUNNING", "PAUSED", "STOPPING", "FAULT"};
    return (state >= 0 && state <= 4) ? names[state] : "UNKNOWN";
}

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, const wmr_service_status_t *m, void *user)
{
    (void)rbuf;
    (void)channel;
    status_wait *w = (status_wait *)user;
    if (w->got && !w->watch) {
        return;
    }
    w->got = true;
    printf("utime %" PRId64 " state %s plan '%s' progress_m %.3f length_m %.3f pose %.3f,%.3f,%.1f deg"
           " last %s seq %" PRId64 " %s '%s' rejected mac %" PRId32 " replay %" PRId32 " invalid %" PRId32
           " fault %" PRId32 "\n",
           m->utime, state_name(m->state), m->plan, m->progress_m, m->length_m, m->pose[0], m->pose[1],
           m->pose[2] * (180.0 / 3.14159265358979323846), wmr_cmd_kind_name(m->last_kind), m->last_seq,
           m->last_accepted ? "accepted" : "rejected", m->last_reason, m->rejected_mac, m->rejected_replay,
           m->rejected_invalid, m->fault);
    fflush(stdout);
}

static int run_status(const wmr_cmd_args *a)
{
    lcm_t *lcm = open_lcm(a->lcm_url);
    if (lcm == NULL) {
        return WMR_CMD_EXIT_USAGE;
    }
    status_wait w = {.watch = a->watch};
    wmr_service_status_t_subscription_t *sub = wmr_service_status_t_subscribe(lcm, WMR_CHANNEL_SERVICE, on_status, &w);
    const bool never = false;
    int rc = 0;
    if (a->watch) {
        while (!g_stop && rc >= 0) {
            rc = handle_until(lcm, 1.0, &never) < 0 ? -1 : 0;
        }
    } else {
        rc = handle_until(lcm, a->timeout_s, &w.got);
    }
    (void)wmr_service_status_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);
    if (rc < 0) {
        fprintf(stderr, "wmr-cmd: lcm: receiving failed\n");
        return WMR_CMD_EXIT_USAGE;
    }
    if (!a->watch && !w.got) {
        fprintf(stderr, "wmr-cmd: no answer: no %s message within %g s\n", WMR_CHANNEL_SERVICE, a->timeout_s);
        return WMR_CMD_EXIT_NO_ANSWER;
    }
    return 0;
}

/* ---- main ------------------------------------------------------------------------ */

static int run_keygen(const char *path)
{
    char err[512];
    if (wmr_auth_key_generate(path, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-cmd: keygen: %s\n", err);
        return WMR_CMD_EXIT_USAGE;
    }
    printf("wrote a new key to %s (mode 0600)\n", path);
    return 0;
}

int main(int argc, char **argv)
{
    wmr_cmd_args a;
    char err[768];
    if (wmr_cmd_parse(argc, argv, &a, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n(wmr-cmd --help: the usage)\n", err);
        return WMR_CMD_EXIT_USAGE;
    }
    struct sigaction sa = {.sa_handler = on_signal};
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);
    switch (a.verb) {
    case WMR_CMD_VERB_HELP: fputs(WMR_CMD_USAGE, stdout); return 0;
    case WMR_CMD_VERB_KEYGEN: return run_keygen(a.keygen_path);
    case WMR_CMD_VERB_STATUS: return run_status(&a);
    case WMR_CMD_VERB_COMMAND: return run_command(&a);
    }
    return WMR_CMD_EXIT_USAGE;
}
