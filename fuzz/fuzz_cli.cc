// libFuzzer target: the vdb_hatch argument parser. The input, split at NUL and newline bytes,
// is argv; only parsing runs (no command), and only CLI11's parse errors may escape.
#include <string>
#include <vector>

#include "App.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<std::string> args{"vdb_hatch"};
    std::string cur;
    for (size_t i = 0; i < size; ++i) {
        const char c = static_cast<char>(data[i]);
        if (c == '\0' || c == '\n') {
            args.push_back(cur);
            cur.clear();
        } else {
            cur += c;
        }
    }
    if (!cur.empty()) args.push_back(cur);
    if (args.size() > 64) return 0;
    std::vector<const char*> argv;
    for (const std::string& a : args) argv.push_back(a.c_str());
    auto app = vdbhatch::cli::makeApp();
    try {
        app->app.parse(static_cast<int>(argv.size()), argv.data());
    } catch (const CLI::ParseError&) {
    }
    return 0;
}
