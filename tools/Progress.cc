#include "Progress.h"

#include <unistd.h>

#include <cstdio>

namespace vdbhatch::cli {

ProgressLine::ProgressLine(bool quiet) : mShow(!quiet && isatty(STDERR_FILENO)) {}

ProgressLine::~ProgressLine() { finish(); }

void ProgressLine::update(const std::string& stage, double fraction) {
    if (!mShow) return;
    const auto now = std::chrono::steady_clock::now();
    if (stage == mStage && fraction < 1.0 && now - mLast < std::chrono::milliseconds(100)) return;
    mStage = stage;
    mLast = now;
    std::fprintf(stderr, "\r%-10s %3d%%", stage.c_str(), static_cast<int>(100.0 * fraction));
    std::fflush(stderr);
    mDrawn = true;
}

void ProgressLine::finish() {
    if (!mDrawn) return;
    std::fprintf(stderr, "\r%-20s\r", "");
    std::fflush(stderr);
    mDrawn = false;
}

}  // namespace vdbhatch::cli
