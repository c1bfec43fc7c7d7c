// SPDX-License-Identifier: Apache-2.0
/// @file Fields.h
/// @brief Helpers shared by the stages for the state's grids (private to the library).
#pragma once

#include <spindrift/SimState.h>

namespace spindrift {

/// Narrow-band half width of the liquid and collider level sets, in voxels.
constexpr float kLevelSetHalfWidth = 4.0f;

/// An empty MAC velocity grid (GRID_STAGGERED, contravariant) in @a xform.
openvdb::Vec3fGrid::Ptr makeVelocityGrid(const openvdb::math::Transform& xform);

/// Domain cells whose centre is inside the liquid (phi < 0), interior tiles voxelized.
openvdb::BoolTree::Ptr liquidCells(const openvdb::FloatGrid& surface, const openvdb::Coord& cells);

/// Make the velocity grid's active voxels the liquid cells dilated by @a bandCells, clipped to
/// the domain plus its + faces. New voxels start at zero; voxels that leave are dropped.
void fitVelocityTopology(SimState& state, int bandCells);

/// Width (cells) of the band of air velocities the next advection reads: ceil(cfl) + 2 unless
/// the scene sets solver.extrapolation_cells.
int extrapolationCells(const Scene& scene);

/// Largest |u| component magnitude over the active faces (m/s).
double maxVelocity(const openvdb::Vec3fGrid& velocity);

/// True if any active value is NaN or infinite.
bool hasNonFinite(const openvdb::FloatGrid& grid);
bool hasNonFinite(const openvdb::Vec3fGrid& grid);

} // namespace spindrift
