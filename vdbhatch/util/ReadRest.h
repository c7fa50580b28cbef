/// @file ReadRest.h
/// @brief The rest of a stream, read whole: a NRRD's payload, a probe's point text.
#pragma once

#include <vdbhatch/util/LargeArray.h>

#include <cstddef>
#include <iosfwd>
#include <string_view>

namespace vdbhatch {

/// Bytes read whole, not zeroed first.
struct ByteArray {
    LargeArray<unsigned char> data;
    std::size_t size = 0;

    std::string_view text() const { return {reinterpret_cast<const char*>(data.get()), size}; }
};

/// The rest of @a in, from where it stands: one read of the remaining size when the stream
/// can seek (a file), else through a string (a pipe). Check in.bad() afterwards.
ByteArray readRest(std::istream& in);

}  // namespace vdbhatch
