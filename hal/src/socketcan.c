/* SocketCAN port for the CiA 402 backend (wmr/hal_socketcan.h). */
#define _GNU_SOURCE 1
#include "wmr/hal_socketcan.h"

#include <errno.h>
#include <fcntl.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

#include "wmr/cia402_master.h"

_Static_assert(WMR_CAN_ERR_FLAG == CAN_ERR_FLAG, "error flag");
_Static_assert(WMR_CAN_ERR_TX_TIMEOUT == CAN_ERR_TX_TIMEOUT, "error class");
_Static_assert(WMR_CAN_ERR_CRTL == CAN_ERR_CRTL, "error class");
_Static_assert(WMR_CAN_ERR_ACK == CAN_ERR_ACK, "error class");
_Static_assert(WMR_CAN_ERR_BUSOFF == CAN_ERR_BUSOFF, "error class");
_Static_assert(WMR_CAN_ERR_RESTARTED == CAN_ERR_RESTARTED, "error class");
_Static_assert(WMR_CAN_ERR_CRTL_RX_PASSIVE == CAN_ERR_CRTL_RX_PASSIVE, "controller status");
_Static_assert(WMR_CAN_ERR_CRTL_TX_PASSIVE == CAN_ERR_CRTL_TX_PASSIVE, "controller status");

typedef struct socketcan_ctx {
    wmr_hal_cia402 backend; /* first: the wmr_hal ctx points here */
    int fd;
    char ifname[IFNAMSIZ];
} socketcan_ctx;

static int64_t mono_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int64_t sc_now(void *ctx)
{
    (void)ctx;
    return mono_ns();
}

static void sc_sleep_until(void *ctx, int64_t t_ns)
{
    struct timespec ts;
    (void)ctx;
    if (t_ns <= 0) {
        return;
    }
    ts.tv_sec = (time_t)(t_ns / 1000000000LL);
    ts.tv_nsec = (long)(t_ns % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

static int sc_send(void *ctx, const wmr_can_frame *f)
{
    socketcan_ctx *c = (socketcan_ctx *)ctx;
    struct can_frame cf;
    ssize_t n;
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->id & CAN_SFF_MASK;
    cf.len = f->dlc <= 8 ? f->dlc : 8;
    memcpy(cf.data, f->data, cf.len);
    n = send(c->fd, &cf, sizeof cf, MSG_DONTWAIT);
    if (n < 0) {
        return errno == EWOULDBLOCK ? -EAGAIN : -errno;
    }
    return n == (ssize_t)sizeof cf ? 0 : -EIO;
}

static int sc_recv(void *ctx, wmr_can_frame *f, uint64_t *rx_stamp_ns, int64_t deadline_ns)
{
    socketcan_ctx *c = (socketcan_ctx *)ctx;
    for (;;) {
        struct can_frame cf;
        struct iovec iov;
        struct msghdr msg;
        char control[CMSG_SPACE(sizeof(struct timespec)) + 64];
        struct cmsghdr *cm;
        ssize_t n;
        iov.iov_base = &cf;
        iov.iov_len = sizeof cf;
        memset(&msg, 0, sizeof msg);
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        n = recvmsg(c->fd, &msg, MSG_DONTWAIT);
        if (n < 0) {
            struct pollfd pfd;
            struct timespec ts;
            int64_t left_ns;
            int pr;
            if (errno == EINTR) {
                continue;
            }
            if (errno != EAGAIN && errno != EWOULDBLOCK) {
                return -errno;
            }
            left_ns = deadline_ns - mono_ns();
            if (left_ns <= 0) {
                return 0;
            }
            if (left_ns > 1000000000LL) {
                left_ns = 1000000000LL;
            }
            pfd.fd = c->fd;
            pfd.events = POLLIN;
            pfd.revents = 0;
            ts.tv_sec = (time_t)(left_ns / 1000000000LL);
            ts.tv_nsec = (long)(left_ns % 1000000000LL);
            pr = ppoll(&pfd, 1, &ts, NULL);
            if (pr < 0 && errno != EINTR) {
                return -errno;
            }
            if (pr > 0 && (pfd.revents & (POLLERR | POLLNVAL))) {
                return -EIO;
            }
            continue;
        }
        if ((size_t)n < sizeof cf) {
            continue; /* CAN FD or truncated: not ours */
        }
        memset(f, 0, sizeof *f);
        if (cf.can_id & CAN_ERR_FLAG) {
            f->id = cf.can_id & (CAN_ERR_FLAG | CAN_ERR_MASK);
        } else if (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) {
            f->id = 0x7FFu; /* extended or remote frame: unknown to the master */
        } else {
            f->id = cf.can_id & CAN_SFF_MASK;
        }
        f->dlc = cf.len <= 8 ? cf.len : 8;
        memcpy(f->data, cf.data, f->dlc);
        *rx_stamp_ns = 0;
        for (cm = CMSG_FIRSTHDR(&msg); cm != NULL; cm = CMSG_NXTHDR(&msg, cm)) {
            if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SCM_TIMESTAMPNS) {
                struct timespec ts;
                memcpy(&ts, CMSG_DATA(cm), sizeof ts);
                *rx_stamp_ns = (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
            }
        }
        return 1;
    }
}

static int sc_set_filter(void *ctx, const uint32_t *ids, unsigned count)
{
    socketcan_ctx *c = (socketcan_ctx *)ctx;
    struct can_filter filters[16];
    unsigned i;
    const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_TRX | CAN_ERR_ACK | CAN_ERR_BUSOFF |
                                    CAN_ERR_BUSERROR | CAN_ERR_RESTARTED | CAN_ERR_LOSTARB | CAN_ERR_PROT;
    if (count > 16) {
        return -EINVAL;
    }
    for (i = 0; i < count; ++i) {
        filters[i].can_id = ids[i];
        /* exact 11-bit id, data frames only (RTR and EFF must be 0) */
        filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (setsockopt(c->fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, (socklen_t)(count * sizeof filters[0])) < 0) {
        return -errno;
    }
    if (setsockopt(c->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        return -errno;
    }
    return 0;
}

static void sc_warn(void *ctx, const char *text)
{
    const socketcan_ctx *c = (const socketcan_ctx *)ctx;
    (void)fprintf(stderr, "wmr-hal: WARNING: %s: %s (docs/can.md)\n", c->ifname, text);
}

static const wmr_can_port_ops socketcan_port = {
    sc_send, sc_recv, sc_now, sc_sleep_until, sc_set_filter, sc_warn,
};

int wmr_hal_socketcan_create(wmr_hal *out, const char *ifname, char *err, size_t err_len)
{
    socketcan_ctx *c;
    struct sockaddr_can addr;
    struct ifreq ifr;
    const int one = 1;
    int fd;
    int rc;
    if (ifname == NULL || ifname[0] == '\0' || strlen(ifname) >= IFNAMSIZ) {
        if (err != NULL && err_len > 0) {
            (void)snprintf(err, err_len, "socketcan: interface name '%s' is empty or too long",
                           ifname != NULL ? ifname : "(null)");
        }
        return -EINVAL;
    }
    fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        rc = -errno;
        if (err != NULL && err_len > 0) {
            (void)snprintf(err, err_len, "socketcan: %s: socket(PF_CAN, SOCK_RAW, CAN_RAW): %s%s", ifname,
                           strerror(-rc), rc == -EAFNOSUPPORT ? " (this kernel has no SocketCAN)" : "");
        }
        return rc;
    }
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, ifname, strlen(ifname));
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        rc = -errno;
        if (err != NULL && err_len > 0) {
            (void)snprintf(err, err_len, "socketcan: interface '%s': %s", ifname, strerror(-rc));
        }
        (void)close(fd);
        return rc == -ENODEV ? -ENODEV : rc;
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    /* no frames until start() sets the filters */
    /* cppcheck-suppress nullPointer ; Linux can-raw: a NULL filter of length 0 receives nothing (documented) */
    (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, NULL, 0);
    if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0 ||
        bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        rc = -errno;
        if (err != NULL && err_len > 0) {
            (void)snprintf(err, err_len, "socketcan: interface '%s': bind/SO_TIMESTAMPNS: %s", ifname, strerror(-rc));
        }
        (void)close(fd);
        return rc;
    }
    c = (socketcan_ctx *)calloc(1, sizeof *c);
    if (c == NULL) {
        (void)close(fd);
        return -ENOMEM;
    }
    c->fd = fd;
    memcpy(c->ifname, ifname, strlen(ifname));
    wmr_hal_cia402_init(&c->backend, &socketcan_port, c, out);
    return 0;
}

void wmr_hal_socketcan_destroy(wmr_hal *hal)
{
    socketcan_ctx *c;
    if (hal == NULL || hal->ctx == NULL) {
        return;
    }
    c = (socketcan_ctx *)hal->ctx;
    (void)close(c->fd);
    free(c);
    hal->ctx = NULL;
    hal->ops = NULL;
}
