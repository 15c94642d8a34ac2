/* Test helper: run a program through the shell and capture its output and
 * exit status, or start it in the background (its output to a file). */
#ifndef WMR_RUN_CMD_H
#define WMR_RUN_CMD_H

#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

struct WmrCmdResult {
    int status;      /* exit status; -1 if it did not exit normally */
    std::string out; /* stdout + stderr */
};

/* cmd runs under /bin/sh with stderr joined to stdout. */
inline WmrCmdResult wmr_run_cmd(const std::string &cmd)
{
    WmrCmdResult r{-1, ""};
    FILE *f = popen((cmd + " 2>&1").c_str(), "r");
    if (f == nullptr) {
        return r;
    }
    char buf[512];
    while (fgets(buf, sizeof buf, f) != nullptr) {
        r.out += buf;
    }
    const int st = pclose(f);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

/* Starts cmd (exec'd by /bin/sh, so the pid is the program's) with its
 * output in out_path; returns the pid, or -1. */
inline pid_t wmr_spawn_cmd(const std::string &cmd, const std::string &out_path)
{
    /* posix_spawn, not fork: it also works under qemu-user (the aarch64 tests) */
    std::string full = "exec " + cmd + " >" + out_path + " 2>&1";
    std::string sh = "/bin/sh", dash_c = "-c";
    char *argv[] = {&sh[0], &dash_c[0], &full[0], nullptr};
    pid_t pid = -1;
    if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, argv, environ) != 0) {
        return -1;
    }
    return pid;
}

/* Waits for pid; its exit status, or -1. */
inline int wmr_wait_cmd(pid_t pid)
{
    int st = 0;
    if (waitpid(pid, &st, 0) != pid) {
        return -1;
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

inline std::string wmr_read_text(const std::string &path)
{
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

#endif
