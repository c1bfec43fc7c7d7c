// SPDX-License-Identifier: Apache-2.0
#include "levelset/VolumeControl.h"

#include "core/Boundary.h"
#include "core/Fields.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <vector>

namespace spindrift {

double volumeControlDivergence(SimState& s, const VolumeControlSpec& spec, double dt)
{
    if (!spec.enabled || s.volumeTarget <= 0) return 0;
    const double x = (liquidVolume(s) - s.volumeTarget) / s.volumeTarget;
    const double tau = spec.timeConstant, limit = 0.2 / tau;
    const double integral = s.volumeErrorIntegral + x * dt;
    const double c = -(x / tau + integral / (16 * tau * tau)) / (1 + x);
    if (std::abs(c) >= limit) return std::clamp(c, -limit, limit);
    s.volumeErrorIntegral = integral;
    return c;
}

void bookSprayExchange(SimState& s, const Scene& scene, double particles)
{
    if (!scene.spray.twoWay() || particles == 0) return;
    const double dx = s.voxelSize();
    s.volumeTarget = std::max(0.0, s.volumeTarget + particles * dx * dx * dx /
                                                       scene.spray.targetParticlesPerCell);
}

double openSideOutflow(const SimState& s, const Scene& scene)
{
    using namespace openvdb;
    std::vector<int> open;
    for (int side = 0; side < 6; ++side)
        if (scene.domain.boundary[side] == BoundaryType::Open || scene.domain.seaSide[side])
            open.push_back(side);
    if (open.empty()) return 0;
    // Only the domain's outermost cell layers on open sides matter: visit the velocity leaves
    // (liquid cells plus a band, no tiles) that touch them.
    tree::LeafManager<const Vec3fTree> leaves(s.velocity->tree());
    const double area = s.voxelSize() * s.voxelSize();
    return tbb::parallel_deterministic_reduce(
        leaves.leafRange(), 0.0,
        [&](const tree::LeafManager<const Vec3fTree>::LeafRange& range, double sum) {
            FluidBoundary fb(s, scene);
            tree::ValueAccessor<const Vec3fTree> vel(s.velocity->tree());
            std::optional<tree::ValueAccessor<const Vec3fTree>> sea;
            if (s.seaVelocity) sea.emplace(s.seaVelocity->tree());
            for (auto leaf = range.begin(); leaf; ++leaf) {
                const CoordBBox box = leaf->getNodeBoundingBox();
                for (int side : open) {
                    const int a = side / 2;
                    const int layer = side % 2 == 0 ? 0 : s.cells[a] - 1;
                    if (layer < box.min()[a] || layer > box.max()[a]) continue;
                    const int dir = side % 2 == 0 ? -1 : 1;
                    for (auto it = leaf->cbeginValueOn(); it; ++it) {
                        const Coord c = it.getCoord();
                        if (c[a] != layer || !fb.isLiquid(c)) continue;
                        Coord nb = c;
                        nb[a] += dir;
                        if (scene.domain.seaSide[side]) {
                            // The sea crosses the side both ways (boundaryLayer's faces).
                            if (sea) sum += dir * double(sea->getValue(dir < 0 ? c : nb)[a]) * area;
                            continue;
                        }
                        if (!fb.isOpenOutside(nb)) continue;
                        // The face between c and nb is stored in the voxel on its + side.
                        const Vec3f u = dir < 0 ? *it : vel.getValue(nb);
                        // Only outflow: nothing beyond an open side is liquid, so a face
                        // pointing inward moves the surface, it brings nothing in (counted,
                        // liquid falling back from an open top raised the target: +2.5 % on
                        // ocean_lighthouse's bank).
                        sum += std::max(0.0, dir * double(u[a])) * area;
                    }
                }
            }
            return sum;
        },
        std::plus<double>());
}

} // namespace spindrift
