#include <vdbhatch/util/LargeArray.h>

#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace vdbhatch {

namespace {

/// Below this the heap serves better: its pages are often mapped already.
constexpr std::size_t kMapFrom = std::size_t(4) << 20;
constexpr std::size_t kHugePage = std::size_t(2) << 20;

}  // namespace

void* allocateLarge(std::size_t bytes, LargeArrayDeleter& deleter) {
    deleter = LargeArrayDeleter();
#if defined(__linux__)
    if (bytes >= kMapFrom) {
        // One huge page more than asked, so that the array can start on a huge page boundary.
        const std::size_t length = bytes + kHugePage;
        void* base =
            mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (base == MAP_FAILED) throw std::bad_alloc();
        const auto start = (reinterpret_cast<std::uintptr_t>(base) + kHugePage - 1) &
                           ~std::uintptr_t(kHugePage - 1);
        // Advice only: without transparent huge pages the memory is ordinary pages.
        madvise(reinterpret_cast<void*>(start), bytes, MADV_HUGEPAGE);
        deleter.mapping = base;
        deleter.mappedBytes = length;
        return reinterpret_cast<void*>(start);
    }
#endif
    void* p = std::malloc(bytes == 0 ? 1 : bytes);
    if (!p) throw std::bad_alloc();
    return p;
}

void LargeArrayDeleter::operator()(void* p) const {
    if (!p) return;
#if defined(__linux__)
    if (mapping) {
        munmap(mapping, mappedBytes);
        return;
    }
#endif
    std::free(p);
}

}  // namespace vdbhatch
