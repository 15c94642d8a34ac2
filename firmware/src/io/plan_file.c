/*
 * Plan files on a filesystem: load (mapped read-only, parsed by plan.c),
 * atomic write, and the generated C header. POSIX.
 */
#define _POSIX_C_SOURCE 200809L

#include "wmr/plan_file.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#define PATH_BYTES 4096u

static int fail_os(char *err, size_t err_len, int code, const char *path, const char *what)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, "%s: field 'path': value '%s': %s: %s", path, path, what, strerror(-code));
    }
    return code;
}

static int fail_msg(char *err, size_t err_len, int code, const char *path, const char *field, const char *value,
                    const char *what)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, "%s: field '%s': value %s: %s", path, field, value, what);
    }
    return code;
}

static int neg_errno(void)
{
    return errno > 0 ? -errno : -EIO;
}

/* Open path for reading and check that it is a regular file; *size_out is its size.
 * O_NONBLOCK: a FIFO is refused below instead of blocking the open until a writer comes. */
static int open_regular(const char *path, int *fd_out, size_t *size_out, char *err, size_t err_len)
{
    const int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        return fail_os(err, err_len, neg_errno(), path, "cannot open the plan file for reading");
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        const int rc = neg_errno();
        (void)close(fd);
        return fail_os(err, err_len, rc, path, "cannot stat the plan file");
    }
    if (S_ISDIR(st.st_mode)) {
        (void)close(fd);
        return fail_os(err, err_len, -EISDIR, path, "not a regular file");
    }
    if (!S_ISREG(st.st_mode)) {
        (void)close(fd);
        const char *kind = "a socket";
        if (S_ISFIFO(st.st_mode)) {
            kind = "a FIFO";
        } else if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) {
            kind = "a device";
        }
        if (err != NULL && err_len > 0u) {
            (void)snprintf(err, err_len, "%s: field 'path': value '%s': not a regular file (%s)", path, path, kind);
        }
        return -EINVAL;
    }
    if (st.st_size < 0 || (unsigned long long)st.st_size > (unsigned long long)SIZE_MAX) {
        (void)close(fd);
        return fail_os(err, err_len, -EFBIG, path, "file size not representable");
    }
    *fd_out = fd;
    *size_out = (size_t)st.st_size;
    return 0;
}

/* read() all of len bytes (fewer only at end of file); returns the count or -errno. */
static long read_full(int fd, uint8_t *buf, size_t len)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t r = read(fd, buf + done, len - done);
        if (r < 0) {
            if (errno == EINTR) {
                continue;
            }
            return neg_errno();
        }
        if (r == 0) {
            break;
        }
        done += (size_t)r;
    }
    return (long)done;
}

int wmr_plan_peek_file(const char *path, wmr_plan_header *out, char *err, size_t err_len)
{
    if (path == NULL || out == NULL) {
        return fail_msg(err, err_len, -EINVAL, "<plan>", "path", "NULL", "expected a path");
    }
    int fd = -1;
    size_t size = 0;
    int rc = open_regular(path, &fd, &size, err, err_len);
    if (rc != 0) {
        return rc;
    }
    uint8_t head[WMR_PLAN_HEADER_BYTES];
    const long got = read_full(fd, head, sizeof head);
    (void)close(fd);
    if (got < 0) {
        return fail_os(err, err_len, (int)got, path, "cannot read the plan file");
    }
    return wmr_plan_peek_header(head, (size_t)got, path, out, err, err_len);
}

int wmr_plan_load_file_crc(const char *path, const wmr_params *expect, wmr_plan_sample *storage, size_t capacity,
                           wmr_plan *out, uint32_t *crc_out, char *err, size_t err_len)
{
    if (path == NULL) {
        return fail_msg(err, err_len, -EINVAL, "<plan>", "path", "NULL", "expected a path");
    }
    int fd = -1;
    size_t size = 0;
    int rc = open_regular(path, &fd, &size, err, err_len);
    if (rc != 0) {
        return rc;
    }
    if (size == 0u) { /* mmap of 0 bytes fails; the parser reports the length */
        (void)close(fd);
        static const uint8_t none[1] = {0};
        return wmr_plan_parse(none, 0u, expect, path, storage, capacity, out, err, err_len);
    }
    void *map = mmap(NULL, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (map == MAP_FAILED) {
        rc = neg_errno();
        (void)close(fd);
        return fail_os(err, err_len, rc, path, "cannot map the plan file");
    }
    (void)close(fd); /* the mapping stays valid */
    rc = wmr_plan_parse((const uint8_t *)map, size, expect, path, storage, capacity, out, err, err_len);
    if (rc == 0 && crc_out != NULL) { /* the parser checked it against the bytes before it */
        const uint8_t *t = (const uint8_t *)map + size - 4u;
        *crc_out = (uint32_t)t[0] | ((uint32_t)t[1] << 8u) | ((uint32_t)t[2] << 16u) | ((uint32_t)t[3] << 24u);
    }
    (void)munmap(map, size);
    return rc;
}

int wmr_plan_load_file(const char *path, const wmr_params *expect, wmr_plan_sample *storage, size_t capacity,
                       wmr_plan *out, char *err, size_t err_len)
{
    return wmr_plan_load_file_crc(path, expect, storage, capacity, out, NULL, err, err_len);
}

/* ---- atomic writing ------------------------------------------------------------- */

typedef struct atomic_file {
    char path[PATH_BYTES];
    char tmp[PATH_BYTES];
    char dir[PATH_BYTES];
    int fd;
} atomic_file;

static int atomic_begin(atomic_file *f, const char *path, char *err, size_t err_len)
{
    const size_t n = strlen(path);
    if (n == 0u || n + 32u >= PATH_BYTES) {
        return fail_os(err, err_len, -ENAMETOOLONG, path, "path empty or too long");
    }
    memcpy(f->path, path, n + 1u);
    const char *slash = strrchr(path, '/');
    const char *base = (slash != NULL) ? slash + 1 : path;
    if (*base == '\0') {
        return fail_os(err, err_len, -EISDIR, path, "path names a directory");
    }
    if (slash == NULL) {
        memcpy(f->dir, ".", 2u);
    } else if (slash == path) {
        memcpy(f->dir, "/", 2u);
    } else {
        const size_t d = (size_t)(slash - path);
        memcpy(f->dir, path, d);
        f->dir[d] = '\0';
    }
    (void)snprintf(f->tmp, sizeof f->tmp, "%.*s.%s.tmp.%ld", (int)(base - path), path, base, (long)getpid());
    f->fd = open(f->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (f->fd < 0) {
        return fail_os(err, err_len, neg_errno(), path, "cannot create the temporary file");
    }
    return 0;
}

static void atomic_abort(atomic_file *f)
{
    if (f->fd >= 0) {
        (void)close(f->fd);
        f->fd = -1;
    }
    (void)unlink(f->tmp);
}

static int write_full(int fd, const void *data, size_t len)
{
    const uint8_t *p = (const uint8_t *)data;
    size_t done = 0;
    while (done < len) {
        const ssize_t w = write(fd, p + done, len - done);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return neg_errno();
        }
        done += (size_t)w;
    }
    return 0;
}

static int atomic_commit(atomic_file *f, char *err, size_t err_len)
{
    if (fsync(f->fd) != 0) {
        const int rc = neg_errno();
        atomic_abort(f);
        return fail_os(err, err_len, rc, f->path, "fsync of the temporary file failed");
    }
    const int fd = f->fd;
    f->fd = -1;
    if (close(fd) != 0) {
        const int rc = neg_errno();
        atomic_abort(f);
        return fail_os(err, err_len, rc, f->path, "close of the temporary file failed");
    }
    if (rename(f->tmp, f->path) != 0) {
        const int rc = neg_errno();
        atomic_abort(f);
        return fail_os(err, err_len, rc, f->path, "rename over the target failed");
    }
    const int dfd = open(f->dir, O_RDONLY | O_CLOEXEC);
    if (dfd < 0) {
        return fail_os(err, err_len, neg_errno(), f->path, "renamed, but cannot open the directory to fsync it");
    }
    if (fsync(dfd) != 0) {
        const int rc = neg_errno();
        (void)close(dfd);
        return fail_os(err, err_len, rc, f->path, "renamed, but fsync of the directory failed");
    }
    (void)close(dfd);
    return 0;
}

int wmr_write_file_atomic(const char *path, const void *data, size_t len, char *err, size_t err_len)
{
    if (path == NULL || (data == NULL && len > 0u)) {
        return fail_msg(err, err_len, -EINVAL, "<file>", "path", "NULL", "expected a path and data");
    }
    atomic_file f;
    int rc = atomic_begin(&f, path, err, err_len);
    if (rc != 0) {
        return rc;
    }
    rc = write_full(f.fd, data, len);
    if (rc != 0) {
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "write of the temporary file failed");
    }
    return atomic_commit(&f, err, err_len);
}

/* ---- generated C header --------------------------------------------------------- */

static int is_identifier(const char *s)
{
    if (s == NULL || !(isalpha((unsigned char)s[0]) || s[0] == '_')) {
        return 0;
    }
    for (const char *p = s; *p != '\0'; ++p) {
        if (!(isalnum((unsigned char)*p) || *p == '_')) {
            return 0;
        }
    }
    return (strlen(s) < 200u) ? 1 : 0;
}

/* Check symbol and bytes for a C header; 0 or -EINVAL with the message. */
static int c_header_check(const char *path, const char *symbol, const uint8_t *bytes, size_t len, wmr_plan_header *h,
                          char *err, size_t err_len)
{
    if (!is_identifier(symbol)) {
        return fail_msg(err, err_len, -EINVAL, path, "symbol", symbol != NULL ? symbol : "NULL",
                        "expected a C identifier ([A-Za-z_][A-Za-z0-9_]*, < 200 characters)");
    }
    char perr[320];
    const int rc = wmr_plan_peek_header(bytes, bytes != NULL ? len : 0u, "<bytes>", h, perr, sizeof perr);
    if (rc != 0) {
        return fail_msg(err, err_len, -EINVAL, path, "bytes", "(plan)", perr);
    }
    if (bytes == NULL || len < 4u) { /* (NULL already fails the peek: said for the analyser) */
        return fail_msg(err, err_len, -EINVAL, path, "bytes", "(plan)", "too short");
    }
    return 0;
}

/* The header text; symbol and bytes checked by c_header_check. 0 or -errno. */
static int c_header_print(FILE *out, const char *symbol, const uint8_t *bytes, size_t len, const wmr_plan_header *h)
{
    char upper[208];
    size_t i = 0;
    for (; symbol[i] != '\0'; ++i) {
        upper[i] = (char)toupper((unsigned char)symbol[i]);
    }
    upper[i] = '\0';
    const unsigned long crc = (unsigned long)bytes[len - 4u] | ((unsigned long)bytes[len - 3u] << 8u) |
                              ((unsigned long)bytes[len - 2u] << 16u) | ((unsigned long)bytes[len - 1u] << 24u);
    int bad = 0;
    bad |= fprintf(out,
                   "/* Generated by wmr_plan_write_c_header() (firmware/src/io/plan_file.c): a\n"
                   " * serialised plan, the same bytes as the plan file (docs/plan-format.md).\n"
                   " * sample_count %lu, model_hash 0x%016llx, crc32 0x%08lx, %zu bytes.\n"
                   " * Pass %s and %s_LEN to wmr_plan_parse(). Do not edit. */\n"
                   "#ifndef %s_PLAN_H\n#define %s_PLAN_H\n\n#include <stddef.h>\n"
                   "#include <stdint.h>\n\n#define %s_LEN ((size_t)%zuu)\n\n"
                   "static const uint8_t %s[%zuu] = {\n",
                   (unsigned long)h->sample_count, (unsigned long long)h->model_hash, crc, len, symbol, upper, upper,
                   upper, upper, len, symbol, len) < 0;
    for (size_t k = 0; k < len && !bad; ++k) {
        const char *sep = ((k % 12u) == 11u || k + 1u == len) ? ",\n" : ", ";
        bad |= fprintf(out, "%s0x%02x%s", (k % 12u) == 0u ? "    " : "", (unsigned)bytes[k], sep) < 0;
    }
    bad |= fprintf(out, "};\n\n#endif\n") < 0;
    if (fflush(out) != 0) {
        bad = 1;
    }
    return bad ? neg_errno() : 0;
}

int wmr_plan_print_c_header(FILE *out, const char *path, const char *symbol, const uint8_t *bytes, size_t len,
                            char *err, size_t err_len)
{
    if (out == NULL || path == NULL) {
        return fail_msg(err, err_len, -EINVAL, "<header>", "out", "NULL", "expected a stream");
    }
    wmr_plan_header h;
    int rc = c_header_check(path, symbol, bytes, len, &h, err, err_len);
    if (rc != 0) {
        return rc;
    }
    rc = c_header_print(out, symbol, bytes, len, &h);
    return (rc != 0) ? fail_os(err, err_len, rc, path, "write of the C header failed") : 0;
}

int wmr_plan_write_c_header(const char *path, const char *symbol, const uint8_t *bytes, size_t len, char *err,
                            size_t err_len)
{
    if (path == NULL) {
        return fail_msg(err, err_len, -EINVAL, "<header>", "path", "NULL", "expected a path");
    }
    wmr_plan_header h;
    int rc = c_header_check(path, symbol, bytes, len, &h, err, err_len);
    if (rc != 0) {
        return rc;
    }
    atomic_file f;
    rc = atomic_begin(&f, path, err, err_len);
    if (rc != 0) {
        return rc;
    }
    FILE *out = fdopen(f.fd, "w");
    if (out == NULL) {
        rc = neg_errno();
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "fdopen of the temporary file failed");
    }
    rc = c_header_print(out, symbol, bytes, len, &h);
    if (rc != 0) {
        f.fd = -1; /* owned by out */
        (void)fclose(out);
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "write of the temporary file failed");
    }
    /* fsync through the descriptor, then let fclose close it */
    if (fsync(f.fd) != 0) {
        rc = neg_errno();
        f.fd = -1;
        (void)fclose(out);
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "fsync of the temporary file failed");
    }
    f.fd = -1;
    if (fclose(out) != 0) {
        rc = neg_errno();
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "close of the temporary file failed");
    }
    /* already synced and closed: commit only renames and syncs the directory */
    f.fd = open(f.tmp, O_RDONLY | O_CLOEXEC);
    if (f.fd < 0) {
        rc = neg_errno();
        atomic_abort(&f);
        return fail_os(err, err_len, rc, path, "cannot reopen the temporary file");
    }
    return atomic_commit(&f, err, err_len);
}
