// SPDX-License-Identifier: Apache-2.0
/// @file MeshOut.h
/// @brief A level set as a mesh file (output.mesh's PLY or OBJ), for the surface and the far field.
#pragma once

#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>

#include <functional>
#include <string>

namespace spindrift {

/// OpenVDB's volume-to-mesh of @a levelSet at 0 written to @a path (through a temporary): binary
/// PLY with @a velocity per vertex (`vx vy vz`, m/s), or OBJ (positions only). Given @a keep,
/// only the faces whose centroid it accepts (and their vertices) are written.
void writeLevelSetMesh(const openvdb::FloatGrid& levelSet, const std::string& path,
                       OutputSpec::Mesh format, const std::string& comment,
                       const std::function<openvdb::Vec3f(const openvdb::Vec3s&)>& velocity,
                       const std::function<bool(const openvdb::Vec3s&)>& keep = {});

} // namespace spindrift
