#include <vdbhatch/util/ReadRest.h>

#include <cstring>
#include <istream>
#include <sstream>
#include <string>

namespace vdbhatch {

ByteArray readRest(std::istream& in) {
    ByteArray out;
    const std::istream::pos_type here = in.tellg();
    if (here != std::istream::pos_type(-1) && in.seekg(0, std::ios::end)) {
        const std::istream::pos_type end = in.tellg();
        in.seekg(here);
        if (end != std::istream::pos_type(-1) && end >= here) {
            out.size = static_cast<std::size_t>(end - here);
            out.data = largeArray<unsigned char>(out.size);
            in.read(reinterpret_cast<char*>(out.data.get()),
                    static_cast<std::streamsize>(out.size));
            out.size = static_cast<std::size_t>(in.gcount());
            return out;
        }
    }
    in.clear();
    std::ostringstream ss;
    if (in.peek() != std::char_traits<char>::eof()) ss << in.rdbuf();
    const std::string text = ss.str();
    out.size = text.size();
    out.data = largeArray<unsigned char>(out.size);
    std::memcpy(out.data.get(), text.data(), out.size);
    return out;
}

}  // namespace vdbhatch
