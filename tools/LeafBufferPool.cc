// The programs' array new and delete: a grid leaf's buffer (OpenVDB's `new float[512]`, the
// one array of exactly that size a run allocates by the hundred thousand) comes from a
// BlockPool of huge pages; every other array from the heap, as the standard library's would.
// Linked into vdb_hatch and vdb_hatch_view only: the library leaves its users' allocator
// alone. Left out under the sanitizers, whose own operator new checks every allocation.
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/BlockPool.h>

#include <cstdlib>
#include <new>

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define VDBHATCH_NO_LEAF_POOL 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define VDBHATCH_NO_LEAF_POOL 1
#endif

#if !defined(VDBHATCH_NO_LEAF_POOL) && defined(__linux__)
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>

namespace {

constexpr std::size_t kLeafBufferBytes = 512 * sizeof(float);  // FloatTree's LeafBuffer

/// As much address space as the machine has memory (no grid's leaves need more; past it they
/// come from the heap), or half of what an address-space limit leaves, so as not to take it.
std::size_t leafPoolCapacity() {
    const long pages = sysconf(_SC_PHYS_PAGES), pageBytes = sysconf(_SC_PAGESIZE);
    std::size_t bytes =
        pages > 0 && pageBytes > 0 ? std::size_t(pages) * std::size_t(pageBytes) : 0;
    rlimit limit{};
    if (getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
        bytes = std::min<std::size_t>(bytes, limit.rlim_cur / 2);
    return bytes;
}

vdbhatch::BlockPool& leafPool() {
    // Never destroyed: blocks are given back until the process's last moment.
    static vdbhatch::BlockPool* const pool =
        new vdbhatch::BlockPool(kLeafBufferBytes, leafPoolCapacity());
    return *pool;
}

thread_local vdbhatch::BlockPool::Cache tCache;

// The pool's free pages go back to the system with the heap's (releaseFreedMemory, which
// heldBytes calls), once they are many: a drawing lets go of most of a scan's leaves at once
// (docs/DRAWING.md), while the contours copy and free a region's few thousand leaves at a
// time, which the next region takes again; giving those back would fault them in anew.
constexpr std::size_t kReleaseAtLeast = std::size_t(256) << 20;

void releaseLeafPool() { leafPool().release(kReleaseAtLeast); }

[[maybe_unused]] const bool gReleaseRegistered =
    (vdbhatch::alsoReleaseFreedMemory(releaseLeafPool), true);

void* heapArray(std::size_t bytes) {
    for (;;) {
        if (void* p = std::malloc(bytes == 0 ? 1 : bytes)) return p;
        const std::new_handler handler = std::get_new_handler();
        if (!handler) throw std::bad_alloc();
        handler();
    }
}

}  // namespace

void* operator new[](std::size_t bytes) {
    if (bytes == kLeafBufferBytes) {
        if (void* p = leafPool().allocate(tCache)) return p;
    }
    return heapArray(bytes);
}

void* operator new[](std::size_t bytes, const std::nothrow_t&) noexcept {
    try {
        return operator new[](bytes);
    } catch (...) {
        return nullptr;
    }
}

void operator delete[](void* p) noexcept {
    if (!p) return;
    vdbhatch::BlockPool& pool = leafPool();
    if (pool.owns(p)) {
        pool.deallocate(tCache, p);
    } else {
        std::free(p);
    }
}

void operator delete[](void* p, std::size_t) noexcept { operator delete[](p); }

void operator delete[](void* p, const std::nothrow_t&) noexcept { operator delete[](p); }

#endif
