// Configuration files: defaults, the shipped files, and one test per kind of bad input.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/stat.h>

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

TEST(Config, RpdoDeadlineAndSyncWatchKeys)
{
    const Parsed def = parse("");
    ASSERT_EQ(0, def.rc) << def.err;
    EXPECT_EQ(def.params.drive.rpdo_timeout_ms, 45u);
    EXPECT_EQ(def.params.drive.rpdo_deadline[0], 1u);
    EXPECT_EQ(def.params.drive.sync_watch[1], 1u);
    const Parsed tight = parse("[drive]\nrpdo_timeout_ms = 40\n");
    EXPECT_EQ(-EINVAL, tight.rc);
    EXPECT_NE(tight.err.find("rpdo_timeout_ms = 40 must exceed [loop] max_cycle_gap_s = 0.04 s"), std::string::npos)
        << tight.err;
    const Parsed wide = parse("[drive]\nrpdo_timeout_ms = 200\n[loop]\nmax_cycle_gap_s = 0.2\n");
    EXPECT_EQ(-EINVAL, wide.rc) << "200 ms is not above a 200 ms gap";
    EXPECT_EQ(-EINVAL, parse("[drive]\nrpdo_deadline_left = 2\n").rc);
    EXPECT_EQ(-EINVAL, parse("[drive]\nrpdo_timeout_ms = 0\n").rc);
    const Parsed ok = parse("[drive]\nrpdo_timeout_ms = 2500\nrpdo_deadline_right = 0\nsync_watch_left = 0\n");
    ASSERT_EQ(0, ok.rc) << ok.err;
    EXPECT_EQ(ok.params.drive.rpdo_timeout_ms, 2500u);
    EXPECT_EQ(ok.params.drive.rpdo_deadline[0], 0u);
    EXPECT_EQ(ok.params.drive.rpdo_deadline[1], 1u);
    EXPECT_EQ(ok.params.drive.sync_watch[0], 1u);
    EXPECT_EQ(ok.params.drive.sync_watch[1], 0u);
}

TEST(Config, FloorCentreOfMassAndMotorLineKeys)
{
    const Parsed def = parse("");
    ASSERT_EQ(0, def.rc) << def.err;
    EXPECT_EQ(def.params.robot.com_height_m, 0.58);
    EXPECT_EQ(def.params.robot.friction_coeff, 0.8);
    EXPECT_EQ(def.params.robot.friction_margin, 0.1);
    EXPECT_EQ(def.params.robot.friction_feedback_share, 0.1);
    EXPECT_DOUBLE_EQ(wmr_plan_friction(&def.params.robot), 0.63);
    EXPECT_EQ(-EINVAL, parse("[floor]\nfeedback_share = 0.6\n").rc);
    EXPECT_EQ(def.params.robot.min_normal_force_n, 50.0);
    const Parsed ok = parse("[floor]\nfriction_coeff = 0.3\nfriction_margin = 0.05\n[robot]\ncom_height_m = 0.4\n"
                            "motor_stall_torque_nm = 5\nmotor_no_load_speed_rad_s = 60\n");
    ASSERT_EQ(0, ok.rc) << ok.err;
    EXPECT_EQ(ok.params.robot.friction_coeff, 0.3);
    EXPECT_EQ(ok.params.robot.com_height_m, 0.4);
    const Parsed margin = parse("[floor]\nfriction_coeff = 0.3\nfriction_margin = 0.3\n");
    EXPECT_EQ(-EINVAL, margin.rc);
    EXPECT_NE(margin.err.find("[floor] friction_margin = 0.3 must be below friction_coeff = 0.3"), std::string::npos)
        << margin.err;
    EXPECT_EQ(-EINVAL, parse("[floor]\nfriction_coeff = 0\n").rc);
    EXPECT_EQ(-EINVAL, parse("[robot]\nmotor_no_load_speed_rad_s = 0\n").rc);
    /* the model hash covers them: a plan made for one floor is refused on another */
    EXPECT_NE(wmr_model_hash(&def.params.robot, &def.params.weights),
              wmr_model_hash(&ok.params.robot, &ok.params.weights));
    wmr_params motor = def.params;
    motor.robot.motor_stall_torque_nm = 5.0;
    EXPECT_NE(wmr_model_hash(&def.params.robot, &def.params.weights), wmr_model_hash(&motor.robot, &motor.weights));
}

TEST(Config, MotorTorqueRangeIsTheLineClippedToTheCurrentLimit)
{
    wmr_robot r{};
    r.tau_max_nm = 3.55;
    r.tau_min_nm = -3.55;
    r.motor_stall_torque_nm = 5.0;
    r.motor_no_load_speed_rad_s = 60.0;
    double lo = 0.0, hi = 0.0;
    wmr_motor_torque_range(&r, 0.0, &lo, &hi);
    EXPECT_EQ(hi, 3.55);
    EXPECT_EQ(lo, -3.55);
    wmr_motor_torque_range(&r, 30.0, &lo, &hi); /* half the no-load speed */
    EXPECT_DOUBLE_EQ(hi, 2.5);
    EXPECT_EQ(lo, -3.55); /* braking: the line is at -7.5, the current limit binds */
    wmr_motor_torque_range(&r, -30.0, &lo, &hi);
    EXPECT_EQ(hi, 3.55);
    EXPECT_DOUBLE_EQ(lo, -2.5);
    wmr_motor_torque_range(&r, 60.0, &lo, &hi);
    EXPECT_DOUBLE_EQ(hi, 0.0);
}

TEST(Config, MalformedLine)
{
    const Parsed p = parse("[robot]\ngear_ratio 4\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:2: malformed line (expected 'key = value' or '[section]')", p.err);
}

// Long lines (docs: config/default.ini, header). inih reads a line into a
// buffer of ini_max_line bytes (200 in Debian's build) and reads the rest of a
// longer line as a new line. The loader refuses such a line before parsing.
namespace {

std::string comment_with_tail(size_t len, const std::string &tail)
{
    std::string line = ";";
    line += std::string(len - 1 - tail.size(), 'x');
    line += tail;
    return line;
}

} // namespace

TEST(Config, LongCommentLineIsRefusedNotSplit)
{
    // 214 bytes: inih would read the last 15, 'tau_max_nm = 25', as a key.
    const std::string line = comment_with_tail(214, "tau_max_nm = 25");
    ASSERT_EQ(214u, line.size());
    const Parsed p = parse("[robot]\ngear_ratio = 4\n" + line + "\nwheel_radius_m = 0.2\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:3: line is 214 bytes long; the longest line the INI parser reads whole is 197 bytes", p.err);
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, LongLineRefusedInAFileWithCrLf)
{
    const std::string line = comment_with_tail(198, "tau_max_nm = 25");
    const Parsed p = parse("[robot]\r\n" + line + "\r\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_NE(p.err.find("t.ini:2: line is 198 bytes long"), std::string::npos) << p.err;
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, LongestLineIsReadWholeAndLineNumbersStayTrue)
{
    // 197 bytes (the limit) and 196 (the limit minus one), LF and CRLF:
    // accepted, the key on a long line applied, and an error on the next line
    // reported at its own line number.
    for (size_t len : {196u, 197u}) {
        for (const char *eol : {"\n", "\r\n"}) {
            std::string key = "tau_max_nm = 25";
            key += std::string(len - key.size() - 2, ' ') + ";x";
            ASSERT_EQ(len, key.size());
            const Parsed ok = parse(std::string("[robot]") + eol + comment_with_tail(len, "z") + eol + key + eol);
            EXPECT_EQ(0, ok.rc) << len << ok.err;
            EXPECT_DOUBLE_EQ(25.0, ok.params.robot.tau_max_nm) << len;
            const Parsed bad =
                parse(std::string("[robot]") + eol + comment_with_tail(len, "z") + eol + "gear_ratio 4" + eol);
            EXPECT_EQ("t.ini:3: malformed line (expected 'key = value' or '[section]')", bad.err) << len;
        }
    }
}

TEST(Config, LongLineInAFileNamesTheFile)
{
    const std::string path = ::testing::TempDir() + "wmr_long_line.ini";
    FILE *f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(nullptr, f);
    const std::string text = "[robot]\n" + comment_with_tail(214, "tau_max_nm = 25") + "\n";
    ASSERT_EQ(text.size(), std::fwrite(text.data(), 1, text.size(), f));
    ASSERT_EQ(0, std::fclose(f));
    wmr_params p{};
    wmr_config_defaults(&p);
    char err[WMR_ERR_LEN] = {0};
    EXPECT_EQ(-EINVAL, wmr_config_load(path.c_str(), &p, err, sizeof err));
    EXPECT_NE(std::string(err).find(path + ":2: line is 214 bytes long"), std::string::npos) << err;
    EXPECT_DOUBLE_EQ(30.0, p.robot.tau_max_nm);
    std::remove(path.c_str());
}

// Messages that say what is wrong (wmr/config.h).
TEST(Config, DirectoryIsNotAConfiguration)
{
    const std::string dir = ::testing::TempDir();
    wmr_params p{};
    char err[WMR_ERR_LEN] = {0};
    EXPECT_EQ(-EISDIR, wmr_config_load(dir.c_str(), &p, err, sizeof err));
    EXPECT_EQ(dir + ": is a directory, not a configuration file", std::string(err));
}

TEST(Config, FifoAndDeviceAreRefusedWithoutBlocking)
{
    const std::string fifo = ::testing::TempDir() + "wmr_config_fifo.ini";
    std::remove(fifo.c_str());
    ASSERT_EQ(0, mkfifo(fifo.c_str(), 0600)) << std::strerror(errno);
    wmr_params p{};
    char err[WMR_ERR_LEN] = {0};
    // No writer: a blocking open would hang here (ctest's timeout would fail it).
    EXPECT_EQ(-EINVAL, wmr_config_load(fifo.c_str(), &p, err, sizeof err));
    EXPECT_EQ(fifo + ": not a regular file (a FIFO): not a configuration file", std::string(err));
    std::remove(fifo.c_str());
    EXPECT_EQ(-EINVAL, wmr_config_load("/dev/null", &p, err, sizeof err));
    EXPECT_EQ("/dev/null: not a regular file (a character device): not a configuration file", std::string(err));
}

TEST(Config, SectionHeaderWithoutBracket)
{
    const Parsed p = parse("; gains\n[control\nkp_1_s2 = 16\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:2: section header '[control' lacks its closing ']'", p.err);
    EXPECT_TRUE(untouched(p.params));
}

TEST(Config, KeyBeforeAnySection)
{
    const Parsed p = parse("kp_1_s2 = 16\n");
    EXPECT_EQ("t.ini:1: key 'kp_1_s2' before any [section]", p.err);
}

TEST(Config, MalformedLineBeforeABadKeyIsTheErrorReported)
{
    // inih goes on after a malformed line; the bad key on line 3 must not be
    // reported with line 2's number.
    const Parsed p = parse("[robot]\ngear_ratio 4\nwheel_radius = 0.18\n");
    EXPECT_EQ("t.ini:2: malformed line (expected 'key = value' or '[section]')", p.err);
}

TEST(Config, RateIsAWholeNumberOfHz)
{
    const Parsed p = parse("[loop]\n\nrate_hz = 1000.5\n");
    EXPECT_EQ(-EINVAL, p.rc);
    EXPECT_EQ("t.ini:3: [loop] rate_hz = '1000.5': not a whole number of Hz (the loop rate is set in whole Hz: "
              "config/default.ini)",
              p.err);
    EXPECT_TRUE(untouched(p.params));
    const Parsed ok = parse("[loop]\nrate_hz = 250.0\n");
    EXPECT_EQ(0, ok.rc) << ok.err;
    EXPECT_DOUBLE_EQ(250.0, ok.params.loop.rate_hz);
}

TEST(Config, ShippedAndTestConfigsPass)
{
    // config/*.ini and tests/**/*.ini, except the fuzz corpora and the bad
    // files of tests/config/data.
    std::vector<std::string> paths;
    for (const char *dir : {WMR_CONFIG_DIR, WMR_TESTS_DIR}) {
        for (const auto &e : std::filesystem::recursive_directory_iterator(dir)) {
            const std::string path = e.path().string();
            if (e.is_regular_file() && e.path().extension() == ".ini" && path.find("/corpus/") == std::string::npos &&
                path.find("/tests/config/data/") == std::string::npos) {
                paths.push_back(path);
            }
        }
    }
    EXPECT_GE(paths.size(), 4u);
    for (const std::string &path : paths) {
        wmr_params p{};
        char err[WMR_ERR_LEN] = {0};
        EXPECT_EQ(0, wmr_config_load(path.c_str(), &p, err, sizeof err)) << err;
    }
}

// What the master checks of the drives (docs/can.md, "The drive does what it was told").
TEST(Config, DriveCheckKeys)
{
    const Parsed def = parse("");
    ASSERT_EQ(0, def.rc) << def.err;
    EXPECT_EQ(def.params.drive.follow_timeout_cycles, 10u);
    for (const uint16_t code : def.params.drive.boot_emcy_allow) {
        EXPECT_EQ(code, 0u) << "no EMCY code is let through by default";
    }
    const Parsed ok =
        parse("[drive]\nfollow_timeout_cycles = 25\nboot_emcy_allow_1 = 0x3220\nboot_emcy_allow_3 = 0xFF01\n");
    ASSERT_EQ(0, ok.rc) << ok.err;
    EXPECT_EQ(ok.params.drive.follow_timeout_cycles, 25u);
    EXPECT_EQ(ok.params.drive.boot_emcy_allow[0], 0x3220u);
    EXPECT_EQ(ok.params.drive.boot_emcy_allow[1], 0u);
    EXPECT_EQ(ok.params.drive.boot_emcy_allow[2], 0xFF01u);
    const Parsed zero = parse("[drive]\nfollow_timeout_cycles = 0\n");
    EXPECT_EQ(-EINVAL, zero.rc);
    EXPECT_NE(zero.err.find("follow_timeout_cycles"), std::string::npos) << zero.err;
    EXPECT_EQ(-EINVAL, parse("[drive]\nfollow_timeout_cycles = 1001\n").rc);
    const Parsed big = parse("[drive]\nboot_emcy_allow_2 = 0x10000\n");
    EXPECT_EQ(-EINVAL, big.rc);
    EXPECT_NE(big.err.find("boot_emcy_allow_2"), std::string::npos) << big.err;
    EXPECT_EQ(-EINVAL, parse("[drive]\nboot_emcy_allow_1 = 0x32zz\n").rc);
}

// The drive description, per node (docs/can.md, "Drive description").
TEST(Config, DriveDescriptionKeys)
{
    const Parsed def = parse("");
    ASSERT_EQ(0, def.rc) << def.err;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        EXPECT_EQ(def.params.drive.drive_counts_per_rev[i], 0) << "0: the drive counts as the loop does";
        EXPECT_EQ(def.params.drive.pdo_mapping[i], WMR_PDO_MAPPING_DYNAMIC);
        for (const wmr_sdo_write &w : def.params.drive.sdo_write[i]) {
            EXPECT_EQ(w.size, 0u) << "no extra SDO write by default";
        }
    }
    const Parsed ok = parse("[drive]\nencoder_counts_per_rev_left = 4096\npdo_mapping_right = fixed\n"
                            "sdo_write_right_1 = 0x6072:00 2 3200\nsdo_write_right_8 = 0x2000:1A 4 -2\n"
                            "sdo_write_left_2 = 0x3000:01   1   0x7F\nsdo_write_left_3 = none\n");
    ASSERT_EQ(0, ok.rc) << ok.err;
    const wmr_drive &d = ok.params.drive;
    EXPECT_EQ(d.drive_counts_per_rev[0], 0);
    EXPECT_EQ(d.drive_counts_per_rev[1], 4096);
    EXPECT_EQ(d.pdo_mapping[0], WMR_PDO_MAPPING_FIXED);
    EXPECT_EQ(d.pdo_mapping[1], WMR_PDO_MAPPING_DYNAMIC);
    EXPECT_EQ(d.sdo_write[0][0].index, 0x6072u);
    EXPECT_EQ(d.sdo_write[0][0].subindex, 0u);
    EXPECT_EQ(d.sdo_write[0][0].size, 2u);
    EXPECT_EQ(d.sdo_write[0][0].value, 3200u);
    EXPECT_EQ(d.sdo_write[0][7].index, 0x2000u);
    EXPECT_EQ(d.sdo_write[0][7].subindex, 0x1Au);
    EXPECT_EQ(d.sdo_write[0][7].value, 0xFFFFFFFEu) << "-2 as INTEGER32";
    EXPECT_EQ(d.sdo_write[1][1].size, 1u);
    EXPECT_EQ(d.sdo_write[1][1].value, 0x7Fu);
    EXPECT_EQ(d.sdo_write[1][2].size, 0u);
    // wmr_config_format writes them back in a form the loader reads
    std::vector<char> buf(1 << 16);
    ASSERT_GT(wmr_config_format(&ok.params, buf.data(), buf.size()), 0);
    const std::string text(buf.data());
    EXPECT_NE(text.find("sdo_write_right_8 = 0x2000:1A 4 0xFFFFFFFE\n"), std::string::npos) << text;
    EXPECT_NE(text.find("sdo_write_left_1 = none\n"), std::string::npos);
    EXPECT_NE(text.find("pdo_mapping_right = fixed\n"), std::string::npos);
    const Parsed back = parse(text);
    ASSERT_EQ(0, back.rc) << back.err;
    EXPECT_EQ(0, std::memcmp(&back.params.drive, &ok.params.drive, sizeof ok.params.drive));
}

TEST(Config, DriveDescriptionErrorsNameLineKeyAndValue)
{
    const struct {
        const char *text;
        const char *err;
    } cases[] = {
        {"[drive]\nnode_id_left = 2\nsdo_write_left_1 = 0x6072:00 3 1\n",
         "t.ini:3: [drive] sdo_write_left_1 = '0x6072:00 3 1': size must be 1, 2 or 4 bytes"},
        {"[drive]\nsdo_write_right_2 = 0x6072:00 1 256\n",
         "t.ini:2: [drive] sdo_write_right_2 = '0x6072:00 1 256': value does not fit the size"},
        {"[drive]\nsdo_write_right_2 = 0x6072:00 1 -129\n",
         "t.ini:2: [drive] sdo_write_right_2 = '0x6072:00 1 -129': value does not fit the size"},
        {"[drive]\nsdo_write_right_1 = 0x1A00:01 4 0x60410010\n",
         "t.ini:2: [drive] sdo_write_right_1 = '0x1A00:01 4 0x60410010': PDO communication / mapping "
         "(0x1400..0x1BFF, set by the boot script)"},
        {"[drive]\nsdo_write_left_8 = 0x6060:00 1 4\n",
         "t.ini:2: [drive] sdo_write_left_8 = '0x6060:00 1 4': modes of operation (set by the boot script)"},
        {"[drive]\nsdo_write_left_8 = 6072:00 2\n",
         "t.ini:2: [drive] sdo_write_left_8 = '6072:00 2': not of the form INDEX:SUB SIZE VALUE (0x2000:01 2 "
         "1500; size 1, 2 or 4) or none"},
        {"[drive]\nsdo_write_left_8 = 0x16072:00 2 1\n",
         "t.ini:2: [drive] sdo_write_left_8 = '0x16072:00 2 1': not of the form INDEX:SUB SIZE VALUE (0x2000:01 2 "
         "1500; size 1, 2 or 4) or none"},
        {"[drive]\nsdo_write_left_8 = 0x6072:00 2 12x\n",
         "t.ini:2: [drive] sdo_write_left_8 = '0x6072:00 2 12x': not of the form INDEX:SUB SIZE VALUE (0x2000:01 2 "
         "1500; size 1, 2 or 4) or none"},
        {"[drive]\nsdo_write_left_9 = none\n", "t.ini:2: unknown key 'sdo_write_left_9' in section [drive]"},
        {"[drive]\npdo_mapping_left = static\n",
         "t.ini:2: [drive] pdo_mapping_left = 'static': not a valid value (dynamic|fixed)"},
        {"[drive]\nencoder_counts_per_rev_right = -4\n",
         "t.ini:2: [drive] encoder_counts_per_rev_right = -4 out of range [0, 1.67772e+07] counts, 0: "
         "encoder_counts_per_rev"},
        {"[drive]\nencoder_counts_per_rev_right = 2\n",
         "t.ini:2: [drive] encoder_counts_per_rev_right = 2: must be 0 (as encoder_counts_per_rev) or >= 4"},
        {"[drive]\nrated_torque_nm = 10\n",
         "t.ini:2: [drive] rated_torque_nm is not a key: the rated torque is each drive's 0x6076, read at boot "
         "(docs/can.md, \"Drive description\")"},
    };
    for (const auto &c : cases) {
        const Parsed p = parse(c.text);
        EXPECT_EQ(-EINVAL, p.rc) << c.text;
        EXPECT_EQ(c.err, p.err);
        EXPECT_TRUE(untouched(p.params)) << "nothing half-applied: " << c.text;
    }
}
