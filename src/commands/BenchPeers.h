// SPDX-License-Identifier: Apache-2.0
/// @file BenchPeers.h
/// @brief The bench's side-by-side table: the peer tank as whole processes, Spindrift and
/// Mantaflow in turn on this machine.
#pragma once

#include <spindrift/Bench.h>

#include "commands/BenchTable.h"

namespace spindrift::bench {

/// The peer cases (kPeerCases; --quick: peer64's first 8 frames) as `spindrift run` children
/// and, when the environment names Mantaflow (MANTA, its executable; MANTA_SCENE, its scene
/// script, by default tools/mantaflow_dam_break.py beside the build), as Mantaflow children,
/// alternating, two runs each: seconds per frame, substeps, the whole process's time and peak
/// memory, and the ratios. Without MANTA, Spindrift's rows alone, once, and the ratio columns
/// say what they need.
void benchSideBySide(Report& report, const BenchOptions& options);

} // namespace spindrift::bench
