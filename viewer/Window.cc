// The interactive viewer: a GLFW window, mouse orbit/pan/zoom, a Dear ImGui panel, and
// run-time re-seeding and re-tracing in a background thread when the iso-value or density
// changes (the paper's run-time seeding): a newer change cancels an older one and the window
// keeps drawing the old strokes until the new ones are ready.
#include "Gl.h"  // before GLFW, which must not pull in the legacy GL header
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>
#include <openvdb/tools/Statistics.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/Memory.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "ViewOptions.h"

namespace vdbhatch::view {

namespace {

/// Re-traces in the background. Each request bumps a generation; tracing checks it through the
/// progress callback and gives up as soon as a newer request exists.
class Retracer {
public:
    Retracer(const Volume& volume, const ViewOptions& options)
        : mVolume(volume), mOptions(options) {
        mThread = std::thread([this] {
            // The hierarchy does not depend on the iso-value: built once, in the background,
            // under the memory limit as tracing is. Refused, the volume is shown without strokes.
            try {
                mHierarchy = StatisticsHierarchy::build(mVolume, statisticsKernel(mVolume),
                                                        mOptions.memory.bytes());
            } catch (const std::exception& e) {
                std::cerr << "vdb_hatch_view: no strokes: " << e.what() << "\n";
                return;
            }
            loop();
        });
    }
    ~Retracer() {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mQuit = true;
            ++mGeneration;
        }
        mWake.notify_all();
        mThread.join();
    }

    void request(double iso, double density) {
        {
            std::lock_guard<std::mutex> lock(mMutex);
            mIso = iso;
            mDensity = density;
            ++mGeneration;
        }
        mWake.notify_all();
    }

    /// The newest finished strokes, once.
    std::optional<StrokeSet> take(double& seconds) {
        std::lock_guard<std::mutex> lock(mMutex);
        std::optional<StrokeSet> r = std::move(mReady);
        mReady.reset();
        seconds = mSeconds;
        return r;
    }
    bool busy() const { return mBusy; }

private:
    struct Cancelled {};

    void loop() {
        std::uint64_t done = 0;
        for (;;) {
            double iso, density;
            std::uint64_t gen;
            {
                std::unique_lock<std::mutex> lock(mMutex);
                mWake.wait(lock, [&] { return mQuit || mGeneration != done; });
                if (mQuit) return;
                gen = done = mGeneration;
                iso = mIso;
                density = mDensity;
            }
            mBusy = true;
            const auto t0 = std::chrono::steady_clock::now();
            try {
                ViewOptions o = mOptions;
                o.density = density;
                const HatchOptions options = hatchOptionsFor(mVolume, o);
                // The field's blocks depend on neither iso nor light: kept from trace to trace
                // (up to a bound, so a long session does not grow without end).
                if (!mCache || !(mCache->kernel() == options.kernel) ||
                    mCache->bytes() > kCacheBytes) {
                    mCache = std::make_unique<FieldCache>(mVolume, options.kernel,
                                                          CurvatureOptions::forVolume(mVolume));
                    mCache->setReusable(true);
                }
                StrokeSet set = hatchVolume(
                    mVolume, mHierarchy, iso, options, nullptr,
                    [&](HatchStage, double) {
                        if (mGeneration != gen) throw Cancelled{};
                    },
                    mCache.get());
                std::lock_guard<std::mutex> lock(mMutex);
                if (mGeneration == gen) {
                    mReady = std::move(set);
                    mSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                                   .count();
                }
            } catch (const Cancelled&) {
            } catch (const std::exception& e) {
                std::cerr << "vdb_hatch_view: tracing failed: " << e.what() << "\n";
            }
            mBusy = false;
        }
    }

    const Volume& mVolume;
    ViewOptions mOptions;
    StatisticsHierarchy mHierarchy;
    static constexpr std::size_t kCacheBytes = std::size_t(2) << 30;
    std::unique_ptr<FieldCache> mCache;  ///< only the tracing thread touches it
    std::mutex mMutex;
    std::condition_variable mWake;
    std::atomic<std::uint64_t> mGeneration{0};
    double mIso = 0.0, mDensity = 0.1, mSeconds = 0.0;
    bool mQuit = false;
    std::atomic<bool> mBusy{false};
    std::optional<StrokeSet> mReady;
    std::thread mThread;
};

/// @a degrees in (-180, 180], so that angles dragged round and round stay readable.
double wrapDegrees(double degrees) {
    const double d = std::remainder(degrees, 360.0);
    return d == -180.0 ? 180.0 : d;
}

/// The iso-value as text that reads back as exactly the value traced at.
std::string formatIso(float iso) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof(buf), double(iso));
    return std::string(buf, r.ptr);
}

struct Mouse {
    bool orbit = false, pan = false;
    double x = 0, y = 0;
};

}  // namespace

int runWindow(const ViewOptions& o) {
    int w = 0, h = 0;
    parseImageSize(o.size, w, h);
    const std::size_t gpuBytes = parseByteSize(o.gpuMemory);
    const Volume volume = loadVolume(o.volume, loadOptionsFor(o));
    double iso = defaultIso(volume, o.iso);
    const auto range = openvdb::tools::minMax(volume.grid->tree());
    if (!glfwInit()) {
        throw Error(ErrorKind::Internal,
                    "cannot open a window: no display (GLFW could not "
                    "initialise); use --render OUT.png for headless images");
    }
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    GLFWwindow* window =
        glfwCreateWindow(w, h, ("vdb_hatch_view: " + o.volume).c_str(), nullptr, nullptr);
    if (!window) {
        glfwTerminate();
        throw Error(ErrorKind::Internal, "cannot create an OpenGL 3.3 core window");
    }
    glfwMakeContextCurrent(window);
    glfwSwapInterval(1);
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui_ImplGlfw_InitForOpenGL(window, true);
    ImGui_ImplOpenGL3_Init("#version 330");
    int exitCode = 0;
    {
        Renderer renderer;
        StrokeSet shown;  // the strokes on screen, for line drawings of the view (key D)
        if (!o.noStrokes && !o.strokes.empty()) {
            shown = readStrokeFile(o.strokes);
            if (!o.force) checkTracedOn(shown, *volume.grid, o.strokes, o.volume);
        }
        const Volume rendered = renderedVolume(volume, o, shown);
        renderer.setVolume(rendered, iso, parseVolumeTexture(o.volumeTexture), gpuBytes);
        if (!o.quiet) {
            std::cerr << o.volume << ": " << renderer.brickInfo() << "; "
                      << reinterpret_cast<const char*>(glGetString(GL_RENDERER)) << "\n";
        }
        Retracer retracer(volume, o);
        // Suggestive contours depend on the view: found again for the camera at rest and the
        // strokes on screen (`contoursFor` names what they were last found for).
        bool suggestive = o.suggestive;
        std::string contoursFor;
        if (!o.noStrokes) {
            if (!o.strokes.empty()) {
                renderer.setStrokes(shown);
            } else {
                retracer.request(iso, o.density);
            }
        }
        const Framing framing = parseFraming(o.camera.frame);
        Camera camera = aimCamera(*volume.grid, iso, o.camera.request());
        const Camera home = camera;
        int modeIndex = int(parseMode(o.mode));
        RenderSettings settings = renderSettingsFor(o);
        float isoUi = float(iso), density = float(o.density), lastTrace = 0.f;
        int shots = 0, drawings = 0;
        Mouse mouse;
        glfwSetWindowUserPointer(window, &camera);
        glfwSetScrollCallback(window, [](GLFWwindow* win, double, double dy) {
            if (ImGui::GetIO().WantCaptureMouse) return;
            auto* c = static_cast<Camera*>(glfwGetWindowUserPointer(win));
            c->zoom = std::clamp(c->zoom * std::pow(1.1, dy), 0.05, 50.0);
        });
        int frames = 0;
        bool strokesIn = o.noStrokes || !o.strokes.empty();
        while (!glfwWindowShouldClose(window)) {
            glfwPollEvents();
            double seconds = 0.0;
            if (auto ready = retracer.take(seconds)) {
                shown = std::move(*ready);
                renderer.setStrokes(shown);
                contoursFor.clear();
                lastTrace = float(seconds);
                strokesIn = true;
            }
            if (o.windowFrames > 0 && strokesIn && frames++ >= o.windowFrames) {
                glfwSetWindowShouldClose(window, 1);
            }
            ImGuiIO& io = ImGui::GetIO();
            double mx, my;
            glfwGetCursorPos(window, &mx, &my);
            if (!io.WantCaptureMouse) {
                const bool left = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
                const bool right =
                    glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
                if (left && mouse.orbit) {
                    // Over the top the picture is upside down: the drag keeps its direction.
                    const double over = std::cos(glm::radians(camera.elevation)) < 0 ? -1 : 1;
                    camera.azimuth = wrapDegrees(camera.azimuth - over * 0.4 * (mx - mouse.x));
                    camera.elevation = wrapDegrees(camera.elevation + 0.4 * (my - mouse.y));
                }
                if (right && mouse.pan) {  // the picture follows the mouse
                    camera.pan.x -= (mx - mouse.x) / w;
                    camera.pan.y += (my - mouse.y) / h;
                }
                mouse.orbit = left;
                mouse.pan = right;
            }
            mouse.x = mx;
            mouse.y = my;
            if (!io.WantCaptureKeyboard) {
                if (ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape)))
                    glfwSetWindowShouldClose(window, 1);
                if (ImGui::IsKeyPressed('R')) camera = home;
                if (ImGui::IsKeyPressed('M')) {
                    modeIndex = (modeIndex + 1) % int(allModes().size());
                    const RenderSettings fresh = settingsFor(Mode(modeIndex));
                    settings.mode = fresh.mode;
                    settings.frontColor = fresh.frontColor;
                    settings.backColor = fresh.backColor;
                    settings.cull = fresh.cull;
                    settings.background = fresh.background;
                }
            }
            ImGui_ImplOpenGL3_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            ImGui::Begin("vdbhatch");
            if (ImGui::SliderFloat("iso-value", &isoUi, range.min(), range.max())) {
                renderer.setIso(isoUi);
                if (!o.noStrokes) retracer.request(isoUi, density);
            }
            if (ImGui::IsItemDeactivatedAfterEdit()) {
                // Framed again on the new surface once the slider is let go, as a headless
                // render with the new --iso frames it.
                camera = aimCamera(*volume.grid, isoUi, requestFor(camera, framing));
            }
            if (ImGui::SliderFloat("stroke density", &density, 0.01f, 1.0f, "%.2f")) {
                if (!o.noStrokes) retracer.request(isoUi, density);
            }
            const char* names[] = {"phong", "toon", "silhouette", "white", "dvr", "none"};
            if (ImGui::Combo("mode", &modeIndex, names, 6)) settings.mode = Mode(modeIndex);
            ImGui::Checkbox("strokes", &settings.strokes);
            ImGui::SameLine();
            ImGui::Checkbox("cross-hatches", &settings.crossHatches);
            ImGui::SameLine();
            ImGui::Checkbox("ridges, valleys", &settings.featureLines);
            if (ImGui::Checkbox("suggestive contours", &suggestive)) {
                if (!suggestive) renderer.setStrokes(shown);
                contoursFor.clear();
            }
            ImGui::SliderFloat("width", &settings.strokeWidth, 0.5f, 5.0f);
            ImGui::ColorEdit3("front", &settings.frontColor.x);
            ImGui::ColorEdit3("back", &settings.backColor.x);
            ImGui::SliderFloat3("light", &settings.light.x, -1.0f, 1.0f);
            ImGui::SliderFloat("toon threshold", &settings.toonThreshold, -1.0f, 1.0f);
            ImGui::SliderFloat("toon offset", &settings.toonOffset, -0.5f, 0.5f);
            ImGui::SliderFloat("silhouette", &settings.silhouetteThreshold, 0.0f, 0.5f);
            ImGui::SliderFloat("dvr opacity", &settings.dvrOpacity, 0.0f, 1.0f);
            ImGui::Text("%zu strokes drawn; %s%s", renderer.drawnStrokes(),
                        retracer.busy() ? "tracing..." : "traced in ",
                        retracer.busy() ? "" : (std::to_string(lastTrace) + " s").c_str());
            ImGui::Text("%.1f fps", io.Framerate);
            // The view as options, for a headless render or a drawing of the same picture.
            const std::string view =
                "--iso " + formatIso(isoUi) + " " + requestFor(camera, framing).arguments();
            ImGui::TextWrapped("%s", view.c_str());
            const bool moving = mouse.orbit || mouse.pan;
            if (suggestive && !moving && view != contoursFor) {
                renderer.setStrokes(
                    withSuggestiveContours(shown, volume, *rendered.grid, double(isoUi), camera));
                contoursFor = view;
            }
            if (ImGui::Button("copy view options") ||
                (ImGui::IsKeyPressed('C') && !io.WantCaptureKeyboard)) {
                ImGui::SetClipboardText(view.c_str());
            }
            ImGui::End();
            ImGui::Render();
            int fw, fh;
            glfwGetFramebufferSize(window, &fw, &fh);
            if (fw > 0 && fh > 0) {
                renderer.render(camera, settings, fw, fh, 0);
                if (ImGui::IsKeyPressed('S') && !io.WantCaptureKeyboard) {
                    Framebuffer fb(fw, fh);
                    renderer.render(camera, settings, fw, fh, fb.id());
                    char name[64];
                    std::snprintf(name, sizeof(name), "vdb_hatch_view_%03d.png", shots++);
                    writePng(name, fw, fh, fb.readRgb());
                    std::cerr << "screenshot: " << name << "\n";
                    glBindFramebuffer(GL_FRAMEBUFFER, 0);
                }
                if (ImGui::IsKeyPressed('D') && !io.WantCaptureKeyboard) {
                    char name[64];
                    std::snprintf(name, sizeof(name), "vdb_hatch_view_%03d.svg", drawings++);
                    const glm::vec3 l = settings.light;
                    try {
                        writeDrawingOfView(name, shown, volume, o.volume, camera, fw, fh,
                                           openvdb::Vec3d(l.x, l.y, l.z), settings.crossHatches,
                                           settings.featureLines);
                        std::cerr << "drawing: " << name << "\n";
                    } catch (const Error& e) {
                        std::cerr << "vdb_hatch_view: " << e.what() << "\n";  // the session goes on
                    }
                }
            }
            ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
            glfwSwapBuffers(window);
        }
    }
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(window);
    glfwTerminate();
    return exitCode;
}

}  // namespace vdbhatch::view
