// SPDX-License-Identifier: Apache-2.0
/// @file PhysicsUtil.h
/// @brief Measurements on a simulation state for the validation tests.
#pragma once

#include <spindrift/Simulation.h>

#include "core/Measures.h"

#include <algorithm>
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

/// Largest |u| component over every active face, liquid and air band alike (the cached `vel`
/// that renderers read is made of both).
inline double maxFaceSpeed(const SimState& s)
{
    double m = 0;
    for (auto it = s.velocity->cbeginValueOn(); it; ++it)
        for (int a = 0; a < 3; ++a) m = std::max(m, double(std::abs((*it)[a])));
    return m;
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

} // namespace spindrift::test
