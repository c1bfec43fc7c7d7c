// SPDX-License-Identifier: Apache-2.0
/// @file Fields.h
/// @brief Helpers shared by the stages for the state's grids (private to the library).
#pragma once

#include <spindrift/SimState.h>

#include <openvdb/tools/Interpolation.h>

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

/// The 4^3 sub-sample points of cell @a ijk (index space), for volume fractions.
constexpr int kSubSamplesPerAxis = 4;
constexpr int kSubSamples = kSubSamplesPerAxis * kSubSamplesPerAxis * kSubSamplesPerAxis;
template<typename F>
void forEachSubSample(const openvdb::Coord& ijk, F&& f)
{
    constexpr int n = kSubSamplesPerAxis;
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b)
            for (int c = 0; c < n; ++c)
                f(ijk.asVec3d() + (openvdb::Vec3d(a, b, c) + 0.5) / n - 0.5);
}

/// Fraction of cell @a ijk where the trilinear interpolant of phi is negative, from 4^3
/// sub-samples when the interface may cross the cell (|phi| < dx), else 0 or 1. Unlike the
/// smeared Heaviside clamp(1/2 - phi/dx) it stays right for sheets thinner than a cell, whose
/// phi never reaches -dx/2 (the smeared form counts them as half a cell thick).
template<typename AccessorT>
double cellLiquidFraction(AccessorT& phi, const openvdb::Coord& ijk, double dx)
{
    const float centre = phi.getValue(ijk);
    if (centre >= dx) return 0.0;
    if (centre <= -dx) return 1.0;
    int wet = 0;
    forEachSubSample(ijk, [&](const openvdb::Vec3d& x) {
        wet += openvdb::tools::BoxSampler::sample(phi, x) < 0;
    });
    return double(wet) / kSubSamples;
}

/// Largest |u| component magnitude over the active faces (m/s).
double maxVelocity(const openvdb::Vec3fGrid& velocity);

/// True if any active value is NaN or infinite.
bool hasNonFinite(const openvdb::FloatGrid& grid);
bool hasNonFinite(const openvdb::Vec3fGrid& grid);

} // namespace spindrift
