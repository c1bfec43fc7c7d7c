// SPDX-License-Identifier: Apache-2.0
/// @file Normalize.h
/// @brief `normalizeLevelSet`: LevelSetTracker::normalize() (its defaults: HJWENO5 gradient,
/// forward Euler, LEVEL_SET_HALF_WIDTH iterations of the |grad phi| = 1 PDE), with each leaf's
/// 19-point stencils read from a dense copy of the leaf and a 3-voxel halo instead of an
/// accessor walk per stencil value. Bitwise the tracker's values.
#pragma once

#include <openvdb/Grid.h>
#include <openvdb/openvdb.h>

namespace spindrift {

/// Reinitialise the active values of level set @a phi in place by @a iterations steps of
/// LevelSetTracker's normalisation PDE (dt = 0.3 dx each); inactive values are read, never
/// changed. Given @a region, only the leaves whose origin it holds active are changed; given
/// @a held, the voxels it holds active keep their values (the liquid's field continued into a
/// collider, which the iterations read but do not own: core/SolidExtension.h).
void normalizeLevelSet(openvdb::FloatGrid& phi,
                       int iterations = int(openvdb::LEVEL_SET_HALF_WIDTH),
                       const openvdb::BoolTree* region = nullptr,
                       const openvdb::BoolTree* held = nullptr);

} // namespace spindrift
