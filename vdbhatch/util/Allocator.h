/// @file Allocator.h
/// @brief How the commands ask the C library to allocate.
#pragma once

namespace vdbhatch {

/// Lets freed memory be reused instead of given back to the system at once. Each stage of a
/// run allocates and frees buffers of tens of megabytes (the dense input, the hierarchy, the
/// field's band); given back and taken again, every page of them faults anew, and the faults
/// cost engine's hatch a sixth of its time (1.5 s to 1.3 s; docs/RESULTS.md, Tone). The peak
/// memory is the same. Call once, first thing in main; a no-op outside glibc.
void keepFreedMemory();

}  // namespace vdbhatch
