// SPDX-License-Identifier: Apache-2.0
/// @file Bench.h
/// @brief `spindrift bench`: seconds per frame with stage breakdown, sparse scaling and CG cost,
/// printed as tables. Timings are measurements of this machine, never test assertions.
#pragma once

#include <cstdio>

namespace spindrift {

struct BenchOptions {
    bool quick = false; ///< 64-cell cases only (a minute or two)
};

/// Run the benchmark cases and print their tables to @a out. Returns 0.
int runBenchmarks(const BenchOptions& options, std::FILE* out = stdout);

} // namespace spindrift
