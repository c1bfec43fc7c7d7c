// SPDX-License-Identifier: Apache-2.0
#include "core/Measures.h"

#include <openvdb/tools/SignedFloodFill.h>

#include <algorithm>
#include <cmath>

namespace spindrift {

using namespace openvdb;

double surfaceHeight(const SimState& s, int i, int k)
{
    auto acc = s.surface->getConstAccessor();
    const double dx = s.voxelSize();
    for (int j = s.cells.y() - 1; j > 0; --j) {
        const float hi = acc.getValue(Coord(i, j, k));
        const float lo = acc.getValue(Coord(i, j - 1, k));
        if (lo < 0 && hi >= 0) return (j - 1 + 0.5 + lo / (lo - hi)) * dx;
    }
    return acc.getValue(Coord(i, 0, k)) < 0 ? s.cells.y() * dx : 0.0;
}

double frontPosition(const SimState& s)
{
    auto phi = s.surface->getConstAccessor();
    const double dx = s.voxelSize();
    double front = 0;
    for (int k = 0; k < s.cells.z(); ++k)
        for (int i = 0; i < s.cells.x() - 1; ++i) {
            const float a = phi.getValue(Coord(i, 0, k));
            const float b = phi.getValue(Coord(i + 1, 0, k));
            if (a < 0 && b >= 0) front = std::max(front, (i + 0.5 + a / (a - b)) * dx);
        }
    return front;
}

void setSurfaceFromHeight(SimState& s, const std::function<double(double)>& height)
{
    const double dx = s.voxelSize();
    auto grid = FloatGrid::create(s.surface->background());
    grid->setTransform(s.xform->copy());
    grid->setGridClass(GRID_LEVEL_SET);
    grid->setName("surface");
    auto acc = grid->getAccessor();
    const float bg = grid->background();
    for (int i = -1; i <= s.cells.x(); ++i)
        for (int k = -1; k <= s.cells.z(); ++k)
            for (int j = -1; j <= s.cells.y(); ++j) {
                const float d = float((j + 0.5) * dx - height((i + 0.5) * dx));
                if (std::abs(d) < bg) acc.setValue(Coord(i, j, k), d);
                else if (d < 0) acc.setValueOff(Coord(i, j, k), -bg);
            }
    tools::signedFloodFill(grid->tree());
    s.surface = grid;
}

CoreDensity coreDensity(const SimState& s, double nTarget, const Vec3d& centre, double radiusCells)
{
    CoreDensity d;
    if (!s.sph.weight) return d;
    const Vec3d c = s.xform->worldToIndex(centre);
    double sum = 0;
    for (auto it = s.sph.weight->cbeginValueOn(); it; ++it)
        if ((it.getCoord().asVec3d() - c).length() <= radiusCells) {
            sum += *it;
            ++d.cells;
        }
    if (d.cells) d.ratio = sum / d.cells / nTarget;
    return d;
}

} // namespace spindrift
