#include <vdbhatch/util/Allocator.h>

#include <atomic>
#include <cstdlib>  // defines __GLIBC__ where it is glibc
#include <mutex>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vdbhatch {

void keepFreedMemory() {
#if defined(__GLIBC__)
    // Grow the heap 256 MiB beyond each request, so that freed heap pages stay mapped for
    // the next stage (untouched pad is only address space). Setting it fixes glibc's mmap
    // threshold, which would otherwise grow; pinning it at glibc's largest, 32 MiB, keeps
    // buffers up to that size on the reused heap too.
    mallopt(M_TOP_PAD, 256 << 20);
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
#endif
}

namespace {
std::atomic<bool> gSkipFreeing{false};
std::atomic<void (*)()> gAlsoRelease{nullptr};
}  // namespace

void releaseFreedMemory() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
    if (void (*const release)() = gAlsoRelease.load()) release();
}

void alsoReleaseFreedMemory(void (*release)()) { gAlsoRelease = release; }

void skipFreeingAtExit() { gSkipFreeing = true; }

void keepUntilExit(std::shared_ptr<const void> object) {
    if (!object) return;
    // Never destroyed, so nothing in it is freed at exit.
    static auto* const held = new std::vector<std::shared_ptr<const void>>;
    static std::mutex guard;
    const std::lock_guard<std::mutex> lock(guard);
    held->push_back(std::move(object));
}

void leaveToExit(std::shared_ptr<const void> object) {
    if (gSkipFreeing) keepUntilExit(std::move(object));
}

}  // namespace vdbhatch
