/// @file Memory.h
/// @brief The memory budget a run keeps to (`--memory-limit`, issue 15): sizes as users
/// write them, what this machine has, and what the process holds now.
#pragma once

#include <vdbhatch/Error.h>

#include <cstddef>
#include <string>

namespace vdbhatch {

/// Bytes from text such as "1G", "512M", "1.5GiB", "64k" or "2000000": a decimal number
/// with an optional suffix K, M, G or T (powers of 1024; "B", "iB" and any case accepted).
/// A usage error for anything else, for zero, or for more than 2^60 bytes.
std::size_t parseByteSize(const std::string& text);

/// @a bytes the way parseByteSize reads them back, shortest exact: "1G", "1536M", "12345".
std::string byteSizeName(std::size_t bytes);

/// The error (an input Error, exit 3, as running out of memory is) for a --memory-limit of
/// @a limit too small for @a what: "the process holds @a held and @a who needs about @a needed
/// more", held rounded down and needed up to whole MiB.
Error memoryLimitError(std::size_t limit, const std::string& what, std::size_t held,
                       const std::string& who, std::size_t needed);

/// Refuses (memoryLimitError) a stage @a who that needs about @a needed more bytes when that
/// and what the process holds now (heldBytes) are past @a limit; nothing when @a limit is 0 (none).
void checkRoomFor(std::size_t limit, const std::string& what, const std::string& who,
                  std::size_t needed);
/// The machine's physical memory (or the cgroup's limit, where one is set and smaller).
std::size_t physicalMemory();

/// The budget when none is given: 3/4 of physicalMemory(), leaving room for the system, in
/// whole MiB (as --help and the refusals name it).
std::size_t defaultMemoryLimit();

/// The process's resident memory now, from /proc/self/statm (0 where that is unreadable).
std::size_t residentBytes();

/// What the process holds now: its resident memory once the allocator has given back its
/// free pages (releaseFreedMemory). What a stage frees stays resident in scattered free
/// chunks until then, and would count as held by the stage after it, which a memory limit
/// then leaves less than it could have (the 18M-voxel torus: 511 MiB resident after its
/// statistics hierarchy, 294 held).
std::size_t heldBytes();

/// The most resident memory the process has held so far (getrusage's maximum RSS).
std::size_t peakResidentBytes();

}  // namespace vdbhatch
