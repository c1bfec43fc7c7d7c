// SPDX-License-Identifier: Apache-2.0
/// @file Estimate.h
/// @brief Up-front estimate of a scene's active cells and memory, and the limits that refuse it.
///
/// The estimate counts the liquid and its bands, never the domain box (which may be huge and
/// empty): interior cells from each shape's volume, band cells from its surface area; and the
/// SPH particles a scene seeds and emits.
#pragma once

#include <spindrift/Scene.h>

#include <cstdint>

namespace spindrift {

struct CellEstimate {
    double liquidCells = 0;   ///< cells inside the initial liquid (pressure unknowns)
    double bandCells = 0;     ///< level-set and velocity-extrapolation band around it
    double colliderCells = 0; ///< collider narrow band
    double domainCells = 0;   ///< the full box, for information only
    double sphParticles = 0;  ///< SPH particles at the most: initial ones plus all sources emit
    double sphCells = 0;      ///< cells their kernels reach (their volume at n_t, doubled)
    double memoryMB = 0;      ///< estimated peak memory
    double activeCells() const { return liquidCells + bandCells + colliderCells + sphCells; }
};

/// Estimate @a scene (VDB assets are inspected, not loaded). Throws InputError for bad assets.
CellEstimate estimateScene(const Scene& scene);

/// Default --max-cells.
constexpr double kDefaultMaxCells = 6.0e7;

/// Throw InputError if @a e exceeds @a maxCells or @a maxMemoryMB (0: 80 % of physical memory).
void checkLimits(const CellEstimate& e, double maxCells, double maxMemoryMB = 0);

} // namespace spindrift
