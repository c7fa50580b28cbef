#include "HeadlessContext.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <vdbhatch/Error.h>

#include <cstring>
#include <vector>

#include "Gl.h"

namespace vdbhatch::view {

namespace {

bool hasExtension(const char* list, const char* name) {
    if (!list) return false;
    const std::size_t n = std::strlen(name);
    for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
    }
    return false;
}

/// A hardware EGL device if the driver lists one (not Mesa's software device).
EGLDisplay deviceDisplay(std::string& platform) {
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!hasExtension(client, "EGL_EXT_device_enumeration") ||
        !hasExtension(client, "EGL_EXT_platform_device")) {
        return EGL_NO_DISPLAY;
    }
    auto queryDevices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto queryString = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
        eglGetProcAddress("eglQueryDeviceStringEXT"));
    auto platformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!queryDevices || !queryString || !platformDisplay) return EGL_NO_DISPLAY;
    EGLint count = 0;
    if (!queryDevices(0, nullptr, &count) || count <= 0) return EGL_NO_DISPLAY;
    std::vector<EGLDeviceEXT> devices(count);
    queryDevices(count, devices.data(), &count);
    for (EGLDeviceEXT d : devices) {
        const char* ext = queryString(d, EGL_EXTENSIONS);
        if (hasExtension(ext, "EGL_MESA_device_software")) continue;
        EGLDisplay dpy = platformDisplay(EGL_PLATFORM_DEVICE_EXT, d, nullptr);
        if (dpy != EGL_NO_DISPLAY) {
            platform = "device";
            return dpy;
        }
    }
    return EGL_NO_DISPLAY;
}

EGLDisplay surfacelessDisplay(std::string& platform) {
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!hasExtension(client, "EGL_MESA_platform_surfaceless")) return EGL_NO_DISPLAY;
    auto platformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!platformDisplay) return EGL_NO_DISPLAY;
    platform = "surfaceless";
    return platformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
}

Error noContext(const std::string& why) {
    return Error(
        ErrorKind::Internal,
        "cannot create a headless OpenGL context: " + why +
            " (needs EGL with a GPU driver or Mesa's surfaceless platform, and OpenGL 3.3 core)");
}

}  // namespace

HeadlessContext::HeadlessContext() {
    std::string platform;
    EGLDisplay dpy = deviceDisplay(platform);
    EGLint major = 0, minor = 0;
    if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor)) {
        dpy = surfacelessDisplay(platform);
        if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor)) {
            platform = "default";
            dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
            if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor)) {
                throw noContext("no EGL display");
            }
        }
    }
    mDisplay = dpy;
    if (!eglBindAPI(EGL_OPENGL_API)) throw noContext("EGL has no desktop OpenGL");
    // Surface type "any": the default (window) matches nothing without a display.
    const EGLint configAttribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE,
                                    EGL_DONT_CARE, EGL_NONE};
    EGLConfig config;
    EGLint configs = 0;
    if (!eglChooseConfig(dpy, configAttribs, &config, 1, &configs) || configs < 1) {
        throw noContext("no EGL config for OpenGL");
    }
    const EGLint contextAttribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                     3,
                                     EGL_CONTEXT_MINOR_VERSION,
                                     3,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                     EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                     EGL_NONE};
    EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, contextAttribs);
    if (ctx == EGL_NO_CONTEXT) throw noContext("eglCreateContext failed for OpenGL 3.3 core");
    mContext = ctx;
    if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
        throw noContext("the driver cannot make a context current without a surface");
    }
    mDescription = "EGL " + platform + ": " +
                   reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ", OpenGL " +
                   reinterpret_cast<const char*>(glGetString(GL_VERSION));
}

HeadlessContext::~HeadlessContext() {
    if (mDisplay) {
        eglMakeCurrent(mDisplay, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (mContext) eglDestroyContext(mDisplay, mContext);
        eglTerminate(mDisplay);
    }
}

}  // namespace vdbhatch::view
