/* wmr-can-master: the HAL's CiA 402 master on a SocketCAN interface, without
 * the controller: boot, enable, N cycles of constant torque, stop. For the
 * vcan cases (tests/vcan/cases/2*.sh) and for bringing up real drives.
 *
 *   wmr-can-master --iface IFACE --config FILE [--cycles N] [--free-run]
 *                  [--torque R,L] [--after-fault N] [--deadline-ms D]
 *
 * Real-time pacing at [loop] rate_hz with clock_nanosleep(TIMER_ABSTIME) by
 * default; --free-run starts the next cycle as soon as the last one is done
 * (lock-step with wmr-sim-drives --lockstep). Each cycle's receive deadline
 * is --deadline-ms after its SYNC (default half a period; 100 ms with
 * --free-run, where read() returns as soon as the TPDOs are in, so a slow
 * host, e.g. an emulated guest, does not turn into TPDO timeouts).
 * Output (stdout), one line each:
 *   started boot_ms=...
 *   fault cycle=N sync=S mono_ns=T flags=0x.. drive_mask=0x.. emcy=0x..,0x.. text="..."
 *   summary {json}
 * Exit status: 0 all cycles ran without a fault; 3 a fault was reported (the
 * master then keeps cycling --after-fault cycles, default 50, sending quick
 * stop, and stops the drives); 1 start failed; 2 usage (a bad option or
 * number: the message names the option, the value and what is expected) or a
 * bad configuration. --help prints the usage and exits 0. The arguments and
 * the configuration are checked before the CAN socket is opened.
 *   N: a whole number in [0, 2147483647]; D: a number in (0, 10000] ms.
 */
#define _GNU_SOURCE 1
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "wmr/config.h"
#include "wmr/hal_socketcan.h"

static int64_t mono_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static uint64_t realtime_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void sleep_until(int64_t t)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(t / 1000000000LL);
    ts.tv_nsec = (long)(t % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

#define USAGE                                                                                                          \
    "usage: wmr-can-master --iface IFACE --config FILE [--cycles N] [--free-run] [--torque R,L]\n"                     \
    "                      [--after-fault N] [--deadline-ms D]\n"

/* A usage error: the message, the usage line, exit status 2. */
static void usage(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));
static void usage(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("wmr-can-master: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs("\n" USAGE, stderr);
    exit(2);
}

/* The whole of v as a decimal integer in [lo, hi], or a usage error that
 * names the option, the value and the range. */
static long parse_long(const char *opt, const char *v, long lo, long hi)
{
    char *end = NULL;
    errno = 0;
    const long x = strtol(v, &end, 10);
    if (end == v || *end != '\0' || errno == ERANGE || x < lo || x > hi) {
        usage("%s '%s': expected a whole number in [%ld, %ld]", opt, v, lo, hi);
    }
    return x;
}

/* The whole of v as a finite number in (lo, hi]. */
static double parse_double_open_low(const char *opt, const char *v, double lo, double hi)
{
    char *end = NULL;
    errno = 0;
    const double x = strtod(v, &end);
    if (end == v || *end != '\0' || errno == ERANGE || !isfinite(x) || !(x > lo && x <= hi)) {
        usage("%s '%s': expected a number in (%g, %g]", opt, v, lo, hi);
    }
    return x;
}

/* --torque R,L: two finite numbers (strtod, not sscanf: an out-of-range
 * number is reported, not undefined). */
static void parse_torque(const char *v, double torque_nm[2])
{
    char *end = NULL;
    const char *left = NULL;
    errno = 0;
    torque_nm[0] = strtod(v, &end);
    if (end != v && *end == ',') {
        left = end + 1;
        torque_nm[1] = strtod(left, &end);
    }
    if (left == NULL || end == left || *end != '\0' || errno == ERANGE || !isfinite(torque_nm[0]) ||
        !isfinite(torque_nm[1])) {
        usage("--torque '%s': expected R,L: two numbers in N m", v);
    }
}

int main(int argc, char **argv)
{
    const char *iface = NULL;
    const char *config = NULL;
    long cycles = 1000;
    long after_fault = 50;
    double deadline_ms = -1.0;
    int free_run = 0;
    double torque[2] = {0.0, 0.0};
    wmr_params p;
    wmr_hal hal;
    char err[WMR_ERR_LEN];
    int i;
    int rc;
    int64_t t0;
    int64_t period_ns;
    int64_t next;
    long n;
    long fault_cycle = -1;
    long done_after = 0;
    int64_t max_read_over_ns = 0;
    int64_t max_cycle_ns = 0;
    wmr_hal_feedback fb;
    wmr_hal_stats st;
    uint32_t flags_seen = 0;
    memset(&fb, 0, sizeof fb); /* the summary prints it even when no cycle ran */
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(USAGE, stdout);
            return 0;
        }
        if (strcmp(a, "--free-run") == 0) {
            free_run = 1;
            continue;
        }
        if (strcmp(a, "--iface") != 0 && strcmp(a, "--config") != 0 && strcmp(a, "--cycles") != 0 &&
            strcmp(a, "--deadline-ms") != 0 && strcmp(a, "--after-fault") != 0 && strcmp(a, "--torque") != 0) {
            usage("unknown option '%s'", a);
        }
        if (i + 1 >= argc) {
            usage("%s needs a value", a);
        }
        v = argv[++i];
        if (strcmp(a, "--iface") == 0) {
            iface = v;
        } else if (strcmp(a, "--config") == 0) {
            config = v;
        } else if (strcmp(a, "--cycles") == 0) {
            cycles = parse_long(a, v, 0, INT32_MAX);
        } else if (strcmp(a, "--deadline-ms") == 0) {
            deadline_ms = parse_double_open_low(a, v, 0.0, 10000.0);
        } else if (strcmp(a, "--after-fault") == 0) {
            after_fault = parse_long(a, v, 0, INT32_MAX);
        } else {
            parse_torque(v, torque);
        }
    }
    if (iface == NULL || config == NULL) {
        usage("--iface and --config are required");
    }
    if (wmr_config_load(config, &p, err, sizeof err) != 0) {
        fprintf(stderr, "wmr-can-master: %s\n", err);
        return 2;
    }
    rc = wmr_hal_socketcan_create(&hal, iface, err, sizeof err);
    if (rc < 0) {
        fprintf(stderr, "wmr-can-master: %s\n", err);
        return 1;
    }
    t0 = mono_ns();
    rc = hal.ops->start(hal.ctx, &p);
    if (rc < 0) {
        printf("start failed rc=%d text=\"%s\"\n", rc, hal.ops->error_text(hal.ctx));
        hal.ops->stop(hal.ctx);
        wmr_hal_socketcan_destroy(&hal);
        return 1;
    }
    printf("started boot_ms=%.3f\n", (double)(mono_ns() - t0) * 1e-6);
    fflush(stdout);
    period_ns = (int64_t)(1.0e9 / p.loop.rate_hz);
    if (deadline_ms < 0.0) {
        deadline_ms = free_run ? 100.0 : (double)period_ns * 0.5e-6;
    }
    next = mono_ns();
    for (n = 0; n < cycles; ++n) {
        const int64_t c0 = mono_ns();
        const int64_t deadline = c0 + (int64_t)(deadline_ms * 1.0e6);
        wmr_hal_command cmd;
        int r;
        memset(&cmd, 0, sizeof cmd);
        r = hal.ops->read(hal.ctx, &fb, deadline);
        if (mono_ns() - deadline > max_read_over_ns) {
            max_read_over_ns = mono_ns() - deadline;
        }
        flags_seen |= fb.fault_flags;
        if (r < 0 && fault_cycle < 0) {
            fault_cycle = n;
            wmr_hal_stats hs;
            hal.ops->get_stats(hal.ctx, &hs);
            printf("fault cycle=%ld sync=%" PRIu64 " mono_ns=%" PRId64 " rc=%d flags=0x%04" PRIX32
                   " drive_mask=0x%X emcy=0x%04X,0x%04X "
                   "text=\"%s\"\n",
                   n, hs.sync_count, mono_ns(), r, fb.fault_flags, (unsigned)fb.fault_drive_mask,
                   (unsigned)fb.emcy_code[0], (unsigned)fb.emcy_code[1], hal.ops->error_text(hal.ctx));
            fflush(stdout);
        }
        if (fault_cycle < 0) {
            cmd.torque_nm[0] = torque[0];
            cmd.torque_nm[1] = torque[1];
        } else {
            cmd.quick_stop = 1;
        }
        (void)hal.ops->write(hal.ctx, &cmd);
        if (mono_ns() - c0 > max_cycle_ns) {
            max_cycle_ns = mono_ns() - c0;
        }
        if (fault_cycle >= 0 && ++done_after >= after_fault) {
            ++n;
            break;
        }
        if (!free_run) {
            next += period_ns;
            sleep_until(next);
        }
    }
    hal.ops->get_stats(hal.ctx, &st);
    hal.ops->stop(hal.ctx);
    printf("summary {\"cycles\":%ld,\"fault_cycle\":%ld,\"flags_seen\":\"0x%04" PRIX32
           "\",\"position_counts\":[%" PRId32 ",%" PRId32
           "],\"statusword\":[\"0x%04X\",\"0x%04X\"],\"tx_frames\":%" PRIu64 ",\"rx_frames\":%" PRIu64
           ",\"tx_enobufs\":%" PRIu64 ",\"rx_deadline_misses\":%" PRIu64 ",\"error_frames\":%" PRIu64
           ",\"unknown_frames\":%" PRIu64 ",\"rx_time_ns\":%" PRIu64 ",\"realtime_ns\":%" PRIu64
           ",\"max_read_past_deadline_us\":%.1f,\"max_cycle_us\":%.1f,\"wall_s\":%.3f}\n",
           n, fault_cycle, flags_seen, fb.position_counts[0], fb.position_counts[1], (unsigned)fb.statusword[0],
           (unsigned)fb.statusword[1], st.tx_frames, st.rx_frames, st.tx_enobufs, st.rx_deadline_misses,
           st.error_frames, st.unknown_frames, fb.rx_time_ns, realtime_ns(), (double)max_read_over_ns * 1e-3,
           (double)max_cycle_ns * 1e-3, (double)(mono_ns() - t0) * 1e-9);
    wmr_hal_socketcan_destroy(&hal);
    return fault_cycle >= 0 ? 3 : 0;
}
