/// @file Progress.h
/// @brief A one-line progress display on stderr for long stages, shown only on a terminal.
#pragma once

#include <chrono>
#include <string>

namespace vdbhatch::cli {

class ProgressLine {
public:
    /// Shows nothing when @a quiet or when stderr is not a terminal.
    explicit ProgressLine(bool quiet);
    ~ProgressLine();

    /// "stage  42%", redrawn at most every 0.1 s and when the stage changes or ends.
    void update(const std::string& stage, double fraction);
    /// Clears the line (before the summary is printed).
    void finish();

private:
    bool mShow;
    bool mDrawn = false;
    std::string mStage;
    std::chrono::steady_clock::time_point mLast;
};

}  // namespace vdbhatch::cli
