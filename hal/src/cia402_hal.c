/* wmr_hal backend: the CiA 402 master driven over a CAN port (wmr/cia402_master.h).
 * All I/O and time go through the port, so the same code runs on SocketCAN
 * and on the tests' in-process bus. */
#include "wmr/cia402_master.h"

#include <errno.h>
#include <string.h>

#define BOOT_GUARD_NS       15000000000LL /* whole boot bounded even if the drives keep answering */
/* Receive window of the backend's own cycles (enable, stop): they are not
 * time-critical, so they wait for the TPDOs up to this long (returning as soon
 * as all are in) rather than failing on a slow host; the loop's cycles use
 * the loop's deadline. */
#define OWN_CYCLE_WINDOW_NS 50000000LL

static int port_send(void *ctx, const wmr_can_frame *f)
{
    wmr_hal_cia402 *h = (wmr_hal_cia402 *)ctx;
    const int rc = h->port->send(h->port_ctx, f);
    if (rc == -ENOBUFS || rc == -EAGAIN) {
        ++h->stats.tx_enobufs;
        return -ENOBUFS;
    }
    if (rc < 0) {
        return rc;
    }
    ++h->stats.tx_frames;
    return 0;
}

static int64_t now(const wmr_hal_cia402 *h)
{
    return h->port->now_ns(h->port_ctx);
}

/* Feed every frame that arrives until deadline_ns, or until the cycle is
 * complete when stop_when_complete. Returns 0 or the port's error. */
static int pump(wmr_hal_cia402 *h, int64_t deadline_ns, int stop_when_complete)
{
    for (;;) {
        wmr_can_frame f;
        uint64_t stamp = 0;
        int rc;
        if (stop_when_complete && wmr_cia402_master_cycle_complete(&h->master)) {
            return 0;
        }
        rc = h->port->recv(h->port_ctx, &f, &stamp, deadline_ns);
        if (rc < 0) {
            return rc;
        }
        if (rc == 0) {
            return 0;
        }
        ++h->stats.rx_frames;
        wmr_cia402_master_on_frame(&h->master, &f, now(h), stamp);
    }
}

/* An EMCY the master took as a warning since the last call: told once. */
static void tell_warnings(wmr_hal_cia402 *h)
{
    if (h->master.emcy_warnings != h->emcy_warnings_told) {
        h->emcy_warnings_told = h->master.emcy_warnings;
        if (h->port->warn != NULL) {
            h->port->warn(h->port_ctx, h->master.emcy_warning_text);
        }
    }
}

/* One cycle at the backend's own pace (start and stop): drain, SYNC,
 * receive until complete or OWN_CYCLE_WINDOW_NS, collect, command. */
static int own_cycle(wmr_hal_cia402 *h, int64_t cycle_start_ns, wmr_hal_feedback *fb)
{
    int rc = pump(h, cycle_start_ns, 0);
    if (rc < 0) {
        return rc;
    }
    (void)wmr_cia402_master_sync(&h->master, cycle_start_ns);
    rc = pump(h, cycle_start_ns + (h->period_ns > OWN_CYCLE_WINDOW_NS ? h->period_ns : OWN_CYCLE_WINDOW_NS), 1);
    if (rc < 0) {
        return rc;
    }
    if (!wmr_cia402_master_cycle_complete(&h->master)) {
        ++h->stats.rx_deadline_misses;
    }
    wmr_cia402_master_collect(&h->master, now(h), fb);
    (void)wmr_cia402_master_command(&h->master, NULL, now(h));
    tell_warnings(h);
    return 0;
}

static int hal_start(void *ctx, const wmr_params *params)
{
    wmr_hal_cia402 *h = (wmr_hal_cia402 *)ctx;
    uint32_t ids[16];
    unsigned n;
    int64_t t;
    int64_t guard;
    int rc;
    wmr_hal_feedback fb;
    h->started = 0;
    h->emcy_warnings_told = 0;
    rc = wmr_cia402_master_init(&h->master, params, port_send, h, h->master.error_text, sizeof h->master.error_text);
    if (rc < 0) {
        return rc;
    }
    if (h->master.warning_text[0] != '\0' && h->port->warn != NULL) {
        h->port->warn(h->port_ctx, h->master.warning_text); /* at every start: a risk, not a one-off notice */
    }
    if (!(params->loop.rate_hz >= 1.0 && params->loop.rate_hz <= 20000.0)) {
        return -EINVAL;
    }
    h->period_ns = (int64_t)(1.0e9 / params->loop.rate_hz);
    n = wmr_cia402_rx_ids(params, ids, 16);
    if (h->port->set_filter != NULL) {
        rc = h->port->set_filter(h->port_ctx, ids, n);
        if (rc < 0) {
            return rc;
        }
    }
    t = now(h);
    guard = t + BOOT_GUARD_NS;
    rc = wmr_cia402_master_boot(&h->master, t);
    if (rc < 0 && rc != -ENOBUFS) {
        return rc;
    }
    while (h->master.phase == WMR_MASTER_BOOT) {
        const int64_t tn = now(h);
        rc = pump(h, tn + 5000000, 0);
        if (rc < 0) {
            return rc;
        }
        rc = wmr_cia402_master_poll(&h->master, now(h));
        tell_warnings(h);
        if (rc < 0) {
            return rc;
        }
        if (now(h) > guard) {
            return -ETIMEDOUT;
        }
    }
    /* ENABLING: cycles at the configured rate until both Operation enabled */
    while (h->master.phase == WMR_MASTER_ENABLING) {
        t = now(h);
        rc = own_cycle(h, t, &fb);
        if (rc < 0) {
            return rc;
        }
        h->port->sleep_until(h->port_ctx, t + h->period_ns);
    }
    if (h->master.phase != WMR_MASTER_OPERATIONAL) {
        return h->master.error != 0 ? h->master.error : -EIO;
    }
    h->started = 1;
    return 0;
}

static int hal_read(void *ctx, wmr_hal_feedback *fb, int64_t deadline_ns)
{
    wmr_hal_cia402 *h = (wmr_hal_cia402 *)ctx;
    int rc;
    const int64_t t = now(h);
    /* frames queued since the last cycle (heartbeats, EMCY, late TPDOs) */
    rc = pump(h, t, 0);
    if (rc == 0) {
        rc = wmr_cia402_master_sync(&h->master, t);
        if (rc == -ENOBUFS) {
            rc = 0; /* counted; the TPDO timeout catches a bus that stays full */
        }
    }
    if (rc == 0 || rc == -EAGAIN) {
        rc = pump(h, deadline_ns, 1);
    }
    if (!wmr_cia402_master_cycle_complete(&h->master)) {
        ++h->stats.rx_deadline_misses;
    }
    wmr_cia402_master_collect(&h->master, now(h), fb);
    tell_warnings(h); /* rare: an EMCY warning is told in the cycle that took it in */
    if (rc < 0) {
        fb->fault_flags |= WMR_HAL_FAULT_IO;
        return rc;
    }
    if (h->master.phase != WMR_MASTER_OPERATIONAL || fb->fault_flags != 0) {
        return -EIO;
    }
    return (int)((fb->fresh_mask & 1u) + ((fb->fresh_mask >> 1) & 1u));
}

static int hal_write(void *ctx, const wmr_hal_command *cmd)
{
    wmr_hal_cia402 *h = (wmr_hal_cia402 *)ctx;
    const int rc = wmr_cia402_master_command(&h->master, cmd, now(h));
    if (rc == -ENOBUFS) {
        return 0; /* dropped and counted (tx_enobufs) */
    }
    return rc;
}

static void hal_stop(void *ctx)
{
    wmr_hal_cia402 *h = (wmr_hal_cia402 *)ctx;
    wmr_hal_feedback fb;
    int64_t t = now(h);
    uint32_t n = 0;
    wmr_cia402_master_request_stop(&h->master, t);
    while (h->master.phase == WMR_MASTER_STOPPING && n < h->master.timeouts.stop_cycles + 2u) {
        t = now(h);
        if (own_cycle(h, t, &fb) < 0) {
            break;
        }
        h->port->sleep_until(h->port_ctx, t + h->period_ns);
        ++n;
    }
    h->started = 0;
}

static void hal_get_stats(void *ctx, wmr_hal_stats *stats)
{
    const wmr_hal_cia402 *h = (const wmr_hal_cia402 *)ctx;
    *stats = h->stats;
    stats->error_frames = h->master.error_frames;
    stats->unknown_frames = h->master.unknown_frames;
    stats->emcy_warnings = h->master.emcy_warnings;
    stats->sync_count = h->master.cycles;
}

static const char *hal_error_text(void *ctx)
{
    return ((const wmr_hal_cia402 *)ctx)->master.error_text;
}

static const wmr_hal_ops cia402_ops = {
    "cia402", hal_start, hal_read, hal_write, hal_stop, hal_get_stats, hal_error_text,
};

void wmr_hal_cia402_init(wmr_hal_cia402 *h, const wmr_can_port_ops *port, void *port_ctx, wmr_hal *hal)
{
    memset(h, 0, sizeof *h);
    h->port = port;
    h->port_ctx = port_ctx;
    hal->ops = &cia402_ops;
    hal->ctx = h;
}

unsigned wmr_cia402_rx_ids(const wmr_params *params, uint32_t *ids, unsigned max)
{
    static const uint32_t bases[] = {WMR_COB_EMCY, WMR_COB_TPDO1, WMR_COB_TPDO2, WMR_COB_SDO_TX, WMR_COB_HEARTBEAT};
    unsigned n = 0;
    unsigned i;
    unsigned b;
    for (i = 0; i < WMR_WHEELS; ++i) {
        for (b = 0; b < sizeof bases / sizeof bases[0]; ++b) {
            if (n < max) {
                ids[n++] = bases[b] + params->drive.node_id[i];
            }
        }
    }
    return n;
}

const char *wmr_hal_cia402_error(const wmr_hal_cia402 *h)
{
    return h->master.error_text;
}

const char *wmr_hal_cia402_warning(const wmr_hal_cia402 *h)
{
    return h->master.warning_text;
}
