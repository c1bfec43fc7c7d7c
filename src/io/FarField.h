// SPDX-License-Identifier: Apache-2.0
/// @file FarField.h
/// @brief output.far_field: the ocean's analytic sea around the simulated window, and the mask
/// a renderer blends the two with (Houdini's ocean evaluate and its masks do the same).
///
/// `ocean` is a narrow-band level set (3 voxels each side, inside tiles below to the floor) of the
/// sea of the first ocean in liquid.initial at the frame's time, over the window grown by
/// `extent` on x and z. It covers the window too (a hole there would give the sheet walls down
/// its edges): inside, it is the sea the boundary layers relax the simulated surface toward, so
/// the two agree at the window's sides, and `window_mask` says which to show:
/// mask * surface + (1 - mask) * ocean. The mask is a fog volume over the window, 1 - w with w
/// the layers' relaxation weight (core/RelaxationZone.h): 1 in the working zone, falling to 0 at
/// a layered side (and ending at 1 at a side without a layer). Both use the far field's voxel
/// size, cell centres at window.min + (ijk + 0.5) voxel_size, like the simulation's grids.
#pragma once

#include "core/Window.h"

namespace spindrift {

/// The far field's level set `ocean` at time @a t. Needs an ocean in liquid.initial.
openvdb::FloatGrid::Ptr farFieldOcean(const Scene& scene, const Window& window, double t);
/// Whether world (x, z) lies in the window's working zone (the mask is 1: the simulation's).
bool inWorkingZone(const Scene& scene, const Window& window, double x, double z);
/// The fog `window_mask`.
openvdb::FloatGrid::Ptr windowMask(const Scene& scene, const Window& window);

} // namespace spindrift
