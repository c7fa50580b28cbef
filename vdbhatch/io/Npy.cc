#include <vdbhatch/Error.h>
#include <vdbhatch/io/DenseVolume.h>
#include <vdbhatch/io/Npy.h>
#include <vdbhatch/util/Path.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <ostream>

namespace vdbhatch {

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;

/// The value of @a key in the header's Python dict literal, up to the next ',' or '}' outside
/// brackets and quotes ("'<f8'", "False", "(200000, 3)").
std::string dictValue(const std::string& dict, const std::string& key, const std::string& path) {
    const std::string quoted[2] = {"'" + key + "'", "\"" + key + "\""};
    std::size_t at = std::string::npos;
    for (const std::string& q : quoted) {
        at = dict.find(q);
        if (at != std::string::npos) {
            at += q.size();
            break;
        }
    }
    if (at == std::string::npos) throw inputError(path + ": .npy header has no '" + key + "'");
    at = dict.find(':', at);
    if (at == std::string::npos) throw inputError(path + ": malformed .npy header");
    ++at;
    int depth = 0;
    char quote = 0;
    std::size_t end = at;
    for (; end < dict.size(); ++end) {
        const char c = dict[end];
        if (quote) {
            if (c == quote) quote = 0;
        } else if (c == '\'' || c == '"') {
            quote = c;
        } else if (c == '(' || c == '[') {
            ++depth;
        } else if (c == ')' || c == ']') {
            --depth;
        } else if ((c == ',' || c == '}') && depth == 0) {
            break;
        }
    }
    const auto b = dict.find_first_not_of(" \t", at);
    const auto e = dict.find_last_not_of(" \t", end - 1);
    return b == std::string::npos || e < b ? std::string() : dict.substr(b, e - b + 1);
}

struct Descr {
    SampleType type;
    Endian endian;
};

Descr parseDescr(std::string text, const std::string& path) {
    if (text.size() < 2 || (text.front() != '\'' && text.front() != '"') ||
        text.back() != text.front()) {
        throw inputError(path + ": .npy 'descr' " + text +
                         " is not a plain type (structured arrays are not supported)");
    }
    text = text.substr(1, text.size() - 2);
    Endian endian = Endian::Little;
    if (!text.empty() && (text[0] == '<' || text[0] == '>' || text[0] == '|' || text[0] == '=')) {
        if (text[0] == '>') endian = Endian::Big;
        text.erase(0, 1);
    }
    static const struct {
        const char* name;
        SampleType type;
    } types[] = {{"u1", SampleType::UInt8},   {"i1", SampleType::Int8},
                 {"u2", SampleType::UInt16},  {"i2", SampleType::Int16},
                 {"u4", SampleType::UInt32},  {"i4", SampleType::Int32},
                 {"f4", SampleType::Float32}, {"f8", SampleType::Float64}};
    for (const auto& t : types) {
        if (text == t.name) return {t.type, endian};
    }
    throw inputError(path + ": .npy values of type '" + text +
                     "' are not supported (float32, float64 or integers up to 32 bits)");
}

std::vector<std::size_t> parseShape(const std::string& text, const std::string& path) {
    if (text.size() < 2 || text.front() != '(' || text.back() != ')') {
        throw inputError(path + ": .npy 'shape' " + text + " is not a tuple");
    }
    std::vector<std::size_t> shape;
    std::size_t i = 1;
    while (i + 1 < text.size()) {
        while (i + 1 < text.size() && (text[i] == ' ' || text[i] == ',')) ++i;
        if (i + 1 >= text.size()) break;
        std::size_t n = 0;
        std::size_t digits = 0;
        while (i + 1 < text.size() && text[i] >= '0' && text[i] <= '9') {
            if (++digits > 12) throw inputError(path + ": .npy 'shape' entry is too large");
            n = n * 10 + static_cast<std::size_t>(text[i] - '0');
            ++i;
        }
        if (digits == 0) throw inputError(path + ": bad .npy 'shape' " + text);
        shape.push_back(n);
        if (shape.size() > 16) throw inputError(path + ": .npy array has more than 16 axes");
    }
    return shape;
}

}  // namespace

NpyArray readNpy(const std::string& path) {
    checkReadableFile(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw openFailure(path);
    char start[kMagicSize + 2];
    if (!in.read(start, sizeof start) || std::memcmp(start, kMagic, kMagicSize) != 0) {
        throw inputError(path + ": not a .npy file (no \\x93NUMPY magic)");
    }
    const auto major = static_cast<unsigned char>(start[kMagicSize]);
    if (major < 1 || major > 3) {
        throw inputError(path + ": .npy format version " + std::to_string(major) +
                         " is not supported (1 to 3 are)");
    }
    unsigned char lengthBytes[4] = {0, 0, 0, 0};
    const std::size_t lengthSize = major == 1 ? 2 : 4;
    if (!in.read(reinterpret_cast<char*>(lengthBytes), static_cast<std::streamsize>(lengthSize)))
        throw inputError(path + ": .npy header is truncated");
    const std::size_t headerSize = lengthBytes[0] | (std::size_t(lengthBytes[1]) << 8) |
                                   (std::size_t(lengthBytes[2]) << 16) |
                                   (std::size_t(lengthBytes[3]) << 24);
    if (headerSize > (1u << 20)) throw inputError(path + ": .npy header is too long");
    std::string dict(headerSize, '\0');
    if (!in.read(dict.data(), static_cast<std::streamsize>(headerSize)))
        throw inputError(path + ": .npy header is truncated");

    const Descr descr = parseDescr(dictValue(dict, "descr", path), path);
    const std::string order = dictValue(dict, "fortran_order", path);
    if (order != "False" && order != "True")
        throw inputError(path + ": bad .npy 'fortran_order' " + order);
    NpyArray array;
    array.shape = parseShape(dictValue(dict, "shape", path), path);

    std::size_t count = 1;
    for (std::size_t n : array.shape) {
        if (n != 0 && count > kMaxVoxels / n)
            throw inputError(path + ": .npy array holds more than 2^" +
                             std::to_string(kMaxVoxelsLog2) + " values");
        count *= n;
    }
    const std::size_t bytes = count * sampleSize(descr.type);
    const std::istream::pos_type dataStart = in.tellg();
    in.seekg(0, std::ios::end);
    const std::istream::pos_type fileEnd = in.tellg();
    if (dataStart == std::istream::pos_type(-1) || fileEnd < dataStart ||
        static_cast<std::size_t>(fileEnd - dataStart) != bytes) {
        throw inputError(path + ": .npy data holds " +
                         std::to_string(fileEnd > dataStart ? fileEnd - dataStart : 0) +
                         " bytes but its shape needs " + std::to_string(bytes));
    }
    in.seekg(dataStart);
    std::vector<unsigned char> raw(bytes);
    if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(bytes)))
        throw inputError(path + ": read error");
    array.values.resize(count);
    decodeSamples(raw.data(), count, descr.type, descr.endian, array.values.data());

    if (order == "True" && array.shape.size() > 1 && count > 0) {
        // Fortran order: first axis fastest. Reorder to C order by walking the C index.
        std::vector<double> c(count);
        const std::size_t axes = array.shape.size();
        std::vector<std::size_t> index(axes, 0), stride(axes, 1);
        for (std::size_t a = 1; a < axes; ++a) stride[a] = stride[a - 1] * array.shape[a - 1];
        for (std::size_t i = 0; i < count; ++i) {
            std::size_t f = 0;
            for (std::size_t a = 0; a < axes; ++a) f += index[a] * stride[a];
            c[i] = array.values[f];
            for (std::size_t a = axes; a-- > 0;) {
                if (++index[a] < array.shape[a]) break;
                index[a] = 0;
            }
        }
        array.values.swap(c);
    }
    return array;
}

void writeNpyTable(std::ostream& out, std::size_t columns, std::size_t rows, const double* values) {
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");
    std::string dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (" +
                       std::to_string(rows) + ", " + std::to_string(columns) + "), }";
    // The data starts at a multiple of 64 bytes, and the header ends with a newline.
    const std::size_t prefix = kMagicSize + 2 + 2;
    dict.append(63 - (prefix + dict.size()) % 64, ' ');
    dict += '\n';
    out.write(kMagic, kMagicSize);
    out.put('\x01').put('\x00');
    out.put(static_cast<char>(dict.size() & 0xff)).put(static_cast<char>(dict.size() >> 8));
    out << dict;
    out.write(reinterpret_cast<const char*>(values),
              static_cast<std::streamsize>(rows * columns * sizeof(double)));
}

}  // namespace vdbhatch
