/// @file Allocator.h
/// @brief How the commands ask the C library to allocate.
#pragma once

#include <memory>

namespace vdbhatch {

/// Lets freed memory be reused instead of given back to the system at once. Each stage of a
/// run allocates and frees many buffers (the dense input, the hierarchy, the field's band);
/// given back and taken again, every page of them faults anew. Measured on engine's hatch:
/// page faults 44K to 25K, 1.5 s to 1.3 s, the same peak memory. Call once, first thing in
/// main; a no-op outside glibc.
void keepFreedMemory();

/// Gives the allocator's free pages back to the system (glibc's malloc_trim), for a stage
/// that a memory limit binds after one that freed much: the freed pages lie scattered between
/// live ones, where the field cache's 4 MiB chunks cannot reuse them, yet they count as held
/// (heldBytes). A no-op outside glibc.
void releaseFreedMemory();

/// Has releaseFreedMemory call @a release too (null: no longer): for an allocator the C
/// library cannot see, the programs' pool of grid leaf buffers (tools/LeafBufferPool.cc).
void alsoReleaseFreedMemory(void (*release)());

/// Lets the process end without freeing what leaveToExit is given: the system takes a
/// process's memory back at once, where destroying a grid leaf by leaf at the end of a command
/// took a tenth of a second on one thread (foot at 512^3: 130k leaves, 5% of `stats`). Call
/// once, in main; until it is called leaveToExit does nothing, so a library user or a test
/// that loads volume after volume still frees each.
void skipFreeingAtExit();

/// Keeps @a object alive until the process ends, once skipFreeingAtExit was called. It stays
/// reachable (leak checkers do not count it).
void leaveToExit(std::shared_ptr<const void> object);

/// Keeps @a object alive until the process ends, always: for what must never be destroyed
/// (an OpenVDB buffer left in a state its destructor cannot free). Reachable, as above.
void keepUntilExit(std::shared_ptr<const void> object);

}  // namespace vdbhatch
