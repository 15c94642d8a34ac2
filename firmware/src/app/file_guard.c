/*
 * wmr-controller's file checks: file_guard.h is the contract.
 */
#define _GNU_SOURCE

#include "file_guard.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* realpath of path's parent directory + "/" + its last component; -1 if the
 * parent cannot be resolved. */
static int parent_canonical(const char *path, char *out, size_t out_len)
{
    char dir[PATH_MAX];
    const char *slash = strrchr(path, '/');
    const char *name = (slash != NULL) ? slash + 1 : path;
    if (slash == NULL) {
        snprintf(dir, sizeof dir, ".");
    } else if (slash == path) {
        snprintf(dir, sizeof dir, "/");
    } else {
        const size_t n = (size_t)(slash - path);
        if (n >= sizeof dir) {
            return -1;
        }
        memcpy(dir, path, n);
        dir[n] = '\0';
    }
    char real[PATH_MAX];
    if (realpath(dir, real) == NULL) {
        return -1;
    }
    const int n = snprintf(out, out_len, "%s/%s", real, name);
    return (n > 0 && (size_t)n < out_len) ? 0 : -1;
}

int wmr_same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    const int ha = stat(a, &sa) == 0, hb = stat(b, &sb) == 0;
    if (ha && hb) {
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    }
    if (ha || hb) {
        return 0; /* one exists, the other not: not the same file */
    }
    char ca[PATH_MAX + 256], cb[PATH_MAX + 256];
    return parent_canonical(a, ca, sizeof ca) == 0 && parent_canonical(b, cb, sizeof cb) == 0 && strcmp(ca, cb) == 0;
}

int wmr_lock_file(const char *path, int *fd_out, pid_t *holder_pid, char *err, size_t err_len)
{
    *fd_out = -1;
    *holder_pid = 0;
    const int fd = open(path, O_WRONLY | O_CREAT | O_CLOEXEC | O_NONBLOCK, 0644);
    if (fd < 0) {
        const int rc = errno > 0 ? -errno : -EIO;
        (void)snprintf(err, err_len, "%s: cannot open it to lock it: %s", path, strerror(-rc));
        return rc;
    }
    struct flock fl;
    memset(&fl, 0, sizeof fl);
    fl.l_type = F_WRLCK;
    fl.l_whence = SEEK_SET;
    if (fcntl(fd, F_SETLK, &fl) == 0) {
        *fd_out = fd;
        return 0;
    }
    const int e = errno;
    if (e != EACCES && e != EAGAIN) {
        (void)close(fd);
        (void)snprintf(err, err_len, "%s: cannot lock it: %s", path, strerror(e));
        return e > 0 ? -e : -EIO;
    }
    memset(&fl, 0, sizeof fl);
    fl.l_type = F_WRLCK;
    fl.l_whence = SEEK_SET;
    if (fcntl(fd, F_GETLK, &fl) == 0 && fl.l_type != F_UNLCK) {
        *holder_pid = fl.l_pid;
    }
    (void)close(fd);
    if (*holder_pid > 0) {
        (void)snprintf(err, err_len, "%s: locked by another process, pid %ld", path, (long)*holder_pid);
    } else {
        (void)snprintf(err, err_len, "%s: locked by another process (pid unknown)", path);
    }
    return -EWOULDBLOCK;
}

int wmr_can_lock_path(const char *iface, char *path, size_t path_len)
{
    if (iface == NULL || iface[0] == '\0' || strchr(iface, '/') != NULL) {
        return -EINVAL;
    }
    const char *dir = getenv("WMR_LOCK_DIR");
    if (dir == NULL || dir[0] == '\0') {
        dir = "/run/lock";
    }
    const int n = snprintf(path, path_len, "%s/wmr-can-%s.lock", dir, iface);
    if (n < 0 || (size_t)n >= path_len) {
        return -ENAMETOOLONG;
    }
    return n;
}
