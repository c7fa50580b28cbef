#include <vdbhatch/util/LargeArray.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace vdbhatch {

namespace {

/// Below this the heap serves better: its pages are often mapped already.
constexpr std::size_t kMapFrom = std::size_t(4) << 20;

}  // namespace

void* mapOnHugePageBoundary(std::size_t bytes, bool writable, void*& mapping,
                            std::size_t& mappedBytes) {
#if defined(__linux__)
    // One huge page more than asked, so that the start can move up to a huge page boundary.
    // Inaccessible memory is address space only, counted against no commit limit.
    const std::size_t length = bytes + kHugePageBytes;
    const int flags = MAP_PRIVATE | MAP_ANONYMOUS | (writable ? 0 : MAP_NORESERVE);
    void* base = mmap(nullptr, length, writable ? PROT_READ | PROT_WRITE : PROT_NONE, flags, -1, 0);
    if (base == MAP_FAILED) return nullptr;
    mapping = base;
    mappedBytes = length;
    return reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(base) + kHugePageBytes - 1) &
                                   ~std::uintptr_t(kHugePageBytes - 1));
#else
    (void)bytes;
    (void)writable;
    (void)mapping;
    (void)mappedBytes;
    return nullptr;
#endif
}

void* allocateLarge(std::size_t bytes, LargeArrayDeleter& deleter) {
    deleter = LargeArrayDeleter();
#if defined(__linux__)
    if (bytes >= kMapFrom) {
        void* start = mapOnHugePageBoundary(bytes, true, deleter.mapping, deleter.mappedBytes);
        if (!start) throw std::bad_alloc();
        // Advice only: without transparent huge pages the memory is ordinary pages.
        madvise(start, bytes, MADV_HUGEPAGE);
        return start;
    }
#endif
    void* p = std::malloc(bytes == 0 ? 1 : bytes);
    if (!p) throw std::bad_alloc();
    return p;
}

void adviseHugePages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    const auto begin = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t first = (begin + kHugePageBytes - 1) & ~std::uintptr_t(kHugePageBytes - 1);
    const std::uintptr_t last = (begin + bytes) & ~std::uintptr_t(kHugePageBytes - 1);
    if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

void LargeArrayDeleter::operator()(const void* p) const {
    if (!p) return;
#if defined(__linux__)
    if (mapping) {
        munmap(mapping, mappedBytes);
        return;
    }
#endif
    std::free(const_cast<void*>(p));
}

LargeArray<const unsigned char> mapDescriptorReadOnly(int fd, std::size_t offset,
                                                      std::size_t bytes) {
#if defined(__linux__)
    if (bytes == 0) return {};
    const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    const std::size_t start = offset / page * page;  // mmap's offset must be page-aligned
    const std::size_t length = offset - start + bytes;
    void* base = mmap(nullptr, length, PROT_READ, MAP_PRIVATE, fd, static_cast<off_t>(start));
    if (base == MAP_FAILED) return {};
    LargeArrayDeleter deleter;
    deleter.mapping = base;
    deleter.mappedBytes = length;
    deleter.fileMapping = true;
    return LargeArray<const unsigned char>(
        static_cast<const unsigned char*>(base) + (offset - start), deleter);
#else
    (void)fd;
    (void)offset;
    (void)bytes;
    return {};
#endif
}

LargeArray<const unsigned char> mapFileReadOnly(const std::string& path, std::size_t offset,
                                                std::size_t bytes) {
#if defined(__linux__)
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return {};
    auto array = mapDescriptorReadOnly(fd, offset, bytes);
    ::close(fd);  // the mapping keeps the file
    if (array) {  // read ahead: loading reads the samples in order; advice only
        const LargeArrayDeleter& d = array.get_deleter();
        madvise(d.mapping, d.mappedBytes, MADV_SEQUENTIAL);
    }
    return array;
#else
    (void)path;
    (void)offset;
    (void)bytes;
    return {};
#endif
}

void dropMappedPages(const LargeArray<const unsigned char>& array, const unsigned char* end) {
#if defined(__linux__)
    const LargeArrayDeleter& d = array.get_deleter();
    if (!d.fileMapping) return;  // dropping anonymous pages would lose their contents
    const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
    const auto base = reinterpret_cast<std::uintptr_t>(d.mapping);
    const auto last = std::min(reinterpret_cast<std::uintptr_t>(end), base + d.mappedBytes);
    const std::uintptr_t whole = (last - base) / page * page;
    if (last > base && whole > 0) madvise(d.mapping, whole, MADV_DONTNEED);
#else
    (void)array;
    (void)end;
#endif
}

}  // namespace vdbhatch
