#include <libdeflate.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/ReadRest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

namespace vdbhatch {

namespace {

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return {};
    const auto e = s.find_last_not_of(" \t\r");
    return s.substr(b, e - b + 1);
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
}

SampleType nrrdType(const std::string& path, const std::string& name) {
    static const std::map<std::string, SampleType> types = {
        {"signed char", SampleType::Int8},
        {"int8", SampleType::Int8},
        {"int8_t", SampleType::Int8},
        {"uchar", SampleType::UInt8},
        {"unsigned char", SampleType::UInt8},
        {"uint8", SampleType::UInt8},
        {"uint8_t", SampleType::UInt8},
        {"short", SampleType::Int16},
        {"short int", SampleType::Int16},
        {"signed short", SampleType::Int16},
        {"signed short int", SampleType::Int16},
        {"int16", SampleType::Int16},
        {"int16_t", SampleType::Int16},
        {"ushort", SampleType::UInt16},
        {"unsigned short", SampleType::UInt16},
        {"unsigned short int", SampleType::UInt16},
        {"uint16", SampleType::UInt16},
        {"uint16_t", SampleType::UInt16},
        {"int", SampleType::Int32},
        {"signed int", SampleType::Int32},
        {"int32", SampleType::Int32},
        {"int32_t", SampleType::Int32},
        {"uint", SampleType::UInt32},
        {"unsigned int", SampleType::UInt32},
        {"uint32", SampleType::UInt32},
        {"uint32_t", SampleType::UInt32},
        {"float", SampleType::Float32},
        {"double", SampleType::Float64},
    };
    const auto it = types.find(lower(name));
    if (it == types.end()) throw inputError(path + ": unsupported NRRD type '" + name + "'");
    return it->second;
}

std::vector<double> parseNumbers(const std::string& path, const std::string& field,
                                 const std::string& text) {
    std::istringstream in(text);
    std::vector<double> out;
    std::string token;
    while (in >> token) {
        char* end = nullptr;
        const double v = std::strtod(token.c_str(), &end);
        if (end == token.c_str() || *end != '\0' || !std::isfinite(v)) {
            throw inputError(path + ": bad number '" + token + "' in NRRD field '" + field + "'");
        }
        out.push_back(v);
    }
    return out;
}

std::size_t parseSize(const std::string& path, const std::string& token) {
    if (token.empty() || token.find_first_not_of("0123456789") != std::string::npos ||
        token.size() > 12) {
        throw inputError(path + ": bad size '" + token + "' in NRRD field 'sizes'");
    }
    return std::stoull(token);
}

/// Parses "(a,b,c)" vectors of `space directions`; "none" is refused since all three axes
/// of a scalar volume are spatial.
std::vector<std::array<double, 3>> parseDirections(const std::string& path,
                                                   const std::string& text) {
    std::vector<std::array<double, 3>> dirs;
    std::size_t pos = 0;
    while (true) {
        const auto open = text.find_first_not_of(" \t", pos);
        if (open == std::string::npos) break;
        if (text[open] != '(') {
            throw inputError(path + ": NRRD 'space directions' must be three (x,y,z) vectors");
        }
        const auto close = text.find(')', open);
        if (close == std::string::npos) {
            throw inputError(path + ": unterminated vector in NRRD 'space directions'");
        }
        std::string inner = text.substr(open + 1, close - open - 1);
        std::replace(inner.begin(), inner.end(), ',', ' ');
        const auto v = parseNumbers(path, "space directions", inner);
        if (v.size() != 3)
            throw inputError(path + ": NRRD 'space directions' vectors need 3 values");
        dirs.push_back({v[0], v[1], v[2]});
        pos = close + 1;
    }
    return dirs;
}

/// Deflate expands data by at most 1032:1, so a stream shorter than this cannot hold
/// @a bytes: such headers are refused before the output is allocated.
constexpr std::size_t kMaxDeflateRatio = 1032;

/// Inflates a whole gzip (or zlib) stream: discards its first @a skip bytes (NRRD's `byte skip`
/// counts decompressed bytes for gzip), writes the next @a size into @a out, and checks that
/// the stream then ends with a valid trailer (CRC and length) and nothing more. zlib's
/// streaming decoder: it alone can say how a bad stream is bad (inflateInto tries libdeflate
/// first).
void inflateStreaming(const std::string& path, const ByteArray& compressed, std::size_t skip,
                      unsigned char* out, std::size_t size) {
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 32) != Z_OK) throw inputError(path + ": cannot start gzip decoder");
    std::size_t fed = 0;
    auto feed = [&] {
        if (zs.avail_in == 0 && fed < compressed.size) {
            const std::size_t more = std::min<std::size_t>(compressed.size - fed, 1u << 30);
            zs.next_in = compressed.data.get() + fed;
            zs.avail_in = static_cast<uInt>(more);
            fed += more;
        }
    };
    unsigned char scratch[1 << 14];
    std::size_t produced = 0;  // bytes of the whole stream, skipped ones included
    int rc = Z_OK;
    while (rc == Z_OK) {
        feed();
        unsigned char* dst;
        std::size_t room;
        if (produced < skip) {
            dst = scratch;
            room = std::min(sizeof(scratch), skip - produced);
        } else if (produced < skip + size) {
            dst = out + (produced - skip);
            room = std::min<std::size_t>(skip + size - produced, 1u << 30);
        } else {
            dst = scratch;  // past the data: only the trailer should be left
            room = sizeof(scratch);
        }
        zs.next_out = dst;
        zs.avail_out = static_cast<uInt>(room);
        rc = inflate(&zs, Z_NO_FLUSH);
        produced += room - zs.avail_out;
        if (rc == Z_BUF_ERROR && zs.avail_in == 0 && fed == compressed.size) break;
        if (rc == Z_BUF_ERROR) rc = Z_OK;
    }
    inflateEnd(&zs);
    if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_MEM_ERROR) {
        throw inputError(path + ": corrupt gzip data (" +
                         std::string(zs.msg ? zs.msg : "bad stream") + ")");
    }
    if (produced < skip + size) {
        throw inputError(path + ": gzip data ends after " +
                         std::to_string(produced > skip ? produced - skip : 0) + " of " +
                         std::to_string(size) + " bytes (truncated file?)");
    }
    if (rc != Z_STREAM_END)
        throw inputError(path + ": gzip stream has no trailer (truncated file?)");
    if (produced > skip + size) {
        throw inputError(path + ": gzip data holds " + std::to_string(produced - skip) +
                         " bytes but sizes need " + std::to_string(size));
    }
}

/// Whole-buffer decoding when the stream is good: libdeflate inflates 2.5 times as fast as
/// zlib (engine's 8 MiB in 14 ms against 36 here), a fixed cost of every gzip NRRD. It checks
/// the CRC and length and refuses a stream longer than its buffer, so success with exactly
/// skip + size bytes is a valid stream; anything else is decoded again by zlib for the message.
bool inflateWhole(const ByteArray& compressed, std::size_t skip, unsigned char* out,
                  std::size_t size) {
    const bool gzipMagic =
        compressed.size >= 2 && compressed.data[0] == 0x1f && compressed.data[1] == 0x8b;
    if (skip > (std::size_t{1} << 20)) return false;  // not worth a buffer that large
    LargeArray<unsigned char> skipped;  // a buffer for the skipped prefix too, only if any
    unsigned char* dst = out;
    if (skip > 0) {
        skipped = uninitializedBytes(skip + size);
        dst = skipped.get();
    }
    std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> decoder(
        libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
    if (!decoder) return false;
    std::size_t produced = 0;
    const auto rc = gzipMagic
                        ? libdeflate_gzip_decompress(decoder.get(), compressed.data.get(),
                                                     compressed.size, dst, skip + size, &produced)
                        : libdeflate_zlib_decompress(decoder.get(), compressed.data.get(),
                                                     compressed.size, dst, skip + size, &produced);
    if (rc != LIBDEFLATE_SUCCESS || produced != skip + size) return false;
    if (skip > 0) std::memcpy(out, dst + skip, size);
    return true;
}

void inflateInto(const std::string& path, const ByteArray& compressed, std::size_t skip,
                 unsigned char* out, std::size_t size) {
    if (!inflateWhole(compressed, skip, out, size))
        inflateStreaming(path, compressed, skip, out, size);
}

std::string directoryOf(const std::string& path) {
    const auto slash = path.find_last_of('/');
    return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

/// A NRRD header: its fields by lower-case name, past the magic line.
class NrrdHeader {
public:
    NrrdHeader(std::istream& in, const std::string& path) : mPath(path) {
        std::string line;
        if (!std::getline(in, line) || line.rfind("NRRD000", 0) != 0) {
            throw inputError(path + ": not a NRRD file (no NRRD000x magic)");
        }
        while (std::getline(in, line)) {
            if (!line.empty() && line.back() == '\r') line.pop_back();
            if (line.empty()) break;
            if (line[0] == '#') continue;
            if (line.find(":=") != std::string::npos) continue;  // key/value pairs: not needed
            const auto colon = line.find(": ");
            if (colon == std::string::npos) {
                throw inputError(path + ": malformed NRRD header line '" + line.substr(0, 60) +
                                 "'");
            }
            mFields[lower(trim(line.substr(0, colon)))] = trim(line.substr(colon + 2));
            if (mFields.size() > 256) throw inputError(path + ": NRRD header is too long");
        }
    }

    const std::string* field(const std::string& key) const {
        const auto it = mFields.find(key);
        return it == mFields.end() ? nullptr : &it->second;
    }
    const std::string& require(const std::string& key) const {
        const std::string* v = field(key);
        if (!v) throw inputError(mPath + ": NRRD header has no '" + key + "' field");
        return *v;
    }

    /// `sizes`, after checking that `dimension` is one of @a dimensions.
    std::vector<std::size_t> sizes(std::size_t minDimension, std::size_t maxDimension,
                                   const char* what) const {
        const std::string& dimension = require("dimension");
        const bool number = !dimension.empty() && dimension.size() <= 2 &&
                            dimension.find_first_not_of("0123456789") == std::string::npos;
        const std::size_t n = number ? std::stoul(dimension) : 0;
        if (!number || n < minDimension || n > maxDimension) {
            throw inputError(mPath + ": NRRD dimension " + dimension + " is not supported (" +
                             what + ")");
        }
        std::istringstream in(require("sizes"));
        std::vector<std::size_t> sizes;
        std::string token;
        while (in >> token) {
            if (sizes.size() == n) {
                throw inputError(mPath + ": NRRD 'sizes' has more than " + dimension + " entries");
            }
            sizes.push_back(parseSize(mPath, token));
        }
        if (sizes.size() != n) {
            throw inputError(mPath + ": NRRD 'sizes' needs " + dimension + " entries");
        }
        return sizes;
    }

private:
    std::string mPath;
    std::map<std::string, std::string> mFields;
};

/// A NRRD's samples, undecoded, and the buffer that holds them.
struct Payload {
    LargeArray<const unsigned char> owner;
    const unsigned char* samples = nullptr;
};

/// Where a raw payload of @a bytes starts among the @a available bytes after the header (or
/// in the data file): `byte skip`, or -1 for "the last @a bytes"; refuses too few bytes.
std::size_t rawPayloadOffset(const std::string& dataPath, std::size_t available, long long byteSkip,
                             std::size_t bytes) {
    const std::size_t offset = byteSkip == -1 ? (available >= bytes ? available - bytes : 0)
                                              : static_cast<std::size_t>(byteSkip);
    if (offset > available || available - offset < bytes) {
        throw inputError(dataPath + ": NRRD data holds " +
                         std::to_string(available > offset ? available - offset : 0) +
                         " bytes but sizes need " + std::to_string(bytes) + " (truncated file?)");
    }
    return offset;
}

/// A raw payload mapped from the file rather than read (mapFileReadOnly): empty when @a source
/// cannot seek or the file cannot be mapped, and the caller reads it instead.
Payload mapRawPayload(std::istream& source, const std::string& dataPath, long long byteSkip,
                      std::size_t bytes) {
    const std::streamoff start = source.tellg();
    if (start < 0 || !source.seekg(0, std::ios::end)) {
        source.clear();
        return {};
    }
    const std::streamoff end = source.tellg();
    source.seekg(start);
    if (end < start) return {};
    const std::size_t offset =
        rawPayloadOffset(dataPath, static_cast<std::size_t>(end - start), byteSkip, bytes);
    Payload payload;
    payload.owner = mapFileReadOnly(dataPath, static_cast<std::size_t>(start) + offset, bytes);
    payload.samples = payload.owner.get();
    return payload;
}

/// The @a count samples of a NRRD's payload: from the rest of @a in or the detached data file,
/// inflated when gzip, after `byte skip`.
Payload readPayload(std::istream& in, const NrrdHeader& header, const std::string& path,
                    std::size_t count, SampleType type) {
    const std::string encoding = lower(header.require("encoding"));
    const bool gzip = encoding == "gzip" || encoding == "gz";
    if (!gzip && encoding != "raw") {
        throw inputError(path + ": NRRD encoding '" + encoding +
                         "' is not supported (raw and gzip are)");
    }
    long long byteSkip = 0;
    if (const std::string* b = header.field("byte skip")) {
        try {
            byteSkip = std::stoll(*b);
        } catch (const std::exception&) {
            throw inputError(path + ": bad NRRD 'byte skip' '" + *b + "'");
        }
        if (byteSkip < -1 || (byteSkip == -1 && gzip) || byteSkip > (1ll << 40)) {
            throw inputError(path + ": unsupported NRRD 'byte skip' " + *b);
        }
    }
    if (header.field("line skip") && *header.field("line skip") != "0") {
        throw inputError(path + ": NRRD 'line skip' is not supported");
    }

    std::string dataPath = path;
    std::ifstream data;
    std::istream* source = &in;
    const std::string* dataFile = header.field("data file");
    if (!dataFile) dataFile = header.field("datafile");
    if (dataFile) {
        if (dataFile->rfind("LIST", 0) == 0 || dataFile->find('%') != std::string::npos) {
            throw inputError(path + ": multi-file NRRD data is not supported");
        }
        dataPath = (*dataFile)[0] == '/' ? *dataFile : directoryOf(path) + *dataFile;
        checkReadableFile(dataPath);  // /dev/zero or a FIFO would never end
        data.open(dataPath, std::ios::binary);
        if (!data) throw openFailure(path, "its data file '" + dataPath + "'");
        source = &data;
    }

    const std::size_t bytes = count * sampleSize(type);
    if (!gzip) {
        if (Payload mapped = mapRawPayload(*source, dataPath, byteSkip, bytes); mapped.samples)
            return mapped;
    }
    ByteArray storage = readRest(*source);
    if (gzip) {
        if (storage.size * kMaxDeflateRatio + 64 < bytes) {
            throw inputError(dataPath + ": gzip data of " + std::to_string(storage.size) +
                             " bytes cannot hold the " + std::to_string(bytes) +
                             " bytes the sizes need (truncated file?)");
        }
        auto inflated = uninitializedBytes(bytes);
        inflateInto(dataPath, storage, static_cast<std::size_t>(byteSkip), inflated.get(), bytes);
        Payload payload;
        payload.samples = inflated.get();
        payload.owner = std::move(inflated);
        return payload;
    }
    const std::size_t offset = rawPayloadOffset(dataPath, storage.size, byteSkip, bytes);
    Payload payload;
    payload.samples = storage.data.get() + offset;
    payload.owner = std::move(storage.data);
    return payload;
}

Endian endianOf(const NrrdHeader& header, const std::string& path, SampleType type) {
    if (const std::string* e = header.field("endian")) {
        if (lower(*e) == "big") return Endian::Big;
        if (lower(*e) != "little") throw inputError(path + ": bad NRRD endian '" + *e + "'");
    } else if (sampleSize(type) > 1) {
        throw inputError(path + ": NRRD header has no 'endian' field for multi-byte samples");
    }
    return Endian::Little;
}

/// The product of `sizes`, refused past kMaxVoxels samples before anything is read.
std::size_t sampleCount(const std::vector<std::size_t>& sizes, const std::string& path) {
    std::size_t count = 1;
    for (std::size_t n : sizes) {
        if (n == 0) throw inputError(path + ": NRRD 'sizes' has a zero entry");
        if (n > kMaxVoxels / count) {
            throw inputError(path + ": NRRD 'sizes' hold more than " + std::to_string(kMaxVoxels) +
                             " samples");
        }
        count *= n;
    }
    return count;
}

}  // namespace

DenseVolume readNrrd(const std::string& path) { return readNrrdSamples(path).decode(); }

DenseSamples readNrrdSamples(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw openFailure(path);
    const NrrdHeader header(in, path);
    const SampleType type = nrrdType(path, header.require("type"));
    DenseSamples volume;
    const auto sizes = header.sizes(3, 3, "scalar 3D volumes only");
    for (int a = 0; a < 3; ++a) volume.dims[a] = sizes[a];
    checkDims(volume.dims, path);

    if (const std::string* dirs = header.field("space directions")) {
        const auto d = parseDirections(path, *dirs);
        if (d.size() != 3) throw inputError(path + ": NRRD 'space directions' needs 3 vectors");
        for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 3; ++b) {
                if (a != b && d[a][b] != 0.0) {
                    throw inputError(path +
                                     ": NRRD 'space directions' are not axis-aligned; only "
                                     "axis-aligned volumes are supported");
                }
            }
            volume.spacing[a] = d[a][a];
        }
    } else if (const std::string* sp = header.field("spacings")) {
        const auto s = parseNumbers(path, "spacings", *sp);
        if (s.size() != 3) throw inputError(path + ": NRRD 'spacings' needs 3 values");
        for (int a = 0; a < 3; ++a) volume.spacing[a] = s[a];
    }
    for (int a = 0; a < 3; ++a) {
        if (!(volume.spacing[a] != 0.0) || !std::isfinite(volume.spacing[a])) {
            throw inputError(path + ": NRRD spacing along axis " + std::to_string(a) +
                             " is zero or not finite");
        }
    }
    if (const std::string* o = header.field("space origin")) {
        std::string text = *o;
        std::replace(text.begin(), text.end(), '(', ' ');
        std::replace(text.begin(), text.end(), ')', ' ');
        std::replace(text.begin(), text.end(), ',', ' ');
        const auto v = parseNumbers(path, "space origin", text);
        if (v.size() != 3) throw inputError(path + ": NRRD 'space origin' needs 3 values");
        for (int a = 0; a < 3; ++a) volume.origin[a] = v[a];
    }

    volume.type = type;
    volume.endian = endianOf(header, path, type);
    Payload payload = readPayload(in, header, path, volume.voxelCount(), type);
    volume.data = payload.samples;
    volume.owner = std::move(payload.owner);
    return volume;
}

NrrdArray readNrrdArray(const std::string& path) {
    checkReadableFile(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw openFailure(path);
    const NrrdHeader header(in, path);
    const SampleType type = nrrdType(path, header.require("type"));
    NrrdArray array;
    array.sizes = header.sizes(1, 16, "1 to 16 axes");
    const std::size_t count = sampleCount(array.sizes, path);
    const Endian endian = endianOf(header, path, type);
    const Payload payload = readPayload(in, header, path, count, type);
    array.values.resize(count);
    decodeSamples(payload.samples, count, type, endian, array.values.data());
    return array;
}

void writeNrrdTable(std::ostream& out, std::size_t columns, std::size_t rows, const double* values,
                    const std::string& columnNames) {
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");
    if (rows == 0 || columns == 0) {
        throw usageError("a NRRD table needs at least one row of " + std::to_string(columns) +
                         " values (NRRD has no empty axes)");
    }
    out << "NRRD0004\n"
        << "type: double\n"
        << "dimension: 2\n"
        << "sizes: " << columns << " " << rows << "\n"
        << "kinds: list list\n"
        << "endian: little\n"
        << "encoding: raw\n"
        << "columns:=" << columnNames << "\n\n";
    out.write(reinterpret_cast<const char*>(values),
              static_cast<std::streamsize>(rows * columns * sizeof(double)));
}

void writeNrrd(const std::string& path, const DenseVolume& volume, bool asUInt8) {
    AtomicFile file(path);
    std::ostringstream header;
    header.precision(17);
    header << "NRRD0004\n"
           << "type: " << (asUInt8 ? "unsigned char" : "float") << "\n"
           << "dimension: 3\n"
           << "space dimension: 3\n"
           << "sizes: " << volume.dims[0] << " " << volume.dims[1] << " " << volume.dims[2] << "\n"
           << "space directions: (" << volume.spacing[0] << ",0,0) (0," << volume.spacing[1]
           << ",0) (0,0," << volume.spacing[2] << ")\n"
           << "centers: cell cell cell\n"
           << "space origin: (" << volume.origin[0] << "," << volume.origin[1] << ","
           << volume.origin[2] << ")\n"
           << "endian: little\n"
           << "encoding: raw\n\n";
    std::ofstream& out = file.stream();
    out << header.str();
    if (asUInt8) {
        std::vector<unsigned char> bytes(volume.values.size());
        for (std::size_t i = 0; i < bytes.size(); ++i) {
            const float v = volume.values[i];
            bytes[i] = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0f, 255.0f)));
        }
        out.write(reinterpret_cast<const char*>(bytes.data()),
                  static_cast<std::streamsize>(bytes.size()));
    } else {
        static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");
        out.write(reinterpret_cast<const char*>(volume.values.data()),
                  static_cast<std::streamsize>(volume.values.size() * sizeof(float)));
    }
    file.commit();
}

}  // namespace vdbhatch
