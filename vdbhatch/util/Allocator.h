/// @file Allocator.h
/// @brief How the commands ask the C library to allocate.
#pragma once

namespace vdbhatch {

/// Lets freed memory be reused instead of given back to the system at once. Each stage of a
/// run allocates and frees many buffers (the dense input, the hierarchy, the field's band);
/// given back and taken again, every page of them faults anew. Measured on engine's hatch:
/// page faults 44K to 25K, 1.5 s to 1.3 s, the same peak memory. Call once, first thing in
/// main; a no-op outside glibc.
void keepFreedMemory();

}  // namespace vdbhatch
