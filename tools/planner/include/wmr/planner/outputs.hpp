/*
 * The output files of one wmr-plan run, written all or none (docs/planner.md,
 * "Outputs"): every output first gets a temporary file beside it
 * (".NAME.tmp.PID", the name wmr_write_file_atomic uses), so a path that
 * cannot be written fails before any planning work; then every temporary
 * file is written, and only when all are written and fsync'ed are they
 * renamed into place. On any failure, and on SIGINT, SIGTERM or SIGHUP (with
 * install_signal_cleanup), the temporary files are removed and existing
 * outputs stay byte-identical. POSIX; one OutputSet per process at a time.
 *
 * Return contract: 0 on success, a negative errno-style code with one
 * message in *err naming the option, the file and the reason.
 */
#ifndef WMR_PLANNER_OUTPUTS_HPP
#define WMR_PLANNER_OUTPUTS_HPP

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

namespace wmr {
namespace planner {

/* Removes the registered temporary files on SIGINT, SIGTERM and SIGHUP (with
 * unlink only, async-signal-safe), then re-raises the signal with its
 * default action, so the exit status says which signal ended the program. */
void install_signal_cleanup();

class OutputSet {
public:
    /* At most this many outputs (the signal handler's table is static). */
    static constexpr std::size_t kMaxOutputs = 8u;

    OutputSet() = default;
    OutputSet(const OutputSet &) = delete;
    OutputSet &operator=(const OutputSet &) = delete;
    /* Removes the temporary files of an uncommitted set. */
    ~OutputSet();

    /* Create the temporary file of path (option names it in messages) and
     * register it for removal on a signal. Returns the output's index (>= 0)
     * or -errno (-ENOSPC past kMaxOutputs, -ENAMETOOLONG). */
    int add(const char *option, const std::string &path, std::string *err);
    /* Write all of len bytes to output index. 0 or -errno. */
    int write(int index, const void *data, std::size_t len, std::string *err);
    /* A stdio stream on output index's temporary file for formatted writing
     * (the caller fflush'es it; close_stream closes it). nullptr on error. */
    std::FILE *stream(int index, std::string *err);
    /* fclose the stream of output index: 0 or -errno. */
    int close_stream(int index, std::string *err);
    /* fsync and close every temporary file, then rename each over its
     * output with SIGINT/SIGTERM/SIGHUP blocked (a signal then ends the
     * program after the last rename, not between two), fsync the
     * directories. 0 or -errno: on an error before the first rename nothing
     * has changed. */
    int commit(std::string *err);
    /* Close and remove every temporary file (also done by the destructor). */
    void abort();

private:
    struct Output {
        std::string option;
        std::string path;
        std::string tmp;
        std::string dir;
        int fd = -1;
        std::FILE *stream = nullptr;
    };
    int fail(int code, const Output &o, const char *what, std::string *err) const;
    std::vector<Output> outputs_;
    bool committed_ = false;
};

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_OUTPUTS_HPP */
