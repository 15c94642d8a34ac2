// Configuration files: defaults, the shipped files, and one test per kind of bad input.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <string>

extern "C" {
#include "wmr/config.h"
}

namespace {

struct Parsed {
    int rc;
    std::string err;
    wmr_params params;
};

Parsed parse(const std::string &text)
{
    Parsed p{};
    char err[WMR_ERR_LEN] = {0};
    std::memset(&p.params, 0xab, sizeof p.params); // untouched on error
    p.rc = wmr_config_parse(text.c_str(), "t.ini", &p.params, err, sizeof err);
    p.err = err;
    return p;
}

bool untouched(const wmr_params &p)
{
    const auto *b = reinterpret_cast<const unsigned char *>(&p);
    for (size_t i = 0; i < sizeof p; ++i) {
        if (b[i] != 0xab) {
            return false;
        }
    }
    return true;
}

} // namespace

TEST(Config, ShippedDefaultEqualsBuiltIn)
{
    wmr_params file{}, builtin{};
    char err[WMR_ERR_LEN] = {0};
    ASSERT_EQ(0, wmr_config_load(WMR_CONFIG_DIR "/default.ini", &file, err, sizeof err)) << err;
    wmr_config_defaults(&builtin);
    EXPECT_EQ(wmr_model_hash(&builtin.robot, &builtin.weights), wmr_model_hash(&file.robot, &file.weights));
    EXPECT_EQ(0, std::memcmp(&file, &builtin, sizeof file));
    EXPECT_DOUBLE_EQ(30.0, file.robot.tau_max_nm);
    EXPECT_DOUBLE_EQ(120.5, file.robot.body_mass_kg);
}

TEST(Config, LoadVariantChangesOnlyTheLoad)
{
    wmr_params load{}, base{};
    char err[WMR_ERR_LEN] = {0};
    ASSERT_EQ(0, wmr_config_load(WMR_CONFIG_DIR "/load20.ini", &load, err, sizeof err)) << err;
    wmr_config_defaults(&base);
    EXPECT_DOUBLE_EQ(20.0, load.robot.load_mass_kg);
    EXPECT_GT(load.robot.load_izz_kgm2, 0.0);
    EXPECT_NE(wmr_model_hash(&base.robot, &base.weights), wmr_model_hash(&load.robot, &load.weights));
    load.robot.load_mass_kg = 0.0;
    load.robot.load_izz_kgm2 = 0.0;
    EXPECT_EQ(0, std::memcmp(&load, &base, sizeof load));
}

TEST(Config, FormatParsesBackBitForBit)
{
    wmr_params p{}, q{};
    wmr_config_defaults(&p);
    p.robot.body_mass_kg = 0.1 + 120.2; // not representable in few digits
    p.control.scaling = WMR_SCALING_TIME_OPTIMAL;
    p.drive.mode = WMR_DRIVE_MODE_PROFILE_TORQUE;
    p.drive.motor_sign[1] = -1;
    char buf[8192];
    const int n = wmr_config_format(&p, buf, sizeof buf);
    ASSERT_GT(n, 0);
    char err[WMR_ERR_LEN] = {0};
    ASSERT_EQ(0, wmr_config_parse(buf, "fmt", &q, err, sizeof err)) << err;
    EXPECT_EQ(0, std::memcmp(&p, &q, sizeof p));
    EXPECT_EQ(-ENOSPC, wmr_config_format(&p, buf, 100));
}

TEST(Config, MissingFile)
{
    wmr_params p{};
    char err[WMR_ERR_LEN] = {0};
    EXPECT_EQ(-ENOENT, wmr_config_load("/nonexistent/robot.ini", &p, err, sizeof err));
    EXPECT_NE(std::string(err).find("/nonexistent/robot.ini"), std::string::npos) << err;
}

TEST(Config, UnknownKeyNamesFileLineAndKey)
{
    const Parsed p = parse("[robot]\ngear_ratio = 4\nwheel_radius = 0.18\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:3: unknown key 'wheel_radius' in section [robot]", p.err);
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, UnknownSection)
{
    const Parsed p = parse("[robto]\ngear_ratio = 4\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_NE(p.err.find("unknown section [robto]"), std::string::npos) << p.err;
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, OutOfRangeNamesValueAndRange)
{
    const Parsed p = parse("[loop]\nrate_hz = 5\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:2: [loop] rate_hz = 5 out of range [10, 20000] Hz", p.err);
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, NotANumber)
{
    for (const char *bad : {"nan", "inf", "1e999", "4x", "", "0x"}) {
        const Parsed p = parse(std::string("[robot]\ngear_ratio = ") + bad + "\n");
        EXPECT_EQ(-EINVAL, p.rc) << bad;
        EXPECT_NE(p.err.find("gear_ratio"), std::string::npos) << p.err;
        EXPECT_TRUE(untouched(p.params)) << bad;
    }
}

TEST(Config, IntegerKeysRejectFractions)
{
    const Parsed p = parse("[drive]\nnode_id_left = 2.5\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_NE(p.err.find("not an integer"), std::string::npos) << p.err;
}

TEST(Config, DuplicateKey)
{
    const Parsed p = parse("[robot]\ngear_ratio = 4\ngear_ratio = 5\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_NE(p.err.find("given twice"), std::string::npos) << p.err;
}

TEST(Config, EnumValues)
{
    EXPECT_EQ(WMR_SCALING_PAPER, parse("[control]\nscaling = paper\n").params.control.scaling);
    const Parsed bad = parse("[control]\nscaling = fast\n");
    EXPECT_EQ(-EINVAL, bad.rc);
    EXPECT_NE(bad.err.find("'fast'"), std::string::npos) << bad.err;
}

TEST(Config, CrossFieldRules)
{
    EXPECT_EQ(-EINVAL, parse("[drive]\nnode_id_left = 1\n").rc);
    EXPECT_EQ(-EINVAL, parse("[drive]\nmotor_sign_left = 0\n").rc);
    EXPECT_EQ(-EINVAL, parse("[drive]\nheartbeat_ms = 200\n").rc);
    EXPECT_EQ(-EINVAL, parse("[robot]\nload_izz_kgm2 = 1\n").rc);
    EXPECT_EQ(0, parse("[robot]\nload_mass_kg = 5\nload_izz_kgm2 = 1\n").rc);
}

TEST(Config, MasterHeartbeatKeys)
{
    const Parsed collide = parse("[drive]\nmaster_node_id = 2\n");
    EXPECT_EQ(-EINVAL, collide.rc);
    EXPECT_NE(collide.err.find("master_node_id = node_id_left = 2"), std::string::npos) << collide.err;
    const Parsed slow = parse("[drive]\nmaster_heartbeat_ms = 50\n");
    EXPECT_EQ(-EINVAL, slow.rc);
    EXPECT_NE(slow.err.find("master_heartbeat_timeout_ms = 50 must exceed master_heartbeat_ms = 50"), std::string::npos)
        << slow.err;
    EXPECT_EQ(-EINVAL, parse("[drive]\nabort_connection_left = 4\n").rc);
    EXPECT_EQ(-EINVAL, parse("[drive]\nwatchdog_objects_right = 2\n").rc);
    const Parsed ok = parse("[drive]\nmaster_node_id = 100\nmaster_heartbeat_timeout_ms = 2000\n"
                            "abort_connection_right = 1\nwatchdog_objects_left = 0\n");
    ASSERT_EQ(0, ok.rc) << ok.err;
    EXPECT_EQ(ok.params.drive.master_node_id, 100u);
    EXPECT_EQ(ok.params.drive.master_heartbeat_ms, 10u);
    EXPECT_EQ(ok.params.drive.master_heartbeat_timeout_ms, 2000u);
    EXPECT_EQ(ok.params.drive.abort_connection[0], 1);
    EXPECT_EQ(ok.params.drive.abort_connection[1], 3);
    EXPECT_EQ(ok.params.drive.watchdog_objects[0], 1u);
    EXPECT_EQ(ok.params.drive.watchdog_objects[1], 0u);
}

TEST(Config, MalformedLine)
{
    const Parsed p = parse("[robot]\ngear_ratio 4\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:2: malformed line (expected 'key = value' or '[section]')", p.err);
}
