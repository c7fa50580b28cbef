/// @file HeadlessContext.h
/// @brief An OpenGL 3.3+ core context without any display, through EGL: a GPU device when
/// one is there (NVIDIA's EGL), else Mesa's surfaceless platform (llvmpipe on a server).
#pragma once

#include <string>

namespace vdbhatch::view {

class HeadlessContext {
public:
    /// Creates the context and makes it current; throws an Error (Internal) with a clear
    /// message when EGL or a suitable context is missing.
    HeadlessContext();
    ~HeadlessContext();
    HeadlessContext(const HeadlessContext&) = delete;
    HeadlessContext& operator=(const HeadlessContext&) = delete;

    /// "EGL <platform>: <GL_RENDERER>, OpenGL <GL_VERSION>".
    const std::string& description() const { return mDescription; }

private:
    void* mDisplay = nullptr;
    void* mContext = nullptr;
    std::string mDescription;
};

}  // namespace vdbhatch::view
