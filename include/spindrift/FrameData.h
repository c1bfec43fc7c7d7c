// SPDX-License-Identifier: Apache-2.0
/// @file FrameData.h
/// @brief A cache frame's grids and points as plain arrays (no OpenVDB types): what scripts
/// (the Python module) and other programs read without OpenVDB's API.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace spindrift {

/// A float or vec3s grid over its active voxels' bounding box, dense, index order [i][j][k]
/// (k fastest), @a components values per voxel.
struct DenseGrid {
    std::string gridClass;          ///< "level set", "fog volume", "staggered", "unknown"
    std::array<int, 3> indexMin{};  ///< index of values[0]
    std::array<int, 3> dim{};       ///< voxels per axis (0 if the grid has no active voxel)
    int components = 1;             ///< 1 (float) or 3 (vec3s)
    double voxelSize = 0;
    std::array<double, 3> origin{}; ///< world position of voxel indexMin (its centre)
    std::vector<float> values;      ///< dim[0] * dim[1] * dim[2] * components
};

/// A points grid's particles (world positions, m; m/s; radius m; ids; age s).
struct PointColumns {
    std::vector<std::array<float, 3>> position, velocity;
    std::vector<float> pscale, age;
    std::vector<int64_t> id;
};

/// [(name, type)] of a VDB file's grids. InputError naming the file if it cannot be read.
std::vector<std::pair<std::string, std::string>> listGrids(const std::string& path);

/// Grid @a name of file @a path, dense. InputError naming the file and grid if it is missing, of
/// another type (points: readPoints) or unreadable.
DenseGrid readDenseGrid(const std::string& path, const std::string& name);

/// Points grid @a name of file @a path. InputError as readDenseGrid.
PointColumns readPoints(const std::string& path, const std::string& name);

} // namespace spindrift
