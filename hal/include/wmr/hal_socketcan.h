/*
 * SocketCAN backend of the HAL: the CiA 402 master (wmr/cia402_master.h) on a
 * CAN_RAW socket bound to one interface (e.g. "can0", "vcan0").
 *
 *  - receive filters (CAN_RAW_FILTER) for exactly the ids the master receives
 *    (EMCY, TPDO1, TPDO2, SDO reply, heartbeat of both nodes); set by start()
 *  - error frames (CAN_RAW_ERR_FILTER): bus-off -> WMR_HAL_FAULT_BUS_OFF;
 *    missing ACK, TX timeout, transceiver, error-passive or overflowing
 *    controller -> WMR_HAL_FAULT_BUS_ERROR
 *  - non-blocking socket; read() polls with a timeout up to its deadline and
 *    never past it; a full send queue (ENOBUFS) drops the frame and counts it
 *    (wmr_hal_stats.tx_enobufs), it never blocks
 *  - kernel receive timestamps (SO_TIMESTAMPNS, CLOCK_REALTIME) in
 *    wmr_hal_feedback.rx_time_ns
 *
 * The ops follow wmr/hal.h. read() returns the number of drives whose TPDO1
 * arrived (0..2), or -EIO once a fault is latched (the feedback is filled
 * all the same: fault_flags, fault_drive_mask, emcy_code), or another negative
 * errno on a socket error. start() blocks for the boot (a few hundred ms on
 * a healthy bus; bounded by the master's timeouts) and returns 0 once both
 * drives are Operation enabled.
 */
#ifndef WMR_HAL_SOCKETCAN_H
#define WMR_HAL_SOCKETCAN_H

#include <stddef.h>

#include "wmr/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Opens a CAN_RAW socket on ifname and fills *out. Allocates the backend's
 * context (freed by wmr_hal_socketcan_destroy). Returns 0, or a negative errno
 * (-ENODEV: no such interface; -EAFNOSUPPORT: the kernel has no SocketCAN)
 * with a message naming the interface in err (may be NULL). */
int wmr_hal_socketcan_create(wmr_hal *out, const char *ifname, char *err, size_t err_len);

/* Closes the socket and frees the context; *hal is cleared. NULL-safe. */
void wmr_hal_socketcan_destroy(wmr_hal *hal);

/* The master's fault text and SYNC count: the HAL's error_text and get_stats
 * (wmr/hal.h). */

#ifdef __cplusplus
}
#endif

#endif /* WMR_HAL_SOCKETCAN_H */
