// SPDX-License-Identifier: Apache-2.0
/// @file SprayPost.h
/// @brief `spindrift spray CACHE_DIR SCENE.json`: one-way spray over a finished cache.
///
/// Each frame's `surface` and `vel_mac` (or, without it, the cell-centred `vel` averaged onto the
/// faces) are the liquid for that frame's spray pass, the same pass the in-run one-way coupling
/// runs; the spray is seeded from the scene's spray sources and initial particles and from where
/// the surface is fast and thin (spray.surface_emission, on unless the scene turns it off).
#pragma once

#include <spindrift/Scene.h>

#include <atomic>
#include <functional>
#include <string>

namespace spindrift {

struct SprayPostOptions {
    std::string cacheDir;  ///< where `<name>.<FFFF>.vdb` are
    std::string outDir;    ///< default: cacheDir; files `<name>_spray.<FFFF>.vdb`
    const std::atomic<bool>* interrupt = nullptr;
    /// Called per frame written: (frame, last frame in the cache, spray particles, file).
    std::function<void(int, int, size_t, const std::string&)> onFrame;
};

struct SprayPostResult {
    std::string outDir;
    int frames = 0;
};

/// Throws InputError for a missing cache or a frame without the grids it needs, SimulationError
/// if the spray fails, Interrupted when asked to stop (finished frames stay).
SprayPostResult runSprayPost(const Scene& scene, const SprayPostOptions& options);

/// The scene the post-process runs: one-way coupling, surface emission on unless the scene set it.
Scene sprayPostScene(const Scene& scene);

} // namespace spindrift
