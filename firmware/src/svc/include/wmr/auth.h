/*
 * Authentication of the service mode's commands (firmware/src/svc/auth.c,
 * docs/service.md): HMAC-SHA256 (OpenSSL) with a 32-byte key from a file,
 * over a canonical byte encoding of the command, and a replay guard on seq.
 *
 * The encoding does not depend on LCM's: it is the tag "WMRCMD1" (7 bytes,
 * no NUL), then seq (int64), kind (int8), pose[0..2] (IEEE-754 binary64 bit
 * patterns), the length of plan_path (uint32) and its bytes (no NUL),
 * plan_crc (int64), every number big-endian: 52 + strlen(plan_path) bytes.
 * Python: b"WMRCMD1" + struct.pack(">qb3dI", ...) + path + struct.pack(">q", crc).
 *
 * No global state; nothing here allocates (OpenSSL's one-shot HMAC() may
 * allocate its context internally). Return contract: 0 (or a count) on
 * success, a negative errno-style code on error; messages name the path and
 * the reason.
 */
#ifndef WMR_AUTH_H
#define WMR_AUTH_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_AUTH_KEY_BYTES     32u
#define WMR_AUTH_MAC_BYTES     32u       /* SHA-256 */
#define WMR_AUTH_TAG           "WMRCMD1" /* 7 bytes, no NUL encoded */
#define WMR_AUTH_TAG_BYTES     7u
#define WMR_AUTH_PLAN_PATH_MAX 4095u /* bytes of plan_path without its NUL (PATH_MAX - 1) */
#define WMR_AUTH_FIXED_BYTES   (WMR_AUTH_TAG_BYTES + 8u + 1u + 24u + 4u + 8u) /* 52: all but the path */
#define WMR_AUTH_ENCODED_MAX   (WMR_AUTH_FIXED_BYTES + WMR_AUTH_PLAN_PATH_MAX)

/* The default key file of wmr-cmd and the service (docs/service.md). */
#define WMR_AUTH_DEFAULT_KEY_PATH "/etc/wmr/command.key"

/* A key: 32 raw bytes, exactly the file's content. Wipe it after use. */
typedef struct wmr_auth_key {
    uint8_t bytes[WMR_AUTH_KEY_BYTES];
} wmr_auth_key;

/* The signed fields of a command (wmr.command_t without mac). plan_path is
 * a NUL-terminated string of at most WMR_AUTH_PLAN_PATH_MAX bytes, borrowed. */
typedef struct wmr_auth_command {
    int64_t seq;
    int8_t kind;
    double pose[3]; /* x_m, y_m, theta_rad in F */
    const char *plan_path;
    int64_t plan_crc;
} wmr_auth_command;

/* The replay guard: the seq of the last command the caller accepted. */
typedef struct wmr_auth_seq_state {
    int64_t last_seq;
} wmr_auth_seq_state;

/* Write the canonical encoding of cmd into buf (buf_len >= 52 +
 * strlen(plan_path); WMR_AUTH_ENCODED_MAX always suffices). Returns the byte
 * count, -EINVAL (NULL, plan_path longer than WMR_AUTH_PLAN_PATH_MAX) or
 * -ENOSPC. O(length). */
long wmr_auth_encode(const wmr_auth_command *cmd, uint8_t *buf, size_t buf_len);

/* mac = HMAC-SHA256(key, encoding of cmd). Returns 0, -EINVAL (as
 * wmr_auth_encode) or -EIO (OpenSSL failed). The encoding is on the stack. */
int wmr_auth_sign(const wmr_auth_key *key, const wmr_auth_command *cmd, uint8_t mac[WMR_AUTH_MAC_BYTES]);

/* 0 if mac is HMAC-SHA256(key, encoding of cmd), compared in constant time
 * (CRYPTO_memcmp); -EBADMSG if not; -EINVAL / -EIO as wmr_auth_sign. */
int wmr_auth_verify(const wmr_auth_key *key, const wmr_auth_command *cmd, const uint8_t mac[WMR_AUTH_MAC_BYTES]);

/* Load the key file at path: refused unless it is a regular file (symbolic
 * links followed), not accessible to group or others (st_mode & 077 == 0),
 * exactly WMR_AUTH_KEY_BYTES long and readable. Returns 0, or -EINVAL (NULL),
 * -ENOENT / -EACCES / ... (cannot open or read), -EPERM (mode), -EBADMSG
 * (size, not a regular file), with one message in err naming the path and
 * the reason. *key untouched on error. */
int wmr_auth_key_load(const char *path, wmr_auth_key *key, char *err, size_t err_len);

/* Create the key file at path with 32 bytes from getrandom(): O_EXCL, mode
 * 0600 (never overwrites an existing file: -EEXIST), written and fsync'ed;
 * a partly written file is removed. Returns 0 or -errno with a message. */
int wmr_auth_key_generate(const char *path, char *err, size_t err_len);

/* Overwrite the key in memory (OPENSSL_cleanse: not optimised away). */
void wmr_auth_key_wipe(wmr_auth_key *key);

/* Start the guard: commands need seq > floor (0 for wmr-cmd's
 * CLOCK_REALTIME seqs; a service restarting should start from the last seq
 * it accepted before, or from its start time, or old commands replay). */
void wmr_auth_seq_init(wmr_auth_seq_state *state, int64_t floor);

/* 0 if seq > the last accepted one, -EALREADY if not (a replay or an older
 * command). Does not change the state: see wmr_auth_seq_accept. */
int wmr_auth_check_seq(const wmr_auth_seq_state *state, int64_t seq);

/* Record seq as accepted: call it only for a command that passed
 * wmr_auth_verify and wmr_auth_check_seq and that the caller accepts. A seq
 * not above the last one changes nothing (the guard never moves back). */
void wmr_auth_seq_accept(wmr_auth_seq_state *state, int64_t seq);

#ifdef __cplusplus
}
#endif

#endif /* WMR_AUTH_H */
