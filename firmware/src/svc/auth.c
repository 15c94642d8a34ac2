/*
 * Command authentication (wmr/auth.h): canonical encoding, HMAC-SHA256 with
 * OpenSSL, the key file, the replay guard. docs/service.md.
 */
#define _GNU_SOURCE /* getrandom() in <sys/random.h> (glibc) */

#include "wmr/auth.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

/* ---- canonical encoding ---------------------------------------------------------- */

/* WMR_AUTH_TAG's bytes, without its NUL. */
static const uint8_t TAG[WMR_AUTH_TAG_BYTES] = {'W', 'M', 'R', 'C', 'M', 'D', '1'};

static uint8_t *put_be(uint8_t *p, uint64_t v, unsigned bytes)
{
    for (unsigned i = 0; i < bytes; ++i) {
        p[i] = (uint8_t)(v >> (8u * (bytes - 1u - i)));
    }
    return p + bytes;
}

static uint64_t double_bits(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

long wmr_auth_encode(const wmr_auth_command *cmd, uint8_t *buf, size_t buf_len)
{
    if (cmd == NULL || buf == NULL || cmd->plan_path == NULL) {
        return -EINVAL;
    }
    const size_t n = strnlen(cmd->plan_path, WMR_AUTH_PLAN_PATH_MAX + 1u);
    if (n > WMR_AUTH_PLAN_PATH_MAX) {
        return -EINVAL;
    }
    if (buf_len < WMR_AUTH_FIXED_BYTES + n) {
        return -ENOSPC;
    }
    memcpy(buf, TAG, sizeof TAG);
    uint8_t *p = put_be(buf + WMR_AUTH_TAG_BYTES, (uint64_t)cmd->seq, 8u);
    p = put_be(p, (uint64_t)(uint8_t)cmd->kind, 1u);
    for (unsigned i = 0; i < 3u; ++i) {
        p = put_be(p, double_bits(cmd->pose[i]), 8u);
    }
    p = put_be(p, (uint64_t)n, 4u);
    memcpy(p, cmd->plan_path, n);
    p = put_be(p + n, (uint64_t)cmd->plan_crc, 8u);
    return (long)(p - buf);
}

/* ---- HMAC ------------------------------------------------------------------------ */

int wmr_auth_sign(const wmr_auth_key *key, const wmr_auth_command *cmd, uint8_t mac[WMR_AUTH_MAC_BYTES])
{
    if (key == NULL || mac == NULL) {
        return -EINVAL;
    }
    uint8_t buf[WMR_AUTH_ENCODED_MAX];
    const long n = wmr_auth_encode(cmd, buf, sizeof buf);
    if (n < 0) {
        return (int)n;
    }
    unsigned int mac_len = 0;
    const unsigned char *md = HMAC(EVP_sha256(), key->bytes, (int)WMR_AUTH_KEY_BYTES, buf, (size_t)n, mac, &mac_len);
    OPENSSL_cleanse(buf, (size_t)n);
    return (md == NULL || mac_len != WMR_AUTH_MAC_BYTES) ? -EIO : 0;
}

int wmr_auth_verify(const wmr_auth_key *key, const wmr_auth_command *cmd, const uint8_t mac[WMR_AUTH_MAC_BYTES])
{
    if (mac == NULL) {
        return -EINVAL;
    }
    uint8_t expected[WMR_AUTH_MAC_BYTES];
    const int rc = wmr_auth_sign(key, cmd, expected);
    if (rc != 0) {
        return rc;
    }
    const int differ = CRYPTO_memcmp(expected, mac, WMR_AUTH_MAC_BYTES);
    OPENSSL_cleanse(expected, sizeof expected);
    return differ != 0 ? -EBADMSG : 0;
}

/* ---- the key file ---------------------------------------------------------------- */

static int fail(char *err, size_t err_len, int code, const char *path, const char *what)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, "key file '%s': %s", path, what);
    }
    return code;
}

static int fail_errno(char *err, size_t err_len, const char *path, const char *what)
{
    const int code = errno > 0 ? -errno : -EIO;
    char msg[160];
    (void)snprintf(msg, sizeof msg, "%s: %s", what, strerror(-code));
    return fail(err, err_len, code, path, msg);
}

/* The checks of an opened key file: regular, mode, size. */
static int check_key_stat(int fd, const char *path, char *err, size_t err_len)
{
    struct stat st;
    if (fstat(fd, &st) != 0) {
        return fail_errno(err, err_len, path, "cannot stat");
    }
    char msg[160];
    if (!S_ISREG(st.st_mode)) {
        return fail(err, err_len, -EBADMSG, path, "not a regular file");
    }
    if ((st.st_mode & 077u) != 0u) {
        (void)snprintf(msg, sizeof msg, "mode %04o: readable or writable by group or others (expected 0600: chmod 600)",
                       (unsigned)(st.st_mode & 07777u));
        return fail(err, err_len, -EPERM, path, msg);
    }
    if (st.st_size != (off_t)WMR_AUTH_KEY_BYTES) {
        (void)snprintf(msg, sizeof msg, "size %lld bytes: expected %u (the raw key)", (long long)st.st_size,
                       WMR_AUTH_KEY_BYTES);
        return fail(err, err_len, -EBADMSG, path, msg);
    }
    return 0;
}

/* read() exactly len bytes: 0, -errno, or -EBADMSG if the file ends early. */
static int read_exact(int fd, uint8_t *buf, size_t len)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t r = read(fd, buf + done, len - done);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r < 0) {
            return errno > 0 ? -errno : -EIO;
        }
        if (r == 0) {
            return -EBADMSG;
        }
        done += (size_t)r;
    }
    return 0;
}

int wmr_auth_key_load(const char *path, wmr_auth_key *key, char *err, size_t err_len)
{
    if (path == NULL || key == NULL) {
        return fail(err, err_len, -EINVAL, path != NULL ? path : "(null)", "no path or no key given");
    }
    /* O_NONBLOCK: a FIFO is refused by the check instead of blocking the open */
    const int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        return fail_errno(err, err_len, path, "cannot open");
    }
    int rc = check_key_stat(fd, path, err, err_len);
    uint8_t bytes[WMR_AUTH_KEY_BYTES];
    if (rc == 0) {
        rc = read_exact(fd, bytes, sizeof bytes);
        if (rc != 0) {
            errno = (rc == -EBADMSG) ? EIO : -rc;
            rc = fail_errno(err, err_len, path, rc == -EBADMSG ? "short read" : "cannot read");
        }
    }
    (void)close(fd);
    if (rc == 0) {
        memcpy(key->bytes, bytes, sizeof bytes);
    }
    OPENSSL_cleanse(bytes, sizeof bytes);
    return rc;
}

static int random_bytes(uint8_t *buf, size_t len)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t r = getrandom(buf + done, len - done, 0);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r < 0) {
            return errno > 0 ? -errno : -EIO;
        }
        done += (size_t)r;
    }
    return 0;
}

static int write_key(int fd, const uint8_t *buf, size_t len)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t w = write(fd, buf + done, len - done);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w < 0) {
            return -1;
        }
        done += (size_t)w;
    }
    return fsync(fd);
}

int wmr_auth_key_generate(const char *path, char *err, size_t err_len)
{
    if (path == NULL) {
        return fail(err, err_len, -EINVAL, "(null)", "no path given");
    }
    uint8_t bytes[WMR_AUTH_KEY_BYTES];
    int rc = random_bytes(bytes, sizeof bytes);
    if (rc != 0) {
        errno = -rc;
        return fail_errno(err, err_len, path, "getrandom failed");
    }
    const int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0) {
        OPENSSL_cleanse(bytes, sizeof bytes);
        return fail_errno(err, err_len, path,
                          errno == EEXIST ? "cannot create (it exists: never overwritten)" : "cannot create");
    }
    rc = 0;
    if (write_key(fd, bytes, sizeof bytes) != 0) {
        rc = fail_errno(err, err_len, path, "cannot write");
        (void)unlink(path);
    }
    OPENSSL_cleanse(bytes, sizeof bytes);
    if (close(fd) != 0 && rc == 0) {
        rc = fail_errno(err, err_len, path, "cannot close");
        (void)unlink(path);
    }
    return rc;
}

void wmr_auth_key_wipe(wmr_auth_key *key)
{
    if (key != NULL) {
        OPENSSL_cleanse(key->bytes, sizeof key->bytes);
    }
}

/* ---- replay guard ---------------------------------------------------------------- */

void wmr_auth_seq_init(wmr_auth_seq_state *state, int64_t floor)
{
    state->last_seq = floor;
}

int wmr_auth_check_seq(const wmr_auth_seq_state *state, int64_t seq)
{
    return seq > state->last_seq ? 0 : -EALREADY;
}

void wmr_auth_seq_accept(wmr_auth_seq_state *state, int64_t seq)
{
    if (seq > state->last_seq) {
        state->last_seq = seq;
    }
}
