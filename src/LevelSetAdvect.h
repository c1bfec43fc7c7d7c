// SPDX-License-Identifier: Apache-2.0
/// @file LevelSetAdvect.h
/// @brief Semi-Lagrangian update of a narrow-band level set, shared by the `advect` stage (MAC
/// velocity, walls, colliders) and `spindrift verify` (analytic velocity fields).
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <memory>

namespace spindrift {

/// Grow the band by @a dilation cells (the step's displacement), give every band voxel the value
/// of a per-thread functor `float(const Coord&)` from @a makeValue() (it reads the old phi, still
/// owned by @a surface during the loop), clip to @a keep, reinitialise to |grad phi| = 1 and trim
/// the band back to its half width.
template<typename ValueFactory>
void resampleLevelSet(openvdb::FloatGrid& surface, int dilation, const openvdb::CoordBBox& keep,
                      const ValueFactory& makeValue)
{
    using namespace openvdb;
    const float background = surface.tree().background();
    auto phi = std::make_shared<FloatTree>(surface.tree());
    tools::dilateActiveValues(*phi, dilation, tools::NN_FACE, tools::IGNORE_TILES);
    tree::LeafManager<FloatTree> leaves(*phi);
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        auto value = makeValue();
        for (auto it = leaf.beginValueOn(); it; ++it)
            it.setValue(std::clamp(value(it.getCoord()), -background, background));
    });
    phi->clip(keep);
    surface.setTree(phi);
    tools::LevelSetTracker<FloatGrid> tracker(surface);
    tracker.normalize();
    tracker.prune();
    tools::signedFloodFill(surface.tree());
}

} // namespace spindrift
