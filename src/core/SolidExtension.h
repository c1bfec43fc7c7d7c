// SPDX-License-Identifier: Apache-2.0
/// @file SolidExtension.h
/// @brief The liquid's phi inside a collider: the liquid's field beside it, continued linearly.
#pragma once

#include <openvdb/openvdb.h>

namespace spindrift {

/// Give the band voxels of level set @a phi inside the colliders' level set @a solid the liquid's
/// field beside them, continued linearly along the collider's normal (see SolidExtension.cpp).
/// Voxels less than @a onFace cells outside the solid count as inside it. Given @a continued,
/// the voxels given a value are switched on in it (a solid voxel with no liquid band beside it
/// keeps its value and is not).
void extendIntoSolid(openvdb::FloatTree& phi, const openvdb::FloatTree& solid, double dx,
                     double onFace = 0.0, openvdb::BoolTree* continued = nullptr);

} // namespace spindrift
