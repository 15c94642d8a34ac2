/*
 * File checks of wmr-controller's start-up (docs/deploy.md, "One controller
 * per log and per CAN interface"; docs/control.md, "Options"):
 *  - whether two paths name the same file (an output over an input);
 *  - an exclusive lock on a file, held until the process closes it or ends,
 *    whose conflict names the process that holds it.
 */
#ifndef WMR_APP_FILE_GUARD_H
#define WMR_APP_FILE_GUARD_H

#include <stddef.h>
#include <sys/types.h>

#ifdef __cplusplus
extern "C" {
#endif

/* 1 when a and b name the same file: both exist and have the same st_dev and
 * st_ino (links and other spellings included), or a does not exist yet and
 * its parent directory (realpath) and name are those of b. 0 otherwise. */
int wmr_same_file(const char *a, const char *b);

/* Take an exclusive POSIX record lock (fcntl F_SETLK, F_WRLCK, whole file)
 * on path, creating it (mode 0644) if it does not exist; never truncates or
 * writes it. On success *fd_out is the open descriptor that holds the lock
 * (keep it open: closing any descriptor of the file in this process releases
 * the lock) and 0 is returned. -EWOULDBLOCK: another process holds a lock;
 * *holder_pid is its pid from F_GETLK (0 if unknown, e.g. another pid
 * namespace). Other negative errno: the file cannot be opened or locked.
 * err names the path and, on a conflict, the pid. */
int wmr_lock_file(const char *path, int *fd_out, pid_t *holder_pid, char *err, size_t err_len);

/* The lock file of CAN interface iface: $WMR_LOCK_DIR/wmr-can-IFACE.lock,
 * WMR_LOCK_DIR defaulting to /run/lock. Returns the length, or -ENAMETOOLONG
 * / -EINVAL (iface empty or containing '/'). */
int wmr_can_lock_path(const char *iface, char *path, size_t path_len);

#ifdef __cplusplus
}
#endif

#endif
