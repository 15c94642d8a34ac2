/*
 * The LCM channels of the service mode (docs/logging.md, docs/service.md):
 * the one place their names are written in C.
 */
#ifndef WMR_SVC_CHANNELS_H
#define WMR_SVC_CHANNELS_H

#define WMR_CHANNEL_CMD     "WMR_CMD"     /* wmr.command_t: operator -> service, signed */
#define WMR_CHANNEL_ACK     "WMR_ACK"     /* wmr.ack_t: service -> operator, one per command */
#define WMR_CHANNEL_SERVICE "WMR_SERVICE" /* wmr.service_status_t: the service's state (slow) */

#endif /* WMR_SVC_CHANNELS_H */
