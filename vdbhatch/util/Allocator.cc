#include <vdbhatch/util/Allocator.h>

#include <cstdlib>  // defines __GLIBC__ where it is glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vdbhatch {

void keepFreedMemory() {
#if defined(__GLIBC__)
    // Grow the heap 256 MiB beyond each request and trim no more than that: untouched pad
    // is only address space, and freed pages stay mapped for the next stage.
    mallopt(M_TOP_PAD, 256 << 20);
#endif
}

}  // namespace vdbhatch
