// SPDX-License-Identifier: Apache-2.0
/// @file VolumeWatch.cpp
/// @brief A word when the liquid is off its target (see VolumeWatch.h).
///
/// A level set loses what it cannot resolve: a sheet or a film under about two cells thick
/// falls between the samples and is gone, volume control or not. Its mark is the shape: the
/// liquid's volume over its free surface (its mean depth under the surface) drops to a cell or
/// two. Liquid pressed into colliders loses where the solid's cells take the band.
#include "core/VolumeWatch.h"

#include <openvdb/tree/LeafManager.h>
#include <openvdb/util/Util.h>

#include <tbb/parallel_reduce.h>

#include <cmath>
#include <cstdio>
#include <optional>

namespace spindrift {

using namespace openvdb;

LiquidContact liquidContact(const SimState& s)
{
    struct Counts {
        double free = 0, solid = 0;
    };
    tree::LeafManager<const FloatTree> leaves(s.surface->tree());
    const Counts n = tbb::parallel_reduce(
        leaves.leafRange(), Counts{},
        [&](const tree::LeafManager<const FloatTree>::LeafRange& r, Counts c) {
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            std::optional<tree::ValueAccessor<const FloatTree>> solid;
            if (s.collider) solid.emplace(s.collider->tree());
            for (auto leaf = r.begin(); leaf; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it; ++it) {
                    const Coord& ijk = it.getCoord();
                    if (!(*it < 0) || !s.inDomain(ijk)) continue;
                    if (solid && solid->getValue(ijk) < 0) continue;
                    for (int f = 0; f < 6; ++f) {
                        const Coord nb = ijk + util::COORD_OFFSETS[f];
                        if (!s.inDomain(nb)) continue; // a wall or an open side
                        if (solid && solid->getValue(nb) < 0) c.solid += 1;
                        else if (!(phi.getValue(nb) < 0)) c.free += 1;
                    }
                }
            return c;
        },
        [](Counts a, const Counts& b) {
            a.free += b.free;
            a.solid += b.solid;
            return a;
        });
    const double face = s.voxelSize() * s.voxelSize();
    return {n.free * face, n.solid * face};
}

std::string volumeWarning(const Scene& scene, const SimState& s, int frame, double liquidVolume)
{
    const VolumeControlSpec& vc = scene.liquid.volumeControl;
    if (!(vc.warnError > 0) || !(s.volumeTarget > 0)) return {};
    const bool twoWay = scene.spray.twoWay();
    // The target is the liquid's, two-way spray's exchanges with it booked (VolumeControl.h).
    const double error = liquidVolume / s.volumeTarget - 1;
    if (!(std::abs(error) > vc.warnError)) return {};

    const double dx = s.voxelSize();
    char buf[320];
    std::string msg;
    std::snprintf(buf, sizeof(buf),
                  "frame %d: the liquid is %.1f %% %s its target (%.4g of %.4g m^3)", frame,
                  100 * std::abs(error), error < 0 ? "below" : "above", liquidVolume,
                  s.volumeTarget);
    msg = buf;
    const LiquidContact contact = liquidContact(s);
    const double depthCells = contact.freeArea > 0 ? liquidVolume / contact.freeArea / dx : 0;
    const double touching =
        contact.colliderArea / std::max(1e-30, contact.freeArea + contact.colliderArea);
    std::string where;
    if (contact.freeArea > 0 && depthCells < 2.5) {
        std::snprintf(buf, sizeof(buf),
                      "; it is spread thin (%.1f cells deep under its surface on average), "
                      "thinner than domain.voxel_size %g holds",
                      depthCells, scene.domain.voxelSize);
        where += buf;
    }
    if (touching > 0.25) {
        std::snprintf(buf, sizeof(buf), "; %.0f %% of its boundary lies against colliders",
                      100 * touching);
        where += buf;
    }
    msg += where;
    // What helps, for this scene's settings.
    std::string helps = "finer cells (domain.voxel_size)";
    if (!twoWay && error < 0)
        helps += ", spray.coupling \"two_way\" (spray carries what the level set cannot hold)";
    if (!vc.enabled) helps += ", liquid.volume_control.enabled (returns the level set's loss)";
    else helps += ", a shorter liquid.volume_control.time_constant";
    msg += "; " + helps + " would help";
    return msg;
}

} // namespace spindrift
