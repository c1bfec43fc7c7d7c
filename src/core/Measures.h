// SPDX-License-Identifier: Apache-2.0
/// @file Measures.h
/// @brief Measurements on a simulation state shared by `spindrift sweep` and the validation
/// tests: the free surface's height, the dam break's surge front, the SPH core density. One
/// definition, so the sweep's error is the tests' error.
#pragma once

#include <spindrift/SimState.h>

#include <functional>

namespace spindrift {

/// Height above domain.min of the free surface in cell column (i, k): the highest zero crossing
/// of phi, linear between cell centres.
double surfaceHeight(const SimState& s, int i, int k);

/// Distance of the surge front from the x- wall: the largest x of liquid in the floor cells.
double frontPosition(const SimState& s);

/// Replace the liquid with the region under y = height(x) (m above domain.min) as a narrow band
/// of vertical distances (|grad phi| ~ 1 for gentle slopes). Markers and the volume target are
/// left to the caller.
void setSurfaceFromHeight(SimState& s, const std::function<double(double)>& height);

/// Mean SPH weight over the cells within @a radiusCells of @a centre (world), over n_t.
struct CoreDensity {
    double ratio = 0; ///< mean W / n_t (0 if no cell)
    int cells = 0;    ///< cells averaged
};
CoreDensity coreDensity(const SimState& s, double nTarget, const openvdb::Vec3d& centre,
                        double radiusCells);

} // namespace spindrift
