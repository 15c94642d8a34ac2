/* The output files of wmr-plan, all or none (wmr/planner/outputs.hpp, docs/planner.md). */
#include "wmr/planner/outputs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstring>

namespace wmr {
namespace planner {
namespace {

/* The temporary files the signal handler removes: fixed storage, written
 * before the count that publishes it, so the handler reads only whole paths. */
constexpr std::size_t kPathBytes = PATH_MAX;
char g_tmp_paths[OutputSet::kMaxOutputs][kPathBytes];
volatile sig_atomic_t g_tmp_count = 0;

const int kCleanupSignals[] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void remove_temporaries_and_reraise(int sig)
{
    const sig_atomic_t n = g_tmp_count;
    for (sig_atomic_t i = 0; i < n; ++i) {
        (void)::unlink(g_tmp_paths[i]);
    }
    struct sigaction dfl;
    std::memset(&dfl, 0, sizeof dfl);
    dfl.sa_handler = SIG_DFL;
    (void)sigemptyset(&dfl.sa_mask);
    (void)::sigaction(sig, &dfl, nullptr);
    (void)::raise(sig); /* pending until the handler returns, then the default action */
}

void block_cleanup_signals(int how)
{
    sigset_t set;
    (void)sigemptyset(&set);
    for (int s : kCleanupSignals) {
        (void)sigaddset(&set, s);
    }
    (void)::sigprocmask(how, &set, nullptr);
}

int neg_errno()
{
    return (errno > 0) ? -errno : -EIO;
}

int write_full(int fd, const void *data, std::size_t len)
{
    const auto *p = static_cast<const unsigned char *>(data);
    std::size_t done = 0;
    while (done < len) {
        const ssize_t w = ::write(fd, p + done, len - done);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return neg_errno();
        }
        done += static_cast<std::size_t>(w);
    }
    return 0;
}

} // namespace

void install_signal_cleanup()
{
    for (int s : kCleanupSignals) {
        struct sigaction old;
        if (::sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) {
            continue; /* ignored by whoever started us (nohup): keep it so */
        }
        struct sigaction sa;
        std::memset(&sa, 0, sizeof sa);
        sa.sa_handler = remove_temporaries_and_reraise;
        (void)sigemptyset(&sa.sa_mask);
        for (int t : kCleanupSignals) { /* one handler at a time */
            (void)sigaddset(&sa.sa_mask, t);
        }
        (void)::sigaction(s, &sa, nullptr);
    }
}

OutputSet::~OutputSet()
{
    abort();
}

int OutputSet::fail(int code, const Output &o, const char *what, std::string *err) const
{
    if (err != nullptr) {
        *err = o.option + " '" + o.path + "': " + what + ": " + std::strerror(-code);
    }
    return code;
}

int OutputSet::add(const char *option, const std::string &path, std::string *err)
{
    Output o;
    o.option = option;
    o.path = path;
    const std::size_t slash = path.rfind('/');
    const std::string base = (slash == std::string::npos) ? path : path.substr(slash + 1u);
    o.dir = (slash == std::string::npos) ? "." : (slash == 0u) ? "/" : path.substr(0, slash);
    o.tmp = path.substr(0, path.size() - base.size()) + "." + base + ".tmp." + std::to_string(::getpid());
    if (base.empty()) {
        return fail(-EISDIR, o, "names a directory", err);
    }
    if (outputs_.size() >= kMaxOutputs || static_cast<std::size_t>(g_tmp_count) != outputs_.size()) {
        return fail(-ENOSPC, o, "too many outputs (or a second OutputSet)", err);
    }
    if (o.tmp.size() >= kPathBytes) {
        return fail(-ENAMETOOLONG, o, "path too long", err);
    }
    /* registered before it exists: a signal from here on removes it */
    std::memcpy(g_tmp_paths[outputs_.size()], o.tmp.c_str(), o.tmp.size() + 1u);
    std::atomic_signal_fence(std::memory_order_release); /* the path before the count, for the handler */
    g_tmp_count = static_cast<sig_atomic_t>(outputs_.size() + 1u);
    o.fd = ::open(o.tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (o.fd < 0) {
        const int rc = neg_errno();
        g_tmp_count = static_cast<sig_atomic_t>(outputs_.size());
        return fail(rc, o, "cannot create the temporary file beside it", err);
    }
    outputs_.push_back(o);
    return static_cast<int>(outputs_.size() - 1u);
}

int OutputSet::write(int index, const void *data, std::size_t len, std::string *err)
{
    Output &o = outputs_.at(static_cast<std::size_t>(index));
    const int rc = write_full(o.fd, data, len);
    return (rc != 0) ? fail(rc, o, "write of the temporary file failed", err) : 0;
}

std::FILE *OutputSet::stream(int index, std::string *err)
{
    Output &o = outputs_.at(static_cast<std::size_t>(index));
    if (o.stream == nullptr) {
        const int fd = ::dup(o.fd);
        o.stream = (fd >= 0) ? ::fdopen(fd, "w") : nullptr;
        if (o.stream == nullptr) {
            const int rc = neg_errno();
            if (fd >= 0) {
                (void)::close(fd);
            }
            (void)fail(rc, o, "cannot open a stream on the temporary file", err);
        }
    }
    return o.stream;
}

int OutputSet::close_stream(int index, std::string *err)
{
    Output &o = outputs_.at(static_cast<std::size_t>(index));
    if (o.stream == nullptr) {
        return 0;
    }
    std::FILE *f = o.stream;
    o.stream = nullptr;
    return (std::fclose(f) != 0) ? fail(neg_errno(), o, "write of the temporary file failed", err) : 0;
}

int OutputSet::commit(std::string *err)
{
    for (std::size_t i = 0; i < outputs_.size(); ++i) {
        Output &o = outputs_[i];
        int rc = close_stream(static_cast<int>(i), err);
        if (rc != 0) {
            return rc;
        }
        if (::fsync(o.fd) != 0) {
            return fail(neg_errno(), o, "fsync of the temporary file failed", err);
        }
        const int fd = o.fd;
        o.fd = -1;
        if (::close(fd) != 0) {
            return fail(neg_errno(), o, "close of the temporary file failed", err);
        }
    }
    /* every output is complete on disk: rename them all, no signal in between */
    block_cleanup_signals(SIG_BLOCK);
    int rc = 0;
    std::size_t renamed = 0;
    for (; renamed < outputs_.size() && rc == 0; ++renamed) {
        const Output &o = outputs_[renamed];
        if (::rename(o.tmp.c_str(), o.path.c_str()) != 0) {
            rc = fail(neg_errno(), o, "rename over the target failed", err);
            break;
        }
    }
    if (rc == 0) {
        committed_ = true;
        g_tmp_count = 0;
    }
    block_cleanup_signals(SIG_UNBLOCK);
    if (rc != 0) {
        return rc; /* the destructor removes the temporaries not renamed */
    }
    for (const Output &o : outputs_) {
        const int dfd = ::open(o.dir.c_str(), O_RDONLY | O_CLOEXEC);
        if (dfd < 0 || ::fsync(dfd) != 0) {
            rc = fail(neg_errno(), o, "renamed, but fsync of its directory failed", err);
        }
        if (dfd >= 0) {
            (void)::close(dfd);
        }
        if (rc != 0) {
            return rc;
        }
    }
    return 0;
}

void OutputSet::abort()
{
    for (std::size_t i = 0; i < outputs_.size(); ++i) {
        Output &o = outputs_[i];
        if (o.stream != nullptr) {
            (void)std::fclose(o.stream);
            o.stream = nullptr;
        }
        if (o.fd >= 0) {
            (void)::close(o.fd);
            o.fd = -1;
        }
        if (!committed_) {
            (void)::unlink(o.tmp.c_str());
        }
    }
    outputs_.clear();
    g_tmp_count = 0;
}

} // namespace planner
} // namespace wmr
