// SPDX-License-Identifier: Apache-2.0
/// @file Shapes.h
/// @brief Scene shapes (box, sphere, VDB asset, mesh) as narrow-band level sets in the sim transform.
#pragma once

#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>

#include <functional>
#include <vector>

namespace spindrift {

/// Narrow-band level set of one shape. Analytic shapes are rasterised block by block, skipping
/// blocks far from the surface, so the cost follows the surface area, not the box volume.
openvdb::FloatGrid::Ptr shapeToLevelSet(const ShapeSpec& shape,
                                        const openvdb::math::Transform& xform, float halfWidth);

/// Union of @a shapes (empty level set if there are none), optionally clipped to @a clip.
openvdb::FloatGrid::Ptr unionOfShapes(const std::vector<ShapeSpec>& shapes,
                                      const openvdb::math::Transform& xform, float halfWidth,
                                      const openvdb::BBoxd* clip = nullptr);

/// The signed distance (m) at a world point of the union of @a shapes, optionally clipped to
/// @a clip: exact for boxes, spheres and oceans, the shape's level set sampled trilinearly for
/// VDB and mesh assets. Where a crossing's place matters finer than the voxels' values give it.
std::function<double(const openvdb::Vec3d&)> unionDistance(const std::vector<ShapeSpec>& shapes,
                                                           const openvdb::math::Transform& xform,
                                                           float halfWidth,
                                                           const openvdb::BBoxd* clip = nullptr);

/// Narrow-band level set of an analytic signed distance @a sdf (world -> m) whose surface lies
/// within @a bounds, rasterised block by block as shapeToLevelSet does.
openvdb::FloatGrid::Ptr levelSetFromSdf(const std::function<double(const openvdb::Vec3d&)>& sdf,
                                        const openvdb::BBoxd& bounds,
                                        const openvdb::math::Transform& xform, float halfWidth);

/// Exact signed distance to an axis-aligned box (negative inside).
double boxSignedDistance(const openvdb::Vec3d& p, const openvdb::BBoxd& box);

} // namespace spindrift
