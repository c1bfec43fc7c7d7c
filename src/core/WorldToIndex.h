// SPDX-License-Identifier: Apache-2.0
/// @file WorldToIndex.h
/// @brief Transform::worldToIndex without its virtual call, for the per-particle loops.
#pragma once

#include <openvdb/math/Maps.h>
#include <openvdb/math/Transform.h>

namespace spindrift {

/// Transform::worldToIndex(x) for one transform. Every grid here has a scale-and-translate map
/// (a voxel size and an offset): its applyInverseMap is called directly (inlined, the same
/// arithmetic, so the same bits); any other map goes through the transform's virtual call.
class WorldToIndex {
public:
    explicit WorldToIndex(const openvdb::math::Transform& xform)
        : mXform(&xform),
          mMap(dynamic_cast<const openvdb::math::ScaleTranslateMap*>(xform.baseMap().get()))
    {
    }
    openvdb::Vec3d operator()(const openvdb::Vec3d& world) const
    {
        return mMap ? mMap->openvdb::math::ScaleTranslateMap::applyInverseMap(world)
                    : mXform->worldToIndex(world);
    }
    /// Transform::worldToIndexCellCentered.
    openvdb::Coord cell(const openvdb::Vec3d& world) const
    {
        return openvdb::Coord::round((*this)(world));
    }

private:
    const openvdb::math::Transform* mXform;
    const openvdb::math::ScaleTranslateMap* mMap; ///< owned by the transform; null: another map
};

} // namespace spindrift
