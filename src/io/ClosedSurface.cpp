// SPDX-License-Identifier: Apache-2.0
#include "io/ClosedSurface.h"
#include "core/Fields.h"
#include "core/SparseClip.h"

#include <spindrift/Shapes.h>

#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

namespace spindrift {

using namespace openvdb;

namespace {

/// Voxels of @a inside (tiles included) within @a width cells inside the domain's sides: where
/// the liquid touches a side and the clipped level set needs a band that the solver's lacks.
BoolTree::Ptr sideContact(const BoolTree& inside, const Coord& cells, int width)
{
    std::array<CoordBBox, 6> slabs;
    for (int a = 0; a < 3; ++a) {
        CoordBBox lo(Coord(0), cells - Coord(1)), hi = lo;
        lo.max()[a] = std::min(lo.max()[a], width - 1);
        hi.min()[a] = std::max(hi.min()[a], cells[a] - width);
        slabs[2 * a] = lo;
        slabs[2 * a + 1] = hi;
    }
    auto contact = std::make_shared<BoolTree>(false);
    // Tiles above the leaf level (deep water): fill their overlap with each slab.
    auto tiles = inside.cbeginValueOn();
    tiles.setMaxDepth(BoolTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        CoordBBox box;
        tiles.getBoundingBox(box);
        for (const CoordBBox& slab : slabs) {
            CoordBBox x = box;
            x.intersect(slab);
            if (!x.empty()) contact->fill(x, true, true);
        }
    }
    // Leaves: only those that reach a slab are visited voxel by voxel.
    tree::ValueAccessor<BoolTree> acc(*contact);
    for (auto leaf = inside.cbeginLeaf(); leaf; ++leaf) {
        const CoordBBox box = leaf->getNodeBoundingBox();
        bool near = false;
        for (const CoordBBox& slab : slabs) near = near || box.hasOverlap(slab);
        if (!near) continue;
        for (auto it = leaf->cbeginValueOn(); it; ++it)
            for (const CoordBBox& slab : slabs)
                if (slab.isInside(it.getCoord())) {
                    acc.setValueOn(it.getCoord(), true);
                    break;
                }
    }
    return contact;
}

} // namespace

FloatGrid::Ptr closedSurface(const SimState& s)
{
    const float background = s.surface->background();
    const double dx = s.voxelSize();
    const int width = int(std::ceil(background / dx)) + 1;  // band cells either side of a side

    // The domain box in index space: its sides lie half a cell beyond the first and last centres.
    const BBoxd domain(Vec3d(-0.5), s.cells.asVec3d() - Vec3d(0.5));
    FloatGrid::Ptr g = s.surface->deepCopy();
    g->setName("surface");
    g->setGridClass(GRID_LEVEL_SET);
    FloatTree& phi = g->tree();

    // 1. The voxels the clipped band needs beyond the solver's: the liquid's inside next to the
    //    domain's sides (grown out through them) and inside the colliders' bands.
    BoolTree::Ptr inside = levelSetInterior(s.surface->tree(), 0.0f);
    BoolTree::Ptr contact = sideContact(*inside, s.cells, width);
    contact->voxelizeActiveTiles();
    tools::dilateActiveValues(*contact, width, tools::NN_FACE, tools::IGNORE_TILES);
    if (s.collider) {
        BoolTree colliderBand(s.collider->tree(), false, TopologyCopy());
        colliderBand.topologyIntersection(*inside);
        contact->topologyUnion(colliderBand);
    }
    phi.topologyUnion(*contact);
    phi.voxelizeActiveTiles();

    // 2. Intersect with the domain box and subtract the colliders.
    tree::LeafManager<FloatTree> leaves(phi);
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        std::optional<tree::ValueAccessor<const FloatTree>> solid;
        if (s.collider) solid.emplace(s.collider->tree());
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord ijk = it.getCoord();
            float v = std::max(*it, float(boxSignedDistance(ijk.asVec3d(), domain) * dx));
            if (solid) v = std::max(v, -solid->getValue(ijk));
            // Only the band stays active: an active -background leaf deep in the water would
            // be written as an active tile, which level-set tools take for surface.
            if (std::abs(v) >= background) leaf.setValueOff(it.pos(), std::copysign(background, v));
            else it.setValue(v);
        }
    });

    // 3. Drop what lies beyond the band outside the domain and sign every inactive value and
    //    tile from the band: +background outside the liquid, -background inside. Leaves without
    //    an active voxel go first: the flood fill leaves them alone, and the solver's ghost
    //    region keeps stale inside values in such leaves where water once touched a wall.
    clipSparse(phi, CoordBBox(Coord(-width), s.cells + Coord(width - 1)));
    tools::pruneInactive(phi);
    tools::signedFloodFill(phi);
    return g;
}

} // namespace spindrift
