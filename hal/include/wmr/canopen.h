/*
 * CANopen (CiA 301) and CiA 402 frame codecs: the frames the master of
 * hal/src/cia402_master.c sends and receives, and nothing else. docs/can.md
 * lists every frame with its id, length and layout; tools/wmr.dbc decodes them.
 *
 * Pure C11: no I/O, no clock, no heap, no global state. Every function is O(1).
 * Encoders cannot fail for valid arguments and fill a whole wmr_can_frame
 * (unused data bytes are zero). Decoders validate the id, the length (DLC) and
 * every field they read, and return 0 or a negative errno-style code:
 *   -EINVAL    the frame is not of this kind (wrong id range) or a field is bad
 *   -EMSGSIZE  the DLC is wrong for this kind of frame
 *   -EPROTO    a protocol violation (e.g. an SDO reply that answers another request)
 * On error the output is left untouched.
 */
#ifndef WMR_CANOPEN_H
#define WMR_CANOPEN_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A classical CAN frame, as Linux struct can_frame without the padding.
 * id: 11-bit identifier, or WMR_CAN_ERR_FLAG | error class bits for an error
 * frame from the controller (the values are Linux's <linux/can/error.h>). */
typedef struct wmr_can_frame {
    uint32_t id;
    uint8_t dlc; /* 0..8 */
    uint8_t data[8];
} wmr_can_frame;

#define WMR_CAN_ERR_FLAG             0x20000000u /* CAN_ERR_FLAG */
#define WMR_CAN_ERR_MASK             0x1FFFFFFFu
#define WMR_CAN_ERR_TX_TIMEOUT       0x00000001u
#define WMR_CAN_ERR_LOSTARB          0x00000002u
#define WMR_CAN_ERR_CRTL             0x00000004u
#define WMR_CAN_ERR_PROT             0x00000008u
#define WMR_CAN_ERR_TRX              0x00000010u
#define WMR_CAN_ERR_ACK              0x00000020u
#define WMR_CAN_ERR_BUSOFF           0x00000040u
#define WMR_CAN_ERR_BUSERROR         0x00000080u
#define WMR_CAN_ERR_RESTARTED        0x00000100u
/* data[1] of a CRTL error frame */
#define WMR_CAN_ERR_CRTL_RX_OVERFLOW 0x01u
#define WMR_CAN_ERR_CRTL_TX_OVERFLOW 0x02u
#define WMR_CAN_ERR_CRTL_RX_PASSIVE  0x10u
#define WMR_CAN_ERR_CRTL_TX_PASSIVE  0x20u

/* CANopen function codes (CiA 301 predefined connection set), + node id. */
#define WMR_COB_NMT       0x000u
#define WMR_COB_SYNC      0x080u
#define WMR_COB_EMCY      0x080u /* 0x081..0x0FF */
#define WMR_COB_TPDO1     0x180u
#define WMR_COB_RPDO1     0x200u
#define WMR_COB_TPDO2     0x280u
#define WMR_COB_SDO_TX    0x580u /* server (drive) -> client (master) */
#define WMR_COB_SDO_RX    0x600u /* client -> server */
#define WMR_COB_HEARTBEAT 0x700u

#define WMR_CANOPEN_NODE_MIN 1u
#define WMR_CANOPEN_NODE_MAX 127u

/* ---- NMT (id 0x000, dlc 2: command, node id; node 0 = all) ---- */
typedef enum wmr_nmt_command {
    WMR_NMT_START = 0x01,
    WMR_NMT_STOP = 0x02,
    WMR_NMT_ENTER_PREOPERATIONAL = 0x80,
    WMR_NMT_RESET_NODE = 0x81,
    WMR_NMT_RESET_COMMUNICATION = 0x82,
} wmr_nmt_command;

void wmr_nmt_encode(wmr_can_frame *f, wmr_nmt_command cmd, uint8_t node_id);
int wmr_nmt_decode(const wmr_can_frame *f, wmr_nmt_command *cmd, uint8_t *node_id);

/* ---- SYNC (id 0x080, dlc 0; the counter variant, dlc 1, is accepted) ---- */
void wmr_sync_encode(wmr_can_frame *f);
int wmr_sync_decode(const wmr_can_frame *f);

/* ---- Heartbeat / boot-up (id 0x700 + node, dlc 1: NMT state) ---- */
typedef enum wmr_nmt_state {
    WMR_NMT_STATE_BOOTUP = 0x00,
    WMR_NMT_STATE_STOPPED = 0x04,
    WMR_NMT_STATE_OPERATIONAL = 0x05,
    WMR_NMT_STATE_PREOPERATIONAL = 0x7F,
} wmr_nmt_state;

void wmr_heartbeat_encode(wmr_can_frame *f, uint8_t node_id, wmr_nmt_state state);
int wmr_heartbeat_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_nmt_state *state);

/* ---- EMCY (id 0x080 + node, dlc 8: error code u16, error register u8,
 * 5 manufacturer bytes). Error code 0x0000 means "error reset / no error". ---- */
typedef struct wmr_emcy {
    uint8_t node_id;
    uint16_t error_code;
    uint8_t error_register; /* 0x1001 */
    uint8_t manufacturer[5];
} wmr_emcy;

void wmr_emcy_encode(wmr_can_frame *f, const wmr_emcy *e);
int wmr_emcy_decode(const wmr_can_frame *f, wmr_emcy *e);

/* ---- SDO, expedited transfers only (id 0x600 + node requests, 0x580 + node
 * replies, dlc 8: command byte, index u16, subindex, data u32). ---- */
typedef enum wmr_sdo_kind {
    WMR_SDO_DOWNLOAD_REQ = 1,  /* client writes: ccs 1, expedited, size given */
    WMR_SDO_DOWNLOAD_RESP = 2, /* server acknowledges a write: 0x60 */
    WMR_SDO_UPLOAD_REQ = 3,    /* client reads: 0x40 */
    WMR_SDO_UPLOAD_RESP = 4,   /* server answers a read, expedited, size given */
    WMR_SDO_ABORT = 5,         /* either side: 0x80, data = abort code */
} wmr_sdo_kind;

typedef struct wmr_sdo {
    wmr_sdo_kind kind;
    uint8_t node_id;
    uint16_t index;
    uint8_t subindex;
    uint8_t size;   /* data bytes 1..4 for DOWNLOAD_REQ / UPLOAD_RESP, else 0 */
    uint32_t value; /* the data (little-endian on the bus), or the abort code */
} wmr_sdo;

/* Abort codes (CiA 301) used by the drive server and reported by the master. */
#define WMR_SDO_ABORT_TIMEOUT      0x05040000u
#define WMR_SDO_ABORT_BAD_COMMAND  0x05040001u
#define WMR_SDO_ABORT_READ_ONLY    0x06010002u
#define WMR_SDO_ABORT_WRITE_ONLY   0x06010001u
#define WMR_SDO_ABORT_NO_OBJECT    0x06020000u
#define WMR_SDO_ABORT_CANNOT_MAP   0x06040041u
#define WMR_SDO_ABORT_MAP_TOO_LONG 0x06040042u
#define WMR_SDO_ABORT_LENGTH       0x06070010u
#define WMR_SDO_ABORT_NO_SUBINDEX  0x06090011u
#define WMR_SDO_ABORT_VALUE_RANGE  0x06090030u
#define WMR_SDO_ABORT_GENERAL      0x08000000u
#define WMR_SDO_ABORT_STATE        0x08000022u

/* to_server: 1 for a request frame (0x600 + node), 0 for a reply (0x580 + node).
 * s->size must be 1..4 for DOWNLOAD_REQ and UPLOAD_RESP. */
void wmr_sdo_encode(wmr_can_frame *f, const wmr_sdo *s, int to_server);
/* Decodes either direction; *to_server tells which. Segmented and block
 * transfers are rejected with -EPROTO (the master uses none). */
int wmr_sdo_decode(const wmr_can_frame *f, wmr_sdo *s, int *to_server);

/* ---- PDOs as mapped by the master (docs/can.md) ----
 * RPDO1 (0x200 + node, dlc 4): controlword 0x6040 u16, target torque 0x6071 i16.
 * TPDO1 (0x180 + node, dlc 6): statusword 0x6041 u16, position actual 0x6064 i32.
 * TPDO2 (0x280 + node, dlc 4): velocity actual 0x606C i32.
 * (0x6041 + 0x6064 + 0x606C are 80 bits: more than one classical frame.) */
typedef struct wmr_rpdo1 {
    uint16_t controlword;
    int16_t target_torque_permille; /* per mille of 0x6076 */
} wmr_rpdo1;

typedef struct wmr_tpdo1 {
    uint16_t statusword;
    int32_t position_counts;
} wmr_tpdo1;

void wmr_rpdo1_encode(wmr_can_frame *f, uint8_t node_id, const wmr_rpdo1 *p);
int wmr_rpdo1_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_rpdo1 *p);
void wmr_tpdo1_encode(wmr_can_frame *f, uint8_t node_id, const wmr_tpdo1 *p);
int wmr_tpdo1_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_tpdo1 *p);
void wmr_tpdo2_encode(wmr_can_frame *f, uint8_t node_id, int32_t velocity_counts_s);
int wmr_tpdo2_decode(const wmr_can_frame *f, uint8_t *node_id, int32_t *velocity_counts_s);

/* ---- Linux CAN error frames ---- */
typedef struct wmr_can_error {
    uint32_t classes;   /* WMR_CAN_ERR_* bits of the id */
    uint8_t controller; /* data[1]: WMR_CAN_ERR_CRTL_* */
    uint8_t protocol;   /* data[2] */
    uint8_t tx_errors;  /* data[6] */
    uint8_t rx_errors;  /* data[7] */
} wmr_can_error;

/* The WMR_HAL_FAULT_* bits (wmr/hal.h) an error frame stands for: bus-off ->
 * BUS_OFF; missing ACK, TX timeout, error-passive or overflowing controller ->
 * BUS_ERROR; arbitration lost, protocol violations, restarts -> none (counted). */
uint32_t wmr_can_error_faults(const wmr_can_error *e);
int wmr_can_error_decode(const wmr_can_frame *f, wmr_can_error *e);

/* ---- CiA 402 statusword states (mask/value pairs of the standard) ---- */
typedef enum wmr_cia402_state {
    WMR_CIA402_NOT_READY = 0,         /* mask 0x4F value 0x00 */
    WMR_CIA402_SWITCH_ON_DISABLED,    /* 0x4F / 0x40 */
    WMR_CIA402_READY_TO_SWITCH_ON,    /* 0x6F / 0x21 */
    WMR_CIA402_SWITCHED_ON,           /* 0x6F / 0x23 */
    WMR_CIA402_OPERATION_ENABLED,     /* 0x6F / 0x27 */
    WMR_CIA402_QUICK_STOP_ACTIVE,     /* 0x6F / 0x07 */
    WMR_CIA402_FAULT_REACTION_ACTIVE, /* 0x4F / 0x0F */
    WMR_CIA402_FAULT,                 /* 0x4F / 0x08 */
    WMR_CIA402_UNKNOWN,               /* no pair matches */
} wmr_cia402_state;

#define WMR_CW_SHUTDOWN         0x0006u
#define WMR_CW_SWITCH_ON        0x0007u
#define WMR_CW_ENABLE_OPERATION 0x000Fu
#define WMR_CW_DISABLE_VOLTAGE  0x0000u
#define WMR_CW_QUICK_STOP       0x0002u
#define WMR_CW_FAULT_RESET      0x0080u /* acts on the rising edge */

wmr_cia402_state wmr_cia402_decode_statusword(uint16_t statusword);
const char *wmr_cia402_state_name(wmr_cia402_state s);

/* candump -l style text of a frame ("181#2700E8030000"), for logs and
 * messages. buf needs 32 bytes; returns the length written. */
int wmr_can_frame_format(const wmr_can_frame *f, char *buf, unsigned buf_len);

#ifdef __cplusplus
}
#endif

#endif /* WMR_CANOPEN_H */
