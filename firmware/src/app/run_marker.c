/*
 * The unclean-exit marker: run_marker.h is the contract, docs/control.md
 * ("Restart safety") the operator's description.
 */
#define _GNU_SOURCE
#include "run_marker.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

int wmr_run_marker_path(const char *dir, char *path, size_t path_len)
{
    size_t dir_len = 0u;
    if (dir == NULL) {
        dir = getenv("STATE_DIRECTORY");
        if (dir != NULL && dir[0] != '\0') {
            dir_len = strcspn(dir, ":"); /* systemd lists several directories ':'-separated */
        } else {
            dir = "/var/lib/wmr";
        }
    }
    if (dir_len == 0u) {
        dir_len = strlen(dir);
    }
    const int n = snprintf(path, path_len, "%.*s/%s", (int)dir_len, dir, WMR_RUN_MARKER_NAME);
    return (n < 0 || (size_t)n >= path_len) ? -ENAMETOOLONG : 0;
}

int wmr_run_marker_read(const char *path, char *text, size_t text_len)
{
    text[0] = '\0';
    const int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        return -errno;
    }
    size_t n = 0u;
    while (n + 1u < text_len) {
        const ssize_t r = read(fd, text + n, text_len - 1u - n);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            break;
        }
        n += (size_t)r;
    }
    text[n] = '\0';
    (void)close(fd);
    return 0;
}

/* fsync of the directory holding path: the entry created or removed survives
 * a power loss. 0 or a negative errno. */
static int sync_dir(const char *path)
{
    char dir[WMR_RUN_MARKER_PATH_MAX];
    (void)snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash == NULL) {
        (void)snprintf(dir, sizeof dir, ".");
    } else if (slash == dir) {
        slash[1] = '\0';
    } else {
        *slash = '\0';
    }
    const int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) {
        return -errno;
    }
    const int rc = (fsync(fd) == 0) ? 0 : -errno;
    (void)close(fd);
    return rc;
}

static int write_all(int fd, const char *s, size_t n)
{
    while (n > 0u) {
        const ssize_t w = write(fd, s, n);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w < 0) {
            return -errno;
        }
        s += w;
        n -= (size_t)w;
    }
    return 0;
}

int wmr_run_marker_create(const char *path, const char *plan, const char *hal, char *err, size_t err_len)
{
    const int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        const int e = errno;
        (void)snprintf(err, err_len, "%s: cannot create the unclean-exit marker: %s", path, strerror(e));
        return -e;
    }
    char text[WMR_RUN_MARKER_TEXT_MAX];
    char when[64] = "unknown";
    const time_t now = time(NULL);
    struct tm tm;
    if (gmtime_r(&now, &tm) != NULL) {
        (void)strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
    }
    const int n =
        snprintf(text, sizeof text, "pid %ld\nstart_time %s\nplan %s\nhal %s\n", (long)getpid(), when, plan, hal);
    const size_t len = (n < 0) ? 0u : ((size_t)n < sizeof text ? (size_t)n : sizeof text - 1u);
    int rc = write_all(fd, text, len);
    if (rc == 0 && fsync(fd) != 0) {
        rc = -errno;
    }
    if (close(fd) != 0 && rc == 0) {
        rc = -errno;
    }
    if (rc == 0) {
        rc = sync_dir(path);
    }
    if (rc != 0) {
        (void)snprintf(err, err_len, "%s: cannot write the unclean-exit marker: %s", path, strerror(-rc));
        (void)unlink(path);
    }
    return rc;
}

int wmr_run_marker_remove(const char *path, char *err, size_t err_len)
{
    if (unlink(path) != 0) {
        const int e = errno;
        (void)snprintf(err, err_len, "%s: cannot remove the unclean-exit marker: %s", path, strerror(e));
        return -e;
    }
    const int rc = sync_dir(path);
    if (rc != 0) {
        (void)snprintf(err, err_len, "%s: removed, but the directory's fsync failed: %s", path, strerror(-rc));
    }
    return rc;
}
