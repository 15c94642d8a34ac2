// CANopen / CiA 402 codecs: layouts byte for byte, bad frames, and random
// frames through every decoder (decode then encode gives the frame back).
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <random>
#include <string>

#include "wmr_test_seed.h"

extern "C" {
#include "wmr/canopen.h"
#include "wmr/hal.h"
}

namespace {

std::string text(const wmr_can_frame &f)
{
    char buf[40];
    wmr_can_frame_format(&f, buf, sizeof buf);
    return buf;
}

wmr_can_frame frame(uint32_t id, std::initializer_list<uint8_t> bytes)
{
    wmr_can_frame f{};
    f.id = id;
    f.dlc = static_cast<uint8_t>(bytes.size());
    size_t i = 0;
    for (auto b : bytes) {
        f.data[i++] = b;
    }
    return f;
}

} // namespace

TEST(CanopenCodec, NmtLayoutAndErrors)
{
    wmr_can_frame f;
    wmr_nmt_encode(&f, WMR_NMT_RESET_COMMUNICATION, 2);
    EXPECT_EQ(text(f), "000#8202");
    wmr_nmt_command c;
    uint8_t n = 0;
    ASSERT_EQ(wmr_nmt_decode(&f, &c, &n), 0);
    EXPECT_EQ(c, WMR_NMT_RESET_COMMUNICATION);
    EXPECT_EQ(n, 2);
    EXPECT_EQ(wmr_nmt_decode(&(f = frame(0x000, {0x01})), &c, &n), -EMSGSIZE);
    EXPECT_EQ(wmr_nmt_decode(&(f = frame(0x000, {0x03, 0x01})), &c, &n), -EINVAL);
    EXPECT_EQ(wmr_nmt_decode(&(f = frame(0x000, {0x01, 0x80})), &c, &n), -EINVAL);
    EXPECT_EQ(wmr_nmt_decode(&(f = frame(0x001, {0x01, 0x01})), &c, &n), -EINVAL);
}

TEST(CanopenCodec, SyncHeartbeatEmcy)
{
    wmr_can_frame f;
    wmr_sync_encode(&f);
    EXPECT_EQ(text(f), "080#");
    EXPECT_EQ(wmr_sync_decode(&f), 0);
    EXPECT_EQ(wmr_sync_decode(&(f = frame(0x080, {1, 2}))), -EMSGSIZE);

    wmr_heartbeat_encode(&f, 5, WMR_NMT_STATE_OPERATIONAL);
    EXPECT_EQ(text(f), "705#05");
    uint8_t node = 0;
    wmr_nmt_state st;
    ASSERT_EQ(wmr_heartbeat_decode(&f, &node, &st), 0);
    EXPECT_EQ(node, 5);
    EXPECT_EQ(st, WMR_NMT_STATE_OPERATIONAL);
    EXPECT_EQ(wmr_heartbeat_decode(&(f = frame(0x705, {0x06})), &node, &st), -EINVAL);
    EXPECT_EQ(wmr_heartbeat_decode(&(f = frame(0x705, {})), &node, &st), -EMSGSIZE);
    EXPECT_EQ(wmr_heartbeat_decode(&(f = frame(0x700, {0x05})), &node, &st), -EINVAL);

    wmr_emcy e{2, 0x2310, 0x03, {1, 2, 3, 4, 5}};
    wmr_emcy_encode(&f, &e);
    EXPECT_EQ(text(f), "082#1023030102030405");
    wmr_emcy d{};
    ASSERT_EQ(wmr_emcy_decode(&f, &d), 0);
    EXPECT_EQ(d.node_id, 2);
    EXPECT_EQ(d.error_code, 0x2310);
    EXPECT_EQ(d.error_register, 0x03);
    EXPECT_EQ(wmr_emcy_decode(&(f = frame(0x082, {0x10, 0x23})), &d), -EMSGSIZE);
    EXPECT_EQ(wmr_emcy_decode(&(f = frame(0x080, {0, 0, 0, 0, 0, 0, 0, 0})), &d), -EINVAL) << "0x080 is SYNC";
}

TEST(CanopenCodec, SdoExpedited)
{
    wmr_can_frame f;
    wmr_sdo s{WMR_SDO_DOWNLOAD_REQ, 1, 0x1017, 0, 2, 50};
    wmr_sdo_encode(&f, &s, 1);
    EXPECT_EQ(text(f), "601#2B17100032000000");
    s = {WMR_SDO_DOWNLOAD_REQ, 1, 0x1400, 1, 4, 0x80000201u};
    wmr_sdo_encode(&f, &s, 1);
    EXPECT_EQ(text(f), "601#2300140101020080");
    s = {WMR_SDO_UPLOAD_RESP, 1, 0x6076, 0, 4, 10000};
    wmr_sdo_encode(&f, &s, 0);
    EXPECT_EQ(text(f), "581#4376600010270000");
    s = {WMR_SDO_ABORT, 3, 0x2000, 1, 0, WMR_SDO_ABORT_NO_OBJECT};
    wmr_sdo_encode(&f, &s, 0);
    EXPECT_EQ(text(f), "583#8000200100000206");

    wmr_sdo d{};
    int to_server = -1;
    ASSERT_EQ(wmr_sdo_decode(&(f = frame(0x582, {0x4F, 0x60, 0x60, 0x00, 0x0A, 0xEE, 0xEE, 0xEE})), &d, &to_server), 0);
    EXPECT_EQ(to_server, 0);
    EXPECT_EQ(d.kind, WMR_SDO_UPLOAD_RESP);
    EXPECT_EQ(d.size, 1);
    EXPECT_EQ(d.value, 0x0Au) << "bytes past the size are not data";
    EXPECT_EQ(d.index, 0x6060);
    ASSERT_EQ(wmr_sdo_decode(&(f = frame(0x582, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0})), &d, &to_server), 0);
    EXPECT_EQ(d.kind, WMR_SDO_DOWNLOAD_RESP);
    ASSERT_EQ(wmr_sdo_decode(&(f = frame(0x602, {0x80, 0x60, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06})), &d, &to_server), 0);
    EXPECT_EQ(to_server, 1);
    EXPECT_EQ(d.kind, WMR_SDO_ABORT);
    EXPECT_EQ(d.value, WMR_SDO_ABORT_NO_OBJECT);
    // segmented upload response, segmented download, wrong length, wrong id
    EXPECT_EQ(wmr_sdo_decode(&(f = frame(0x581, {0x41, 0x08, 0x10, 0, 20, 0, 0, 0})), &d, &to_server), -EPROTO);
    EXPECT_EQ(wmr_sdo_decode(&(f = frame(0x601, {0x21, 0x08, 0x10, 0, 20, 0, 0, 0})), &d, &to_server), -EPROTO);
    EXPECT_EQ(wmr_sdo_decode(&(f = frame(0x601, {0x23, 0x08, 0x10, 0})), &d, &to_server), -EMSGSIZE);
    EXPECT_EQ(wmr_sdo_decode(&(f = frame(0x680, {0x40, 0, 0x10, 0, 0, 0, 0, 0})), &d, &to_server), -EINVAL);
    EXPECT_EQ(wmr_sdo_decode(&(f = frame(0x581, {0xA0, 0, 0x10, 0, 0, 0, 0, 0})), &d, &to_server), -EPROTO)
        << "block upload";
}

TEST(CanopenCodec, Pdos)
{
    wmr_can_frame f;
    wmr_rpdo1 r{0x000F, -225};
    wmr_rpdo1_encode(&f, 2, &r);
    EXPECT_EQ(text(f), "202#0F001FFF");
    uint8_t node = 0;
    wmr_rpdo1 rd{};
    ASSERT_EQ(wmr_rpdo1_decode(&f, &node, &rd), 0);
    EXPECT_EQ(rd.target_torque_permille, -225);
    wmr_tpdo1 t{0x0237, -2};
    wmr_tpdo1_encode(&f, 1, &t);
    EXPECT_EQ(text(f), "181#3702FEFFFFFF");
    wmr_tpdo1 td{};
    ASSERT_EQ(wmr_tpdo1_decode(&f, &node, &td), 0);
    EXPECT_EQ(td.position_counts, -2);
    EXPECT_EQ(td.statusword, 0x0237);
    wmr_tpdo2_encode(&f, 1, INT32_MIN);
    EXPECT_EQ(text(f), "281#00000080");
    int32_t v = 0;
    ASSERT_EQ(wmr_tpdo2_decode(&f, &node, &v), 0);
    EXPECT_EQ(v, INT32_MIN);
    EXPECT_EQ(wmr_tpdo1_decode(&(f = frame(0x181, {0x37, 0x02, 0, 0, 0})), &node, &td), -EMSGSIZE);
    EXPECT_EQ(wmr_tpdo2_decode(&(f = frame(0x281, {0, 0, 0, 0, 0})), &node, &v), -EMSGSIZE);
    EXPECT_EQ(wmr_rpdo1_decode(&(f = frame(0x200, {0, 0, 0, 0})), &node, &rd), -EINVAL);
    EXPECT_EQ(wmr_tpdo1_decode(&(f = frame(0x280, {0, 0, 0, 0, 0, 0})), &node, &td), -EINVAL);
}

TEST(CanopenCodec, StatuswordStates)
{
    struct Case {
        uint16_t sw;
        wmr_cia402_state st;
    };
    const Case cases[] = {
        {0x0000, WMR_CIA402_NOT_READY},
        {0x0250, WMR_CIA402_SWITCH_ON_DISABLED},
        {0x0240, WMR_CIA402_SWITCH_ON_DISABLED},
        {0x0231, WMR_CIA402_READY_TO_SWITCH_ON},
        {0x0233, WMR_CIA402_SWITCHED_ON},
        {0x0237, WMR_CIA402_OPERATION_ENABLED},
        {0x1637, WMR_CIA402_OPERATION_ENABLED},
        {0x0217, WMR_CIA402_QUICK_STOP_ACTIVE},
        {0x021F, WMR_CIA402_FAULT_REACTION_ACTIVE},
        {0x0218, WMR_CIA402_FAULT},
        {0x0238, WMR_CIA402_FAULT},
        {0x0001, WMR_CIA402_UNKNOWN},
    };
    for (const auto &c : cases) {
        EXPECT_EQ(wmr_cia402_decode_statusword(c.sw), c.st) << std::hex << c.sw;
    }
}

TEST(CanopenCodec, ErrorFramesToFaults)
{
    wmr_can_frame f{};
    wmr_can_error e{};
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_BUSOFF;
    f.dlc = 8;
    ASSERT_EQ(wmr_can_error_decode(&f, &e), 0);
    EXPECT_EQ(wmr_can_error_faults(&e), WMR_HAL_FAULT_BUS_OFF);
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_ACK;
    ASSERT_EQ(wmr_can_error_decode(&f, &e), 0);
    EXPECT_EQ(wmr_can_error_faults(&e), WMR_HAL_FAULT_BUS_ERROR);
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_CRTL;
    f.data[1] = WMR_CAN_ERR_CRTL_TX_PASSIVE;
    ASSERT_EQ(wmr_can_error_decode(&f, &e), 0);
    EXPECT_EQ(wmr_can_error_faults(&e), WMR_HAL_FAULT_BUS_ERROR);
    f.data[1] = 0x04; // RX warning only
    ASSERT_EQ(wmr_can_error_decode(&f, &e), 0);
    EXPECT_EQ(wmr_can_error_faults(&e), 0u);
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_LOSTARB | WMR_CAN_ERR_PROT | WMR_CAN_ERR_RESTARTED;
    ASSERT_EQ(wmr_can_error_decode(&f, &e), 0);
    EXPECT_EQ(wmr_can_error_faults(&e), 0u);
    f.dlc = 4;
    EXPECT_EQ(wmr_can_error_decode(&f, &e), -EMSGSIZE);
    f.id = 0x081;
    EXPECT_EQ(wmr_can_error_decode(&f, &e), -EINVAL);
}

// Random frames into every decoder: never a crash, an out-of-range field or a
// half-written output; whatever decodes re-encodes to the same frame.
TEST(CanopenCodec, RandomFramesRoundTrip)
{
    std::mt19937_64 rng(wmr_test_seed(20261213));
    std::uniform_int_distribution<uint32_t> id_dist(0, 0x7FF);
    std::uniform_int_distribution<int> dlc_dist(0, 8);
    std::uniform_int_distribution<int> byte_dist(0, 255);
    int decoded = 0;
    for (int n = 0; n < 200000; ++n) {
        wmr_can_frame f{};
        // bias towards the ids the codecs know
        const uint32_t bases[] = {0x000, 0x080, 0x180, 0x200, 0x280, 0x580, 0x600, 0x700};
        f.id = (n % 2) ? id_dist(rng)
                       : bases[static_cast<size_t>(n / 2) % 8] + (static_cast<uint32_t>(byte_dist(rng)) & 0x7Fu);
        f.dlc = static_cast<uint8_t>(dlc_dist(rng));
        for (int i = 0; i < f.dlc; ++i) {
            f.data[i] = static_cast<uint8_t>(byte_dist(rng));
        }
        wmr_can_frame g{};
        uint8_t node = 0;
        wmr_nmt_command c;
        wmr_nmt_state st;
        wmr_emcy e;
        wmr_rpdo1 r;
        wmr_tpdo1 t;
        int32_t v;
        wmr_sdo s;
        int to_server;
        if (wmr_nmt_decode(&f, &c, &node) == 0) {
            wmr_nmt_encode(&g, c, node);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_heartbeat_decode(&f, &node, &st) == 0) {
            ASSERT_GE(node, 1);
            wmr_heartbeat_encode(&g, node, st);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_emcy_decode(&f, &e) == 0) {
            wmr_emcy_encode(&g, &e);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_rpdo1_decode(&f, &node, &r) == 0) {
            wmr_rpdo1_encode(&g, node, &r);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_tpdo1_decode(&f, &node, &t) == 0) {
            wmr_tpdo1_encode(&g, node, &t);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_tpdo2_decode(&f, &node, &v) == 0) {
            wmr_tpdo2_encode(&g, node, v);
            ASSERT_EQ(text(g), text(f));
            ++decoded;
        }
        if (wmr_sdo_decode(&f, &s, &to_server) == 0) {
            ASSERT_GE(s.node_id, 1);
            ASSERT_LE(s.node_id, 127);
            wmr_sdo_encode(&g, &s, to_server);
            wmr_sdo s2{};
            int ts2 = -1;
            ASSERT_EQ(wmr_sdo_decode(&g, &s2, &ts2), 0);
            ASSERT_EQ(ts2, to_server);
            ASSERT_EQ(s2.kind, s.kind);
            ASSERT_EQ(s2.index, s.index);
            ASSERT_EQ(s2.subindex, s.subindex);
            ASSERT_EQ(s2.value, s.value);
            ++decoded;
        }
        (void)wmr_cia402_decode_statusword(static_cast<uint16_t>(f.data[0] | (f.data[1] << 8)));
    }
    EXPECT_GT(decoded, 5000) << "the random frames must reach every decoder";
}
