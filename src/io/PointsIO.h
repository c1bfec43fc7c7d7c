// SPDX-License-Identifier: Apache-2.0
/// @file PointsIO.h
/// @brief ParticleSet <-> VDB points grids (attributes P, v, pscale, id, age; `kind` in checkpoints).
#pragma once

#include <spindrift/Particles.h>

#include <openvdb/points/PointDataGrid.h>

#include <functional>
#include <string>

namespace spindrift {

/// A points grid of the particles accepted by @a filter, with P, v, pscale (radius) and id
/// (int64); @a withAge adds `age` (float, s); @a withKind adds `kind` (int32) and `age` for
/// checkpoints, whose positions are stored exactly (caches: 16-bit fixed point in the voxel).
openvdb::points::PointDataGrid::Ptr toPointsGrid(const ParticleSet& particles,
                                                 const openvdb::math::Transform& xform,
                                                 const std::string& name,
                                                 const std::function<bool(ParticleKind)>& filter,
                                                 bool withKind, bool withAge = false);

/// Read a grid written by toPointsGrid(withKind = true).
ParticleSet fromPointsGrid(const openvdb::points::PointDataGrid& grid);

} // namespace spindrift
