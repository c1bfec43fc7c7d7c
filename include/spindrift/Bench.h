// SPDX-License-Identifier: Apache-2.0
/// @file Bench.h
/// @brief `spindrift bench`: tables of this machine's measurements. First the peer comparison
/// (a closed 1 m tank's dam break at 64, 128 and 256 cells, each run as a whole process, side by
/// side with Mantaflow when MANTA names its executable, then stage by stage), the memory
/// bandwidth (STREAM triad) and the thread scaling; then seconds per frame with stage
/// breakdown, sparse scaling, the pressure CG's cost against the floor the bandwidth sets,
/// splash, deep water and SPH. Markdown, or one JSON object. Timings are measurements, never test assertions.
#pragma once

#include <cstdio>
#include <string>

namespace spindrift {

struct BenchOptions {
    bool quick = false; ///< 64-cell cases only, fewer frames (a few minutes)
    /// One JSON object on @a out at the end instead of markdown tables; progress on stderr.
    bool json = false;
    /// Also the paper's scale: scenes/ocean_lighthouse.json at its Fig. 6 grid's cell count
    /// (560 x 120 x 320), two-way spray, a few frames, each in its own process (an hour).
    bool full = false;
    std::string scenesDir; ///< where the shipped scenes are (for --full)
    /// Only the side-by-side table (--peers): Spindrift and, with MANTA set, Mantaflow in turn.
    bool peersOnly = false;
    int threads = 0; ///< --threads, passed on to the `spindrift run` children (0: all cores)
};

/// Run the benchmark cases and print their tables to @a out. Returns 0.
int runBenchmarks(const BenchOptions& options, std::FILE* out = stdout);

} // namespace spindrift
