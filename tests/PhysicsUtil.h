// SPDX-License-Identifier: Apache-2.0
/// @file PhysicsUtil.h
/// @brief Measurements on a simulation state for the validation tests.
#pragma once

#include <spindrift/Simulation.h>

#include <openvdb/tools/SignedFloodFill.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace spindrift::test {

/// Rows of a CSV file from tests/data (lines starting with '#' and the header are skipped).
inline std::vector<std::vector<double>> readCsv(const std::string& name)
{
    std::ifstream in(std::string(SPINDRIFT_SOURCE_DIR) + "/tests/data/" + name);
    std::vector<std::vector<double>> rows;
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        if (header) { header = false; continue; }
        std::vector<double> row;
        std::stringstream ss(line);
        std::string cell;
        while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
        rows.push_back(row);
    }
    return rows;
}

/// Linear interpolation in a table of (x, y) rows.
inline double interpolate(const std::vector<std::vector<double>>& rows, int xc, int yc, double x)
{
    for (size_t i = 1; i < rows.size(); ++i)
        if (x <= rows[i][xc]) {
            const double t = (x - rows[i - 1][xc]) / (rows[i][xc] - rows[i - 1][xc]);
            return rows[i - 1][yc] + t * (rows[i][yc] - rows[i - 1][yc]);
        }
    return rows.back()[yc];
}

/// Height (m above domain.min) of the free surface in cell column (i, k): the highest zero
/// crossing of phi, interpolated linearly between cell centres.
inline double surfaceHeight(const SimState& s, int i, int k)
{
    auto acc = s.surface->getConstAccessor();
    const double dx = s.voxelSize();
    for (int j = s.cells.y() - 1; j > 0; --j) {
        const float hi = acc.getValue(openvdb::Coord(i, j, k));
        const float lo = acc.getValue(openvdb::Coord(i, j - 1, k));
        if (lo < 0 && hi >= 0) return (j - 1 + 0.5 + lo / (lo - hi)) * dx;
    }
    return acc.getValue(openvdb::Coord(i, 0, k)) < 0 ? s.cells.y() * dx : 0.0;
}

/// Replace the liquid with the region below y = height(x) (heights in m above domain.min),
/// as a narrow band of vertical distances (|grad phi| ~ 1 for gentle slopes).
inline void setSurfaceFromHeight(SimState& s, const std::function<double(double)>& height)
{
    const double dx = s.voxelSize();
    auto grid = openvdb::FloatGrid::create(s.surface->background());
    grid->setTransform(s.xform->copy());
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName("surface");
    auto acc = grid->getAccessor();
    const float bg = grid->background();
    for (int i = -1; i <= s.cells.x(); ++i)
        for (int k = -1; k <= s.cells.z(); ++k)
            for (int j = -1; j <= s.cells.y(); ++j) {
                const double x = (i + 0.5) * dx, y = (j + 0.5) * dx;
                const float d = float(y - height(x));
                if (std::abs(d) < bg) acc.setValue(openvdb::Coord(i, j, k), d);
                else if (d < 0) acc.setValueOff(openvdb::Coord(i, j, k), -bg);
            }
    openvdb::tools::signedFloodFill(grid->tree());
    s.surface = grid;
}

} // namespace spindrift::test
