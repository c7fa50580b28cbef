/// @file LargeArray.h
/// @brief Uninitialized arrays for large buffers that are filled once (a file's samples, a
/// probe table): mapped on their own and backed by transparent huge pages where the kernel
/// offers them, so that filling 25 MB costs a dozen page faults instead of six thousand.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <type_traits>

namespace vdbhatch {

/// The transparent huge page's size on x86-64 and most of arm64 Linux.
constexpr std::size_t kHugePageBytes = std::size_t(2) << 20;

/// A private anonymous mapping of @a bytes that starts on a huge page boundary: readable and
/// writable, or with @a writable false reserved address space only (PROT_NONE, committing
/// nothing). @a mapping and @a mappedBytes get what munmap must be given. Null where mmap
/// refuses or there is none (not Linux).
void* mapOnHugePageBoundary(std::size_t bytes, bool writable, void*& mapping,
                            std::size_t& mappedBytes);

/// Frees what largeArray allocated, by the way it was allocated.
struct LargeArrayDeleter {
    void* mapping = nullptr;  ///< the mapping's start, or null when from the heap
    std::size_t mappedBytes = 0;
    bool fileMapping = false;  ///< a read-only map of a file (mapFileReadOnly)
    void operator()(const void* p) const;
};

template <class T>
using LargeArray = std::unique_ptr<T[], LargeArrayDeleter>;

/// @a bytes of uninitialized memory: mapped, with MADV_HUGEPAGE, from 4 MiB up on Linux; from
/// the heap below that and elsewhere. Throws std::bad_alloc when there is no memory.
void* allocateLarge(std::size_t bytes, LargeArrayDeleter& deleter);

/// @a count uninitialized values of a trivial type @a T.
template <class T>
LargeArray<T> largeArray(std::size_t count) {
    static_assert(std::is_trivially_default_constructible_v<T>, "uninitialized values only");
    LargeArrayDeleter deleter;
    void* p = allocateLarge(count * sizeof(T), deleter);
    return LargeArray<T>(static_cast<T*>(p), deleter);
}

/// Asks for transparent huge pages under the whole 2 MiB pages of @a bytes at @a p, memory
/// the allocator gave and nothing has touched yet: a hint, ignored where the kernel has none.
/// For a buffer that should go back to the heap when freed (where the stages after it reuse
/// it) but fill as fast as a largeArray.
void adviseHugePages(void* p, std::size_t bytes);

/// The @a bytes of the file at @a path from byte @a offset, mapped read-only: the samples of
/// a raw payload straight from the page cache, never copied, so a scan need not fit in
/// memory beside the grid built from it (dropMappedPages lets the kernel take back what was
/// read). Null where the file cannot be mapped (not Linux, or mmap refuses): read it then.
LargeArray<const unsigned char> mapFileReadOnly(const std::string& path, std::size_t offset,
                                                std::size_t bytes);

/// The same from the open descriptor @a fd, which stays open (the mapping does not need it):
/// null where mmap refuses, with errno saying why.
LargeArray<const unsigned char> mapDescriptorReadOnly(int fd, std::size_t offset,
                                                      std::size_t bytes);

/// Gives back the pages of a mapFileReadOnly array that lie wholly before @a end (a pointer
/// into it): reading them again maps them again from the file. A no-op for other arrays.
void dropMappedPages(const LargeArray<const unsigned char>& array, const unsigned char* end);

}  // namespace vdbhatch
