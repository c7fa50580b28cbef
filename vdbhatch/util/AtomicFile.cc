#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/AtomicFile.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <random>

namespace vdbhatch {

namespace {

// A fixed table, so the signal handler reads it without locks or allocation.
constexpr int kMaxTemporaries = 64;
std::array<std::atomic<const char*>, kMaxTemporaries> gTemporaries{};

void registerTemporary(const char* name) {
    for (auto& slot : gTemporaries) {
        const char* expected = nullptr;
        if (slot.compare_exchange_strong(expected, name)) return;
    }
}

void unregisterTemporary(const char* name) {
    for (auto& slot : gTemporaries) {
        const char* expected = name;
        if (slot.compare_exchange_strong(expected, nullptr)) return;
    }
}

extern "C" void removeTemporariesAndExit(int sig) {
    for (auto& slot : gTemporaries) {
        if (const char* name = slot.load()) ::unlink(name);
    }
    ::_exit(128 + sig);
}

std::string makeTemporaryName(const std::string& path, const std::string& mustDiffer) {
    if (path.empty()) throw outputError("output path is empty");
    if (!mustDiffer.empty() && sameFile(path, mustDiffer)) {
        throw usageError(path + ": output would overwrite the input; choose another name");
    }
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
    const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    struct stat st {};
    if (::stat(dir.empty() ? "/" : dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
        throw outputError(path + ": directory '" + dir + "' does not exist");
    }
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
        throw outputError(path + ": is a directory");
    }
    // The rename would put a regular file in the place of a device, FIFO or socket (as root,
    // -o /dev/null would replace /dev/null).
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
        throw outputError(path + ": is not a regular file (a device, FIFO or socket); name a file");
    }
    // The process id and a random part: a name nobody can plant a link at in advance.
    std::random_device random;
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "%ld.%08x", long(::getpid()), unsigned(random()));
    return (slash == std::string::npos ? std::string() : dir + "/") + "." + base + ".tmp" + suffix;
}

/// Creates @a temp, failing if anything exists there (O_EXCL: a link planted there is not
/// followed); false with errno set when it cannot. @a created gets the new file's identity.
bool createExclusive(const std::string& temp, struct stat& created) {
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) return false;
    const bool ok = ::fstat(fd, &created) == 0;
    ::close(fd);
    return ok;
}

/// Whether @a temp is still the regular file createExclusive made (not a link or another
/// file put in its place before the stream opened it by name).
bool stillCreated(const std::string& temp, const struct stat& created) {
    struct stat now {};
    return ::lstat(temp.c_str(), &now) == 0 && S_ISREG(now.st_mode) &&
           now.st_dev == created.st_dev && now.st_ino == created.st_ino;
}

void renameOnto(const std::string& temp, const std::string& path) {
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        ::unlink(temp.c_str());
        throw outputError(path + ": cannot write (" + why + ")");
    }
}

}  // namespace

void checkOutputPath(const std::string& path, const std::string& input) {
    makeTemporaryName(path, input);
}

bool sameFile(const std::string& a, const std::string& b) {
    struct stat sa {
    }, sb{};
    if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void checkDistinctOutputs(const std::string& a, const std::string& b, const std::string& names) {
    if (a == b || sameFile(a, b)) throw usageError(names + " name the same file '" + b + "'");
}

void installInterruptCleanup() {
    // Every signal whose default action ends the process, except those a debugger or
    // profiler owns; one that was ignored when the program started (nohup's SIGHUP, a shell's
    // trap '' XFSZ) stays ignored.
    for (const int sig : {SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGUSR1, SIGUSR2, SIGALRM, SIGPIPE,
                          SIGXCPU, SIGXFSZ, SIGVTALRM}) {
        struct sigaction old {};
        if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        struct sigaction act {};
        act.sa_handler = removeTemporariesAndExit;
        sigemptyset(&act.sa_mask);
        ::sigaction(sig, &act, nullptr);
    }
}

AtomicFile::AtomicFile(const std::string& path, const std::string& mustDiffer)
    : mPath(path), mTemp(makeTemporaryName(path, mustDiffer)) {
    registerTemporary(mTemp.c_str());
    struct stat created {};
    if (!createExclusive(mTemp, created)) {
        const std::string why = std::strerror(errno);
        unregisterTemporary(mTemp.c_str());
        throw outputError(path + ": cannot write (" + why + ")");
    }
    mStream.open(mTemp, std::ios::binary | std::ios::trunc);
    if (!mStream || !stillCreated(mTemp, created)) {
        const std::string why = mStream ? "its temporary file was replaced" : std::strerror(errno);
        mStream.close();
        if (stillCreated(mTemp, created)) ::unlink(mTemp.c_str());
        unregisterTemporary(mTemp.c_str());
        throw outputError(path + ": cannot write (" + why + ")");
    }
}

AtomicFile::~AtomicFile() {
    if (!mCommitted) {
        mStream.close();
        ::unlink(mTemp.c_str());
    }
    unregisterTemporary(mTemp.c_str());
}

void AtomicFile::finish() {
    if (mFinished) return;
    mStream.flush();
    const bool ok = static_cast<bool>(mStream);
    mStream.close();
    if (!ok || mStream.fail()) {
        ::unlink(mTemp.c_str());
        mCommitted = true;  // nothing left to remove
        throw outputError(mPath + ": write failed (disk full?)");
    }
    mFinished = true;
}

void AtomicFile::commit() {
    finish();
    mCommitted = true;
    renameOnto(mTemp, mPath);
}

TemporaryPath::TemporaryPath(const std::string& path, const std::string& mustDiffer)
    : mPath(path), mTemp(makeTemporaryName(path, mustDiffer)) {
    // Registered before the file exists, so an interrupt can never leave it behind; then a
    // probe that the directory is writable now, not after the work is done.
    registerTemporary(mTemp.c_str());
    struct stat created {};
    if (!createExclusive(mTemp, created)) {
        const std::string why = std::strerror(errno);
        unregisterTemporary(mTemp.c_str());
        throw outputError(path + ": cannot write (" + why + ")");
    }
}

TemporaryPath::~TemporaryPath() {
    if (!mCommitted) ::unlink(mTemp.c_str());
    unregisterTemporary(mTemp.c_str());
}

void TemporaryPath::commit() {
    mCommitted = true;
    renameOnto(mTemp, mPath);
}

}  // namespace vdbhatch
