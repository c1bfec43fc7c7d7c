// SPDX-License-Identifier: Apache-2.0
/// @file SolidExtension.h
/// @brief The liquid's phi inside a collider: the liquid's field beside it, continued linearly.
#pragma once

#include <openvdb/openvdb.h>

namespace spindrift {

/// Give the band voxels of level set @a phi inside the colliders' level set @a solid the liquid's
/// field beside them, continued linearly along the collider's normal (see SolidExtension.cpp).
/// Voxels less than @a onFace cells outside the solid count as inside it.
void extendIntoSolid(openvdb::FloatTree& phi, const openvdb::FloatTree& solid, double dx,
                     double onFace = 0.0);

} // namespace spindrift
