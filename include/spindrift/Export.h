// SPDX-License-Identifier: Apache-2.0
/// @file Export.h
/// @brief `spindrift export CACHE_DIR --points ply`: a cache's particles in a form other
/// applications read (Blender has no reader for VDB points).
///
/// For every frame F and every points grid G in it (spray, foam, bubbles, mist, and the
/// post-processed spray of `spindrift spray`), `OUT/<name>_<G>.<FFFF>.ply`: binary little-endian
/// PLY, one vertex per particle with `float x y z` (world, m), `float pscale` (radius, m),
/// `float vx vy vz` (m/s), `int id` and `float age` (s). A group empty in a frame still gets
/// its file, so every sequence is complete.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace spindrift {

struct ExportOptions {
    std::string cacheDir;      ///< holds `<name>.<FFFF>.vdb`
    std::string outDir;        ///< default: CACHE_DIR/points
    std::string points = "ply";
    int first = 0, last = 0;   ///< frames; 0 = from the first / to the last cached
    /// Called after each frame: (index among the exported frames from 1, their count, frame).
    std::function<void(int index, int total, int frame)> onFrame;
    const std::atomic<bool>* interrupt = nullptr;
};

struct ExportResult {
    std::string outDir;
    std::string name;                ///< the cache's `<name>`
    int frames = 0;                  ///< frames exported
    std::vector<std::string> groups; ///< points grids found, in name order
    uint64_t particles = 0;          ///< over all files
};

/// Throws InputError for a missing folder, no frames (in the range), an unknown format, a
/// file that cannot be read or an id beyond a PLY int; Interrupted when asked to stop
/// (finished files stay).
ExportResult runExport(const ExportOptions& options);

} // namespace spindrift
