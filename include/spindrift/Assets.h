// SPDX-License-Identifier: Apache-2.0
/// @file Assets.h
/// @brief Production VDB assets: inspection (for `check`) and loading into the sim transform.
#pragma once

#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>

namespace spindrift {

struct AssetInfo {
    std::string gridClass;         ///< "level set", "fog volume", ...
    openvdb::Index64 activeVoxels = 0;
    double voxelSize = 0;          ///< the asset's own voxel size (m)
    openvdb::BBoxd worldBounds;    ///< world bounds of the active voxels
};

/// Open @a shape's file and check its grid exists and is a float level set or fog volume.
/// Throws InputError naming @a shape.jsonPath and the file.
AssetInfo inspectAsset(const ShapeSpec& shape);

/// Load @a shape's grid as a level set resampled into @a xform with a band of @a halfWidth voxels.
/// Fog volumes are converted at iso 0.5. Throws InputError as inspectAsset does.
openvdb::FloatGrid::Ptr loadLevelSetAsset(const ShapeSpec& shape,
                                          const openvdb::math::Transform& xform, float halfWidth);

} // namespace spindrift
