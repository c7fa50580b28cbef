/// @file LargeArray.h
/// @brief Uninitialized arrays for large buffers that are filled once (a file's samples, a
/// probe table): mapped on their own and backed by transparent huge pages where the kernel
/// offers them, so that filling 25 MB costs a dozen page faults instead of six thousand.
#pragma once

#include <cstddef>
#include <memory>
#include <type_traits>

namespace vdbhatch {

/// Frees what largeArray allocated, by the way it was allocated.
struct LargeArrayDeleter {
    void* mapping = nullptr;  ///< the mapping's start, or null when from the heap
    std::size_t mappedBytes = 0;
    void operator()(void* p) const;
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

}  // namespace vdbhatch
