// SPDX-License-Identifier: Apache-2.0
/// @file Run.h
/// @brief A whole run: frames advanced, cached, checkpointed and reported; resumable.
#pragma once

#include <spindrift/Simulation.h>

#include <atomic>
#include <functional>
#include <string>

namespace spindrift {

struct RunOptions {
    std::string outDir;           ///< overrides scene.output.dir when non-empty
    int frames = 0;               ///< overrides scene.time.frames when > 0
    bool resume = false;          ///< continue from DIR/checkpoint.vdb
    const std::atomic<bool>* interrupt = nullptr; ///< polled between substeps
    /// Progress callback: (frame being computed, the run's last frame, substep, seconds per frame
    /// so far), frames on the one clock (Simulation.h's cacheFrame).
    std::function<void(int, int, int, double)> onProgress;
    /// Called once per finished frame with its stats and file, once the frame's files are in
    /// place: from the thread that writes them, never at the same time as onProgress.
    std::function<void(const FrameStats&, const std::string&)> onFrame;
};

struct RunResult {
    std::string outDir;
    /// Frames on the one clock (Simulation.h's cacheFrame; frame 1 is the start state).
    int firstFrame = 1;  ///< first frame written by this run (after a resume: the next one)
    int lastFrame = 0;   ///< last frame written
    /// output.preview: DIR/preview/contact_sheet.png of the run's previews ("" without them).
    std::string contactSheet;
};

/// Run @a scene. Throws InputError (bad input, e.g. no checkpoint to resume), SimulationError
/// (the run failed; finished frames stay intact) or Interrupted (frame in progress discarded).
RunResult runScene(const Scene& scene, const RunOptions& options);

} // namespace spindrift
