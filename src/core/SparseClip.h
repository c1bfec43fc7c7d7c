// SPDX-License-Identifier: Apache-2.0
/// @file SparseClip.h
/// @brief Tree::clip that costs what the tree holds, not what the box's faces cross.
///
/// OpenVDB's Tree::clip visits every tile a face of the box passes through and fills the
/// overlap with child nodes, whatever the tile holds. With a domain-sized box that is the area of
/// the domain's faces: a 0.1 m column in a 40 x 30 x 10 m domain at 1 cm took 1.3 GB and 46x the
/// advection time of the same column in a tight tank. Here inactive background tiles are left
/// alone (there is nothing to clip), and only leaves and the other tiles are visited.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tree/LeafManager.h>

#include "core/Tiles.h"

#include <vector>

namespace spindrift {

/// Set every value of @a tree outside @a keep to the inactive background.
template<typename TreeT>
void clipSparse(TreeT& tree, const openvdb::CoordBBox& keep)
{
    using namespace openvdb;
    using ValueT = typename TreeT::ValueType;
    const ValueT background = tree.background();

    // Tiles above the leaf level that hold something other than inactive background.
    struct Tile {
        CoordBBox box;
        ValueT value;
        bool active;
    };
    std::vector<Tile> tiles;
    // Nodes wholly inside keep hold none.
    forEachTile(
        tree,
        [&](const ValueT& value, bool active) {
            return active || !math::isExactlyEqual(value, background);
        },
        [&](const CoordBBox& box, Index, const ValueT& value, bool active) {
            if (!keep.isInside(box)) tiles.push_back({box, value, active});
        },
        [&](const CoordBBox& node) { return !keep.isInside(node); });
    for (const Tile& t : tiles) {
        tree.fill(t.box, background, false);  // the whole tile: stays a tile
        CoordBBox part = t.box;
        part.intersect(keep);
        if (!part.empty()) tree.fill(part, t.value, t.active);
    }

    // Leaves wholly outside go (a background tile takes their place); the others that reach
    // outside are trimmed voxel by voxel.
    std::vector<CoordBBox> outside;
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf)
        if (!keep.hasOverlap(leaf->getNodeBoundingBox())) outside.push_back(leaf->getNodeBoundingBox());
    for (const CoordBBox& box : outside) tree.fill(box, background, false);
    tree::LeafManager<TreeT> leaves(tree);
    leaves.foreach([&](typename TreeT::LeafNodeType& leaf, size_t) {
        if (keep.isInside(leaf.getNodeBoundingBox())) return;
        for (auto v = leaf.beginValueAll(); v; ++v)
            if (!keep.isInside(v.getCoord())) leaf.setValueOff(v.pos(), background);
    });
}

} // namespace spindrift
