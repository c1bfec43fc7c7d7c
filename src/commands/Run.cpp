// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Run.h>

#include <spindrift/Cache.h>
#include <spindrift/Report.h>

#include <chrono>
#include <filesystem>

namespace spindrift {

namespace fs = std::filesystem;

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
    RunReport report(scene, scene.output.dir, options.resume ? done : -1);
    result.firstFrame = done + 1;
    result.lastFrame = done;

    auto interrupted = [&] { return options.interrupt && options.interrupt->load(); };
    double secondsPerFrame = 0;
    for (int frame = done + 1; frame <= scene.time.frames; ++frame) {
        auto onSubstep = [&](int substep) {
            if (options.onProgress)
                options.onProgress(frame, scene.time.frames, substep, secondsPerFrame);
        };
        if (options.onProgress) options.onProgress(frame, scene.time.frames, 0, secondsPerFrame);
        FrameStats stats = sim->advanceFrame(interrupted, onSubstep);
        // The frame is complete: publish it, then the checkpoint that lets a resume skip it.
        writeFrame(scene, sim->state(), scene.output.dir);
        writeCheckpoint(scene, sim->state(), scene.output.dir);
        report.addFrame(stats);
        report.write();
        result.lastFrame = frame;
        const int computed = frame - done;
        secondsPerFrame += (stats.wallSeconds - secondsPerFrame) / computed;
        if (options.onFrame) options.onFrame(stats, framePath(scene.output.dir, scene.name, frame));
    }
    return result;
}

} // namespace spindrift
