// SPDX-License-Identifier: Apache-2.0
#include "core/Approach.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace spindrift {

using namespace openvdb;

double approachStepLength(const SimState& s, const Scene& scene, double fraction, int reach)
{
    constexpr double kNone = std::numeric_limits<double>::infinity();
    if (!(fraction > 0)) return kNone;
    const double dx = s.voxelSize();
    const auto& g = scene.physics.gravity;
    bool wall[6];
    for (int i = 0; i < 6; ++i) wall[i] = scene.domain.boundary[i] == BoundaryType::Wall;
    tree::LeafManager<const FloatTree> leaves(s.surface->tree());
    return tbb::parallel_reduce(
        leaves.leafRange(), kNone,
        [&](const tree::LeafManager<const FloatTree>::LeafRange& r, double best) {
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            tree::ValueAccessor<const Vec3fTree> vel(s.velocity->tree());
            std::optional<tree::ValueAccessor<const FloatTree>> solid;
            if (s.collider) solid.emplace(s.collider->tree());
            const auto isSolid = [&](const Coord& c) { return solid && solid->getValue(c) < 0; };
            for (auto leaf = r.begin(); leaf; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it; ++it) {
                    // Liquid at its surface: a cell within a cell of it.
                    if (!(*it < 0) || *it < -float(dx)) continue;
                    const Coord& c = it.getCoord();
                    if (!s.inDomain(c) || isSolid(c)) continue;
                    for (int a = 0; a < 3; ++a)
                        for (int dir = -1; dir <= 1; dir += 2) {
                            // Across air (its neighbour that way) to a solid within reach.
                            int gap = 0;
                            bool hit = false;
                            for (int k = 1; k <= reach + 1; ++k) {
                                Coord n = c;
                                n[a] += dir * k;
                                if (n[a] < 0 || n[a] >= s.cells[a]) {
                                    hit = wall[2 * a + (dir > 0)];
                                    break;
                                }
                                if (isSolid(n)) {
                                    hit = true;
                                    break;
                                }
                                if (phi.getValue(n) < 0) break; // liquid meets liquid
                                ++gap;
                            }
                            if (!hit || gap == 0) continue; // no solid, or touching it
                            // The cell's velocity towards the solid, and gravity's along it.
                            Coord hi = c;
                            hi[a] += 1;
                            const double u =
                                0.5 * double(vel.getValue(c)[a] + vel.getValue(hi)[a]);
                            const double w = std::max(0.0, dir * u);
                            const double accel = std::max(0.0, dir * g[a]);
                            if (!(w > 0) && !(accel > 0)) continue;
                            // (w + accel dt) dt = fraction * gap * dx, cancellation-free.
                            const double l = fraction * gap * dx;
                            best = std::min(best, 2 * l / (w + std::sqrt(w * w + 4 * accel * l)));
                        }
                }
            return best;
        },
        [](double x, double y) { return std::min(x, y); });
}

} // namespace spindrift
