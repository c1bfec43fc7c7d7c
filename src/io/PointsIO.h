// SPDX-License-Identifier: Apache-2.0
/// @file PointsIO.h
/// @brief ParticleSet <-> VDB points grids (attributes P, v, pscale, id; `kind` in checkpoints).
#pragma once

#include <spindrift/Particles.h>

#include <openvdb/points/PointDataGrid.h>

#include <functional>
#include <string>

namespace spindrift {

/// A points grid of the particles accepted by @a filter, with P, v, pscale (radius) and id
/// (int64); @a withKind adds `kind` (int32) for checkpoints.
openvdb::points::PointDataGrid::Ptr toPointsGrid(const ParticleSet& particles,
                                                 const openvdb::math::Transform& xform,
                                                 const std::string& name,
                                                 const std::function<bool(ParticleKind)>& filter,
                                                 bool withKind);

/// Read a grid written by toPointsGrid(withKind = true).
ParticleSet fromPointsGrid(const openvdb::points::PointDataGrid& grid);

} // namespace spindrift
