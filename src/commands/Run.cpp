// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Run.h>

#include <spindrift/Cache.h>
#include <spindrift/Render.h>
#include <spindrift/Report.h>

#include "core/Window.h"
#include "io/FrameWriter.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>

namespace spindrift {

namespace fs = std::filesystem;

namespace {

/// The preview camera: one for the whole run, so the previews read as motion; it looks 25
/// degrees down, turned 30 degrees toward +x, at the domain's centre, from where the domain's
/// bounding sphere fills the view. With domain.follow the camera moves with the window by
/// @a offset (m), the window's displacement from the scene's domain.
RenderCamera previewCamera(const DomainSpec& d, const OutputSpec& out, const Vec3& offset)
{
    RenderCamera cam;
    cam.given = true;
    if (out.previewCameraGiven) {
        cam.fovDegrees = out.previewFov;
        for (int a = 0; a < 3; ++a) {
            cam.eye[a] = out.previewEye[a] + offset[a];
            cam.target[a] = out.previewTarget[a] + offset[a];
        }
        return cam;
    }
    cam.fovDegrees = 40;
    double centre[3], radius = 0;
    for (int a = 0; a < 3; ++a) {
        centre[a] = 0.5 * (d.min[a] + d.max[a]);
        radius += 0.25 * (d.max[a] - d.min[a]) * (d.max[a] - d.min[a]);
    }
    radius = std::sqrt(radius);
    const double pitch = 25 * M_PI / 180, yaw = 30 * M_PI / 180;
    // The vertical field of view (16:9) is the tighter one.
    const double halfFov = std::atan(std::tan(0.5 * cam.fovDegrees * M_PI / 180) * 9.0 / 16.0);
    const double dist = radius / std::sin(halfFov);
    const double dir[3] = {std::sin(yaw) * std::cos(pitch), std::sin(pitch),
                           std::cos(yaw) * std::cos(pitch)};
    for (int a = 0; a < 3; ++a) {
        cam.target[a] = centre[a] + offset[a];
        cam.eye[a] = centre[a] + dist * dir[a] + offset[a];
    }
    return cam;
}

std::string previewPath(const Scene& scene, int frame)
{
    char name[64];
    std::snprintf(name, sizeof name, ".%04d.png", frame);
    return (fs::path(scene.output.dir) / "preview" / (scene.name + name)).string();
}

} // namespace

RunResult runScene(const Scene& sceneIn, const RunOptions& options)
{
    Scene scene = sceneIn;
    if (!options.outDir.empty()) scene.output.dir = fs::absolute(options.outDir).lexically_normal();
    if (options.frames > 0) scene.time.frames = options.frames;

    RunResult result;
    result.outDir = scene.output.dir;
    std::error_code ec;
    fs::create_directories(scene.output.dir, ec);
    if (ec || !fs::is_directory(scene.output.dir))
        throw InputError("output.dir: cannot create " + scene.output.dir + " (" + ec.message() + ")");
    removeStaleTemporaries(scene.output.dir);

    std::unique_ptr<Simulation> sim;
    if (options.resume) {
        sim = std::make_unique<Simulation>(scene, readCheckpoint(scene, scene.output.dir));
    } else {
        sim = std::make_unique<Simulation>(scene);
    }
    const int done = sim->state().frame;
    RunReport report(scene, scene.output.dir, options.resume ? cacheFrame(done) : -1);
    if (!options.resume) {
        // Parts under two cells thick are below the grid: say so, the run is not what the
        // scene's shapes say at this resolution.
        const double held = sim->state().initialVolumeHeld;
        if (held >= 0 && std::abs(held - 1) > 0.1) {
            char buf[300];
            std::snprintf(buf, sizeof(buf),
                          "liquid.initial: sampled at domain.voxel_size %g the level set held "
                          "%.0f %% of the shapes' volume (parts under two cells thick); its "
                          "surface was moved by up to half a cell to hold it",
                          scene.domain.voxelSize, 100 * held);
            report.addWarning(buf);
            std::fprintf(stderr, "spindrift: warning: %s\n", buf);
        }
    }
    // Frames on the one clock (Simulation.h): frame 1 is the start, frame F holds t = (F-1)/fps.
    const int lastFrame = cacheFrame(scene.time.frames);
    result.firstFrame = options.resume ? cacheFrame(done) + 1 : cacheFrame(0);
    result.lastFrame = options.resume ? cacheFrame(done) : 0;

    auto interrupted = [&] { return options.interrupt && options.interrupt->load(); };
    std::mutex callbacks; // the writer's onFrame and this thread's onProgress never overlap
    auto progress = [&](int frame, int substep, double secondsPerFrame) {
        if (!options.onProgress) return;
        std::lock_guard<std::mutex> lock(callbacks);
        options.onProgress(frame, lastFrame, substep, secondsPerFrame);
    };
    // Declared after everything its jobs use: on an error or an interrupt it is destroyed
    // first, and publishes the frame it holds before they go.
    FrameWriter writer;
    // The frame's files: the writer publishes the frame's cache, then the checkpoint that lets
    // a resume skip it, then its report entry, while the next frame runs.
    auto publish = [&](const FrameStats& stats) {
        // The frame before is written first: its copies and this frame's never live at once
        // (two checkpoints' markers were a fifth of peer64's peak). It was written while this
        // frame ran, so the wait is rarely any.
        writer.finish();
        const VdbFileCopy cache = copyFrame(scene, sim->state(), scene.output.dir);
        const VdbFileCopy checkpoint = copyCheckpoint(scene, sim->state(), scene.output.dir);
        if (scene.output.mesh != OutputSpec::Mesh::None)
            writeSurfaceMesh(scene, sim->state(), scene.output.dir);
        const Window window = windowOf(sim->state());
        const Vec3 offset{window.min[0] - scene.domain.min[0], 0, window.min[2] - scene.domain.min[2]};
        writer.submit([&, cache, checkpoint, stats, offset] {
            cache.write();
            checkpoint.write();
            if (scene.output.preview && scene.wantsChannel("surface"))
                renderFramePreview(cache.path(), previewPath(scene, stats.frame),
                                   previewCamera(scene.domain, scene.output, offset), 480, 270);
            report.addFrame(stats);
            report.write();
            if (options.onFrame) {
                std::lock_guard<std::mutex> lock(callbacks);
                options.onFrame(stats, cache.path());
            }
        });
        result.lastFrame = stats.frame;
    };
    if (!options.resume) publish(sim->currentStats()); // frame 1: the start, t = 0
    double secondsPerFrame = 0;
    for (int k = done + 1; k <= scene.time.frames; ++k) {
        const int frame = cacheFrame(k);
        progress(frame, 0, secondsPerFrame);
        const FrameStats stats = sim->advanceFrame(
            interrupted, [&](int substep) { progress(frame, substep, secondsPerFrame); });
        publish(stats);
        const int computed = k - done;
        secondsPerFrame += (stats.wallSeconds - secondsPerFrame) / computed;
    }
    writer.finish();
    if (scene.output.preview && scene.wantsChannel("surface") && result.lastFrame > 0) {
        std::vector<std::string> previews;
        for (int frame = 1; frame <= result.lastFrame; ++frame)
            if (fs::exists(previewPath(scene, frame))) previews.push_back(previewPath(scene, frame));
        if (!previews.empty()) {
            result.contactSheet =
                (fs::path(scene.output.dir) / "preview" / "contact_sheet.png").string();
            writeContactSheet(previews, result.contactSheet);
        }
    }
    return result;
}

} // namespace spindrift
