// The command authentication alone (firmware/src/svc, wmr/auth.h): the
// canonical encoding's test vector, HMAC round trip, one flipped bit in
// each field or in the MAC, another key, the replay guard, the key file's
// refusals and keygen. docs/service.md.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include <fcntl.h>
#include <sys/stat.h>
#include <linux/capability.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "wmr/auth.h"
#include "wmr_test_seed.h"

namespace {

std::string hex(const uint8_t *p, size_t n)
{
    std::string s;
    char b[3];
    for (size_t i = 0; i < n; ++i) {
        std::snprintf(b, sizeof b, "%02x", p[i]);
        s += b;
    }
    return s;
}

wmr_auth_key key_counting()
{
    wmr_auth_key k;
    for (unsigned i = 0; i < WMR_AUTH_KEY_BYTES; ++i) {
        k.bytes[i] = static_cast<uint8_t>(i);
    }
    return k;
}

// The command of the test vectors: every field non-zero, doubles exact in binary.
struct VectorCommand {
    std::string path = "/plans/a.bin";
    wmr_auth_command cmd{};
    VectorCommand()
    {
        cmd.seq = 0x0102030405060708;
        cmd.kind = 2;
        cmd.pose[0] = 1.5;
        cmd.pose[1] = -2.25;
        cmd.pose[2] = 0.5;
        cmd.plan_path = path.c_str();
        cmd.plan_crc = 0xcbf43926;
    }
};

// A scratch directory, removed with its files.
struct TempDir {
    std::string path;
    TempDir()
    {
        char t[] = "/tmp/wmr-auth-test-XXXXXX";
        path = mkdtemp(t);
    }
    ~TempDir() { (void)std::system(("rm -rf '" + path + "'").c_str()); }
    std::string file(const char *name) const { return path + "/" + name; }
};

void write_file(const std::string &path, size_t bytes, mode_t mode)
{
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ASSERT_GE(fd, 0);
    std::string data(bytes, '\x5a');
    ASSERT_EQ(write(fd, data.data(), data.size()), static_cast<ssize_t>(data.size()));
    ASSERT_EQ(fchmod(fd, mode), 0);
    close(fd);
}

} // namespace

// A change of the encoding cannot go unnoticed: these bytes are docs/service.md's.
TEST(AuthEncoding, FixedTestVector)
{
    VectorCommand v;
    uint8_t buf[WMR_AUTH_ENCODED_MAX];
    const long n = wmr_auth_encode(&v.cmd, buf, sizeof buf);
    ASSERT_EQ(n, 64);
    EXPECT_EQ(hex(buf, static_cast<size_t>(n)), "574d52434d4431"           // "WMRCMD1"
                                                "0102030405060708"         // seq
                                                "02"                       // kind
                                                "3ff8000000000000"         // pose x 1.5
                                                "c002000000000000"         // pose y -2.25
                                                "3fe0000000000000"         // pose theta 0.5
                                                "0000000c"                 // strlen(plan_path)
                                                "2f706c616e732f612e62696e" // "/plans/a.bin"
                                                "00000000cbf43926");       // plan_crc
}

// The same MAC as Python's hmac.new(bytes(range(32)), encoding, hashlib.sha256).
TEST(AuthEncoding, FixedHmacVector)
{
    VectorCommand v;
    const wmr_auth_key k = key_counting();
    uint8_t mac[WMR_AUTH_MAC_BYTES];
    ASSERT_EQ(wmr_auth_sign(&k, &v.cmd, mac), 0);
    EXPECT_EQ(hex(mac, sizeof mac), "2e86d763d7d3b3ca9e808a6be4e397e4913260182fa116352c3cad9c36269450");
}

TEST(AuthEncoding, EmptyPathAndLimits)
{
    VectorCommand v;
    v.cmd.plan_path = "";
    uint8_t buf[WMR_AUTH_ENCODED_MAX];
    EXPECT_EQ(wmr_auth_encode(&v.cmd, buf, sizeof buf), 52);
    EXPECT_EQ(wmr_auth_encode(&v.cmd, buf, 51), -ENOSPC);
    std::string longest(WMR_AUTH_PLAN_PATH_MAX, 'p');
    v.cmd.plan_path = longest.c_str();
    EXPECT_EQ(wmr_auth_encode(&v.cmd, buf, sizeof buf), static_cast<long>(WMR_AUTH_ENCODED_MAX));
    std::string too_long(WMR_AUTH_PLAN_PATH_MAX + 1u, 'p');
    v.cmd.plan_path = too_long.c_str();
    EXPECT_EQ(wmr_auth_encode(&v.cmd, buf, sizeof buf), -EINVAL);
    const wmr_auth_key k = key_counting();
    uint8_t mac[WMR_AUTH_MAC_BYTES];
    EXPECT_EQ(wmr_auth_sign(&k, &v.cmd, mac), -EINVAL);
    v.cmd.plan_path = nullptr;
    EXPECT_EQ(wmr_auth_sign(&k, &v.cmd, mac), -EINVAL);
}

TEST(AuthMac, RoundTripAndAnotherKey)
{
    VectorCommand v;
    const wmr_auth_key k = key_counting();
    uint8_t mac[WMR_AUTH_MAC_BYTES];
    ASSERT_EQ(wmr_auth_sign(&k, &v.cmd, mac), 0);
    EXPECT_EQ(wmr_auth_verify(&k, &v.cmd, mac), 0);
    wmr_auth_key other = k;
    other.bytes[31] ^= 0x80u;
    EXPECT_EQ(wmr_auth_verify(&other, &v.cmd, mac), -EBADMSG);
}

// One flipped bit (at a seeded random place) in each field, in the path's
// length, and in each byte of the MAC: rejected.
TEST(AuthMac, OneFlippedBitInEachFieldOrTheMacIsRejected)
{
    std::mt19937_64 rng(wmr_test_seed(20031208u));
    auto bit = [&rng](unsigned bits) { return static_cast<unsigned>(rng() % bits); };
    VectorCommand v;
    const wmr_auth_key k = key_counting();
    uint8_t mac[WMR_AUTH_MAC_BYTES];
    ASSERT_EQ(wmr_auth_sign(&k, &v.cmd, mac), 0);
    auto rejected = [&](const wmr_auth_command &c) { return wmr_auth_verify(&k, &c, mac) == -EBADMSG; };

    wmr_auth_command c = v.cmd;
    c.seq ^= INT64_C(1) << bit(63);
    EXPECT_TRUE(rejected(c)) << "seq";
    c = v.cmd;
    c.kind = static_cast<int8_t>(c.kind ^ (1 << bit(7)));
    EXPECT_TRUE(rejected(c)) << "kind";
    for (int i = 0; i < 3; ++i) {
        c = v.cmd;
        uint64_t u;
        std::memcpy(&u, &c.pose[i], sizeof u);
        u ^= UINT64_C(1) << bit(64);
        std::memcpy(&c.pose[i], &u, sizeof u);
        EXPECT_TRUE(rejected(c)) << "pose[" << i << "]";
    }
    std::string path = v.path;
    path[bit(static_cast<unsigned>(path.size()))] ^= static_cast<char>(1 << bit(7));
    c = v.cmd;
    c.plan_path = path.c_str();
    EXPECT_TRUE(rejected(c)) << "plan_path " << path;
    std::string shorter = v.path.substr(0, v.path.size() - 1);
    c.plan_path = shorter.c_str();
    EXPECT_TRUE(rejected(c)) << "plan_path's length";
    c = v.cmd;
    c.plan_crc ^= INT64_C(1) << bit(63);
    EXPECT_TRUE(rejected(c)) << "plan_crc";
    for (unsigned i = 0; i < WMR_AUTH_MAC_BYTES; ++i) {
        uint8_t forged[WMR_AUTH_MAC_BYTES];
        std::memcpy(forged, mac, sizeof forged);
        forged[i] = static_cast<uint8_t>(forged[i] ^ (1u << bit(8)));
        EXPECT_EQ(wmr_auth_verify(&k, &v.cmd, forged), -EBADMSG) << "mac byte " << i;
    }
}

TEST(AuthReplay, OnlyNewerSeqsAndOnlyWhenAccepted)
{
    wmr_auth_seq_state s;
    wmr_auth_seq_init(&s, 0);
    EXPECT_EQ(wmr_auth_check_seq(&s, 0), -EALREADY);
    EXPECT_EQ(wmr_auth_check_seq(&s, -5), -EALREADY);
    EXPECT_EQ(wmr_auth_check_seq(&s, 100), 0);
    EXPECT_EQ(wmr_auth_check_seq(&s, 200), 0); // checked, not accepted: the state stays
    EXPECT_EQ(wmr_auth_check_seq(&s, 150), 0);
    wmr_auth_seq_accept(&s, 150);
    EXPECT_EQ(wmr_auth_check_seq(&s, 150), -EALREADY) << "replay";
    EXPECT_EQ(wmr_auth_check_seq(&s, 149), -EALREADY) << "older";
    EXPECT_EQ(wmr_auth_check_seq(&s, 151), 0);
    wmr_auth_seq_accept(&s, 120); // never backwards
    EXPECT_EQ(wmr_auth_check_seq(&s, 130), -EALREADY);
    wmr_auth_seq_init(&s, 1000); // a restarted service's floor
    EXPECT_EQ(wmr_auth_check_seq(&s, 1000), -EALREADY);
    EXPECT_EQ(wmr_auth_check_seq(&s, 1001), 0);
}

TEST(AuthKeyFile, GroupOrOtherAccessIsRefusedNamingThePathAndMode)
{
    TempDir d;
    const std::string p = d.file("k.key");
    write_file(p, 32, 0644);
    wmr_auth_key k = key_counting();
    char err[512] = "";
    EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), -EPERM);
    EXPECT_NE(std::strstr(err, p.c_str()), nullptr) << err;
    EXPECT_NE(std::strstr(err, "mode 0644"), nullptr) << err;
    EXPECT_EQ(k.bytes[1], 1u) << "key untouched on error";
    for (mode_t m : {0640u, 0604u, 0620u, 0602u, 0610u}) {
        ASSERT_EQ(chmod(p.c_str(), m), 0);
        EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), -EPERM) << std::oct << m << ": " << err;
    }
    ASSERT_EQ(chmod(p.c_str(), 0600), 0);
    EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), 0) << err;
    EXPECT_EQ(k.bytes[0], 0x5au);
    ASSERT_EQ(chmod(p.c_str(), 0400), 0);
    EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), 0) << err;
}

TEST(AuthKeyFile, WrongSizeIsRefused)
{
    TempDir d;
    for (size_t n : {0u, 31u, 33u, 64u}) {
        const std::string p = d.file(("k" + std::to_string(n)).c_str());
        write_file(p, n, 0600);
        wmr_auth_key k;
        char err[512] = "";
        EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), -EBADMSG) << n;
        EXPECT_NE(std::strstr(err, p.c_str()), nullptr) << err;
        EXPECT_NE(std::strstr(err, ("size " + std::to_string(n) + " bytes: expected 32").c_str()), nullptr) << err;
    }
}

TEST(AuthKeyFile, MissingDirectoryOrFifoIsRefused)
{
    TempDir d;
    wmr_auth_key k;
    char err[512] = "";
    const std::string missing = d.file("none.key");
    EXPECT_EQ(wmr_auth_key_load(missing.c_str(), &k, err, sizeof err), -ENOENT);
    EXPECT_NE(std::strstr(err, missing.c_str()), nullptr) << err;
    EXPECT_NE(std::strstr(err, "No such file"), nullptr) << err;
    ASSERT_EQ(chmod(d.path.c_str(), 0700), 0);
    EXPECT_EQ(wmr_auth_key_load(d.path.c_str(), &k, err, sizeof err), -EBADMSG);
    EXPECT_NE(std::strstr(err, "not a regular file"), nullptr) << err;
    const std::string fifo = d.file("fifo");
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_EQ(wmr_auth_key_load(fifo.c_str(), &k, err, sizeof err), -EBADMSG) << "refused, not blocking";
    EXPECT_NE(std::strstr(err, "not a regular file"), nullptr) << err;
}

// Without CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH in the effective set (as
// root they are dropped for the test, and raised again after) a file of mode
// 0000 cannot be opened. In-process, not in a forked child that drops to
// another user: fork() hangs under qemu-user 7.2, where the aarch64 build runs it.
struct DacOverrideDropped {
    __user_cap_header_struct head{_LINUX_CAPABILITY_VERSION_3, 0};
    __user_cap_data_struct saved[2]{};
    bool ok = false;
    DacOverrideDropped()
    {
        if (syscall(SYS_capget, &head, saved) != 0) {
            return;
        }
        __user_cap_data_struct dropped[2] = {saved[0], saved[1]};
        dropped[0].effective &= ~((1u << CAP_DAC_OVERRIDE) | (1u << CAP_DAC_READ_SEARCH));
        ok = syscall(SYS_capset, &head, dropped) == 0;
    }
    ~DacOverrideDropped()
    {
        if (ok) {
            (void)syscall(SYS_capset, &head, saved);
        }
    }
};

TEST(AuthKeyFile, UnreadableIsRefused)
{
    TempDir d;
    const std::string p = d.file("k.key");
    write_file(p, 32, 0000u);
    DacOverrideDropped drop;
    if (!drop.ok) {
        GTEST_SKIP() << "cannot drop CAP_DAC_OVERRIDE (capset): " << std::strerror(errno);
    }
    wmr_auth_key k;
    char err[512] = "";
    EXPECT_EQ(wmr_auth_key_load(p.c_str(), &k, err, sizeof err), -EACCES) << err;
    std::printf("message: %s\n", err);
    EXPECT_NE(std::strstr(err, p.c_str()), nullptr) << err;
    EXPECT_NE(std::strstr(err, "cannot open: Permission denied"), nullptr) << err;
}

TEST(AuthKeyFile, KeygenWritesAKeyOfMode0600AndNeverOverwrites)
{
    TempDir d;
    const std::string p = d.file("new.key");
    char err[512] = "";
    ASSERT_EQ(wmr_auth_key_generate(p.c_str(), err, sizeof err), 0) << err;
    struct stat st;
    ASSERT_EQ(stat(p.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777u, 0600u);
    EXPECT_EQ(st.st_size, 32);
    wmr_auth_key k1;
    ASSERT_EQ(wmr_auth_key_load(p.c_str(), &k1, err, sizeof err), 0) << err;
    EXPECT_EQ(wmr_auth_key_generate(p.c_str(), err, sizeof err), -EEXIST);
    EXPECT_NE(std::strstr(err, p.c_str()), nullptr) << err;
    EXPECT_NE(std::strstr(err, "never overwritten"), nullptr) << err;
    wmr_auth_key k2;
    ASSERT_EQ(wmr_auth_key_load(p.c_str(), &k2, err, sizeof err), 0) << err;
    EXPECT_EQ(std::memcmp(k1.bytes, k2.bytes, sizeof k1.bytes), 0) << "the first key stays";
    // a dangling symbolic link is not followed to create its target
    const std::string target = d.file("target.key");
    const std::string link = d.file("link.key");
    ASSERT_EQ(symlink(target.c_str(), link.c_str()), 0);
    EXPECT_EQ(wmr_auth_key_generate(link.c_str(), err, sizeof err), -EEXIST) << err;
    EXPECT_NE(access(target.c_str(), F_OK), 0);
    const std::string second = d.file("second.key");
    ASSERT_EQ(wmr_auth_key_generate(second.c_str(), err, sizeof err), 0) << err;
    wmr_auth_key k3;
    ASSERT_EQ(wmr_auth_key_load(second.c_str(), &k3, err, sizeof err), 0) << err;
    EXPECT_NE(std::memcmp(k1.bytes, k3.bytes, sizeof k1.bytes), 0) << "two keys differ";
    wmr_auth_key_wipe(&k3);
    for (uint8_t b : k3.bytes) {
        EXPECT_EQ(b, 0u);
    }
}
