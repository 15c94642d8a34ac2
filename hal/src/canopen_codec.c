/* CANopen / CiA 402 frame codecs (wmr/canopen.h). Little-endian on the bus. */
#include "wmr/canopen.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "wmr/hal.h"

static void frame_init(wmr_can_frame *f, uint32_t id, uint8_t dlc)
{
    memset(f, 0, sizeof *f);
    f->id = id;
    f->dlc = dlc;
}

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)((unsigned)p[0] | ((unsigned)p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Two's complement without implementation-defined conversions. */
static int32_t s32_from_u32(uint32_t v)
{
    return (v <= 0x7FFFFFFFu) ? (int32_t)v : (int32_t)(v - 0x80000000u) - 0x7FFFFFFF - 1;
}

static int16_t s16_from_u16(uint16_t v)
{
    return (v <= 0x7FFFu) ? (int16_t)v : (int16_t)((int32_t)v - 0x10000);
}

static uint32_t u32_from_s32(int32_t v)
{
    return (uint32_t)v; /* well defined: modulo 2^32 */
}

static uint16_t u16_from_s16(int16_t v)
{
    return (uint16_t)v;
}

/* Node id of a frame whose id is base + node, 1..127; 0 if not. */
static uint8_t node_of(uint32_t id, uint32_t base)
{
    if (id <= base || id > base + WMR_CANOPEN_NODE_MAX) {
        return 0;
    }
    return (uint8_t)(id - base);
}

/* ---- NMT ---- */
void wmr_nmt_encode(wmr_can_frame *f, wmr_nmt_command cmd, uint8_t node_id)
{
    frame_init(f, WMR_COB_NMT, 2);
    f->data[0] = (uint8_t)cmd;
    f->data[1] = node_id;
}

int wmr_nmt_decode(const wmr_can_frame *f, wmr_nmt_command *cmd, uint8_t *node_id)
{
    if (f->id != WMR_COB_NMT) {
        return -EINVAL;
    }
    if (f->dlc != 2) {
        return -EMSGSIZE;
    }
    switch (f->data[0]) {
    case WMR_NMT_START:
    case WMR_NMT_STOP:
    case WMR_NMT_ENTER_PREOPERATIONAL:
    case WMR_NMT_RESET_NODE:
    case WMR_NMT_RESET_COMMUNICATION: break;
    default: return -EINVAL;
    }
    if (f->data[1] > WMR_CANOPEN_NODE_MAX) {
        return -EINVAL;
    }
    *cmd = (wmr_nmt_command)f->data[0];
    *node_id = f->data[1];
    return 0;
}

/* ---- SYNC ---- */
void wmr_sync_encode(wmr_can_frame *f)
{
    frame_init(f, WMR_COB_SYNC, 0);
}

int wmr_sync_decode(const wmr_can_frame *f)
{
    if (f->id != WMR_COB_SYNC) {
        return -EINVAL;
    }
    if (f->dlc > 1) {
        return -EMSGSIZE;
    }
    return 0;
}

/* ---- Heartbeat ---- */
void wmr_heartbeat_encode(wmr_can_frame *f, uint8_t node_id, wmr_nmt_state state)
{
    frame_init(f, WMR_COB_HEARTBEAT + node_id, 1);
    f->data[0] = (uint8_t)state;
}

int wmr_heartbeat_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_nmt_state *state)
{
    const uint8_t node = node_of(f->id, WMR_COB_HEARTBEAT);
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 1) {
        return -EMSGSIZE;
    }
    /* bit 7 is the toggle bit of node guarding; heartbeats keep it 0 */
    switch (f->data[0]) {
    case WMR_NMT_STATE_BOOTUP:
    case WMR_NMT_STATE_STOPPED:
    case WMR_NMT_STATE_OPERATIONAL:
    case WMR_NMT_STATE_PREOPERATIONAL: break;
    default: return -EINVAL;
    }
    *node_id = node;
    *state = (wmr_nmt_state)f->data[0];
    return 0;
}

/* ---- EMCY ---- */
void wmr_emcy_encode(wmr_can_frame *f, const wmr_emcy *e)
{
    frame_init(f, WMR_COB_EMCY + e->node_id, 8);
    put_u16(&f->data[0], e->error_code);
    f->data[2] = e->error_register;
    memcpy(&f->data[3], e->manufacturer, 5);
}

int wmr_emcy_decode(const wmr_can_frame *f, wmr_emcy *e)
{
    const uint8_t node = node_of(f->id, WMR_COB_EMCY);
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 8) {
        return -EMSGSIZE;
    }
    e->node_id = node;
    e->error_code = get_u16(&f->data[0]);
    e->error_register = f->data[2];
    memcpy(e->manufacturer, &f->data[3], 5);
    return 0;
}

/* ---- SDO (CiA 301 7.2.4.3) ----
 * Initiate download request: ccs=1 (bits 7..5 = 001), n (bits 3..2) = 4 - size,
 * e=1 (bit 1), s=1 (bit 0): 0x23 (4 bytes), 0x27 (3), 0x2B (2), 0x2F (1).
 * Initiate download response: scs=3: 0x60. Initiate upload request: ccs=2:
 * 0x40. Initiate upload response: scs=2, expedited with size: 0x43/0x47/0x4B/0x4F.
 * Abort: 0x80. */
void wmr_sdo_encode(wmr_can_frame *f, const wmr_sdo *s, int to_server)
{
    const uint32_t base = to_server ? WMR_COB_SDO_RX : WMR_COB_SDO_TX;
    uint8_t size = (s->size >= 1 && s->size <= 4) ? s->size : 4;
    uint32_t value = s->value;
    frame_init(f, base + s->node_id, 8);
    switch (s->kind) {
    case WMR_SDO_DOWNLOAD_REQ: f->data[0] = (uint8_t)(0x23u | ((unsigned)(4u - size) << 2)); break;
    case WMR_SDO_UPLOAD_RESP: f->data[0] = (uint8_t)(0x43u | ((unsigned)(4u - size) << 2)); break;
    case WMR_SDO_DOWNLOAD_RESP:
        f->data[0] = 0x60u;
        size = 0;
        break;
    case WMR_SDO_UPLOAD_REQ:
        f->data[0] = 0x40u;
        size = 0;
        break;
    case WMR_SDO_ABORT:
    default:
        f->data[0] = 0x80u;
        size = 4;
        break;
    }
    put_u16(&f->data[1], s->index);
    f->data[3] = s->subindex;
    if (size < 4) {
        value &= (size == 0) ? 0u : ((1u << (8u * size)) - 1u);
    }
    put_u32(&f->data[4], value);
}

int wmr_sdo_decode(const wmr_can_frame *f, wmr_sdo *s, int *to_server)
{
    uint8_t node = node_of(f->id, WMR_COB_SDO_RX);
    int request = 1;
    wmr_sdo out;
    const uint8_t cmd = f->data[0];
    if (node == 0) {
        node = node_of(f->id, WMR_COB_SDO_TX);
        request = 0;
    }
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 8) {
        return -EMSGSIZE;
    }
    memset(&out, 0, sizeof out);
    out.node_id = node;
    out.index = get_u16(&f->data[1]);
    out.subindex = f->data[3];
    out.value = get_u32(&f->data[4]);
    if (cmd == 0x80u) {
        out.kind = WMR_SDO_ABORT;
    } else if (request) {
        if ((cmd & 0xE0u) == 0x20u) {
            /* download initiate; only expedited with size indicated */
            if ((cmd & 0x03u) != 0x03u || (cmd & 0x10u) != 0) {
                return -EPROTO;
            }
            out.kind = WMR_SDO_DOWNLOAD_REQ;
            out.size = (uint8_t)(4u - ((cmd >> 2) & 0x03u));
        } else if (cmd == 0x40u) {
            out.kind = WMR_SDO_UPLOAD_REQ;
            out.value = 0;
        } else {
            return -EPROTO;
        }
    } else {
        if (cmd == 0x60u) {
            out.kind = WMR_SDO_DOWNLOAD_RESP;
            out.value = 0;
        } else if ((cmd & 0xE0u) == 0x40u) {
            if ((cmd & 0x03u) != 0x03u || (cmd & 0x10u) != 0) {
                return -EPROTO; /* segmented upload: the master's objects all fit 4 bytes */
            }
            out.kind = WMR_SDO_UPLOAD_RESP;
            out.size = (uint8_t)(4u - ((cmd >> 2) & 0x03u));
        } else {
            return -EPROTO;
        }
    }
    if (out.size > 0 && out.size < 4) {
        out.value &= (1u << (8u * out.size)) - 1u;
    }
    *s = out;
    *to_server = request;
    return 0;
}

/* ---- PDOs ---- */
void wmr_rpdo1_encode(wmr_can_frame *f, uint8_t node_id, const wmr_rpdo1 *p)
{
    frame_init(f, WMR_COB_RPDO1 + node_id, 4);
    put_u16(&f->data[0], p->controlword);
    put_u16(&f->data[2], u16_from_s16(p->target_torque_permille));
}

int wmr_rpdo1_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_rpdo1 *p)
{
    const uint8_t node = node_of(f->id, WMR_COB_RPDO1);
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 4) {
        return -EMSGSIZE;
    }
    *node_id = node;
    p->controlword = get_u16(&f->data[0]);
    p->target_torque_permille = s16_from_u16(get_u16(&f->data[2]));
    return 0;
}

void wmr_tpdo1_encode(wmr_can_frame *f, uint8_t node_id, const wmr_tpdo1 *p)
{
    frame_init(f, WMR_COB_TPDO1 + node_id, 6);
    put_u16(&f->data[0], p->statusword);
    put_u32(&f->data[2], u32_from_s32(p->position_counts));
}

int wmr_tpdo1_decode(const wmr_can_frame *f, uint8_t *node_id, wmr_tpdo1 *p)
{
    const uint8_t node = node_of(f->id, WMR_COB_TPDO1);
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 6) {
        return -EMSGSIZE;
    }
    *node_id = node;
    p->statusword = get_u16(&f->data[0]);
    p->position_counts = s32_from_u32(get_u32(&f->data[2]));
    return 0;
}

void wmr_tpdo2_encode(wmr_can_frame *f, uint8_t node_id, int32_t velocity_counts_s)
{
    frame_init(f, WMR_COB_TPDO2 + node_id, 4);
    put_u32(&f->data[0], u32_from_s32(velocity_counts_s));
}

int wmr_tpdo2_decode(const wmr_can_frame *f, uint8_t *node_id, int32_t *velocity_counts_s)
{
    const uint8_t node = node_of(f->id, WMR_COB_TPDO2);
    if (node == 0) {
        return -EINVAL;
    }
    if (f->dlc != 4) {
        return -EMSGSIZE;
    }
    *node_id = node;
    *velocity_counts_s = s32_from_u32(get_u32(&f->data[0]));
    return 0;
}

/* ---- error frames ---- */
int wmr_can_error_decode(const wmr_can_frame *f, wmr_can_error *e)
{
    if ((f->id & WMR_CAN_ERR_FLAG) == 0) {
        return -EINVAL;
    }
    if (f->dlc != 8) {
        return -EMSGSIZE; /* Linux always sends CAN_ERR_DLC = 8 */
    }
    e->classes = f->id & WMR_CAN_ERR_MASK;
    e->controller = f->data[1];
    e->protocol = f->data[2];
    e->tx_errors = f->data[6];
    e->rx_errors = f->data[7];
    return 0;
}

uint32_t wmr_can_error_faults(const wmr_can_error *e)
{
    uint32_t faults = 0;
    if (e->classes & WMR_CAN_ERR_BUSOFF) {
        faults |= WMR_HAL_FAULT_BUS_OFF;
    }
    if (e->classes & (WMR_CAN_ERR_ACK | WMR_CAN_ERR_TX_TIMEOUT | WMR_CAN_ERR_TRX)) {
        faults |= WMR_HAL_FAULT_BUS_ERROR;
    }
    if ((e->classes & WMR_CAN_ERR_CRTL) &&
        (e->controller & (WMR_CAN_ERR_CRTL_RX_OVERFLOW | WMR_CAN_ERR_CRTL_TX_OVERFLOW | WMR_CAN_ERR_CRTL_RX_PASSIVE |
                          WMR_CAN_ERR_CRTL_TX_PASSIVE))) {
        faults |= WMR_HAL_FAULT_BUS_ERROR;
    }
    return faults;
}

/* ---- CiA 402 states ---- */
wmr_cia402_state wmr_cia402_decode_statusword(uint16_t sw)
{
    const unsigned m4f = sw & 0x4Fu;
    const unsigned m6f = sw & 0x6Fu;
    if (m4f == 0x00u) {
        return WMR_CIA402_NOT_READY;
    }
    if (m4f == 0x40u) {
        return WMR_CIA402_SWITCH_ON_DISABLED;
    }
    if (m4f == 0x0Fu) {
        return WMR_CIA402_FAULT_REACTION_ACTIVE;
    }
    if (m4f == 0x08u) {
        return WMR_CIA402_FAULT;
    }
    switch (m6f) {
    case 0x21u: return WMR_CIA402_READY_TO_SWITCH_ON;
    case 0x23u: return WMR_CIA402_SWITCHED_ON;
    case 0x27u: return WMR_CIA402_OPERATION_ENABLED;
    case 0x07u: return WMR_CIA402_QUICK_STOP_ACTIVE;
    default: return WMR_CIA402_UNKNOWN;
    }
}

const char *wmr_cia402_state_name(wmr_cia402_state s)
{
    switch (s) {
    case WMR_CIA402_NOT_READY: return "Not ready to switch on";
    case WMR_CIA402_SWITCH_ON_DISABLED: return "Switch on disabled";
    case WMR_CIA402_READY_TO_SWITCH_ON: return "Ready to switch on";
    case WMR_CIA402_SWITCHED_ON: return "Switched on";
    case WMR_CIA402_OPERATION_ENABLED: return "Operation enabled";
    case WMR_CIA402_QUICK_STOP_ACTIVE: return "Quick stop active";
    case WMR_CIA402_FAULT_REACTION_ACTIVE: return "Fault reaction active";
    case WMR_CIA402_FAULT: return "Fault";
    case WMR_CIA402_UNKNOWN:
    default: return "unknown";
    }
}

int wmr_can_frame_format(const wmr_can_frame *f, char *buf, unsigned buf_len)
{
    static const char hex[] = "0123456789ABCDEF";
    char tmp[32];
    unsigned n = 0;
    unsigned i;
    const unsigned dlc = f->dlc <= 8 ? f->dlc : 8u;
    if (f->id & WMR_CAN_ERR_FLAG) {
        n = (unsigned)snprintf(tmp, sizeof tmp, "%08X#", (unsigned)(f->id & (WMR_CAN_ERR_FLAG | WMR_CAN_ERR_MASK)));
    } else {
        n = (unsigned)snprintf(tmp, sizeof tmp, "%03X#", (unsigned)(f->id & 0x7FFu));
    }
    /* cppcheck-suppress knownConditionTrueFalse ; dlc is the frame's (0..8), not a constant: cppcheck 2.10 value-flow false positive */
    for (i = 0; i < dlc; ++i) {
        tmp[n++] = hex[f->data[i] >> 4];
        tmp[n++] = hex[f->data[i] & 0x0Fu];
    }
    tmp[n] = '\0';
    if (buf_len == 0) {
        return (int)n;
    }
    if (n >= buf_len) {
        n = buf_len - 1u;
    }
    memcpy(buf, tmp, n);
    buf[n] = '\0';
    return (int)n;
}
