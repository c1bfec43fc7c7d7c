// SPDX-License-Identifier: Apache-2.0
/// @file Assets.h
/// @brief Production assets (VDB grids, OBJ/PLY meshes): inspection (for `check`) and loading
/// into the sim transform.
#pragma once

#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>

#include <vector>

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

/// A triangle mesh from an OBJ or PLY file (read with Assimp), welded by position.
struct MeshData {
    std::vector<openvdb::Vec3s> points;     ///< world positions (m)
    std::vector<openvdb::Vec3I> triangles;
    bool closed = false; ///< every edge is shared by exactly two triangles
};

/// Read @a shape.file. Throws InputError naming @a shape.jsonPath and the file if it cannot be
/// read or holds no triangles.
MeshData readMesh(const ShapeSpec& shape);

/// Bounds, area and closedness of a mesh asset, for `check`.
AssetInfo inspectMesh(const ShapeSpec& shape, double* area = nullptr);

/// A mesh shape as a level set in @a xform (OpenVDB's mesh-to-volume). A closed mesh's inside
/// comes from the flood fill of mesh-to-volume, independent of the triangles' winding. An open
/// mesh is a shell of @a shape.thickness around the surface (from the unsigned distance) or,
/// with "open": "refuse", an InputError; never a guessed inside.
openvdb::FloatGrid::Ptr loadMeshLevelSet(const ShapeSpec& shape,
                                         const openvdb::math::Transform& xform, float halfWidth);

} // namespace spindrift
