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

#include <vector>

namespace spindrift {

namespace detail {

/// Append the tiles of @a node and its internal children that reach outside @a keep and hold
/// something other than inactive background. A node wholly inside @a keep holds none.
template<typename NodeT, typename ValueT, typename TileT>
void collectTilesOutside(const NodeT& node, const openvdb::CoordBBox& keep,
                         const ValueT& background, std::vector<TileT>& tiles)
{
    using namespace openvdb;
    if (keep.isInside(node.getNodeBoundingBox())) return;
    const auto* table = node.getTable();
    for (Index n = 0; n < NodeT::NUM_VALUES; ++n) {
        if (node.isChildMaskOn(n)) {
            if constexpr (NodeT::LEVEL > 1)
                collectTilesOutside(*table[n].getChild(), keep, background, tiles);
            continue;
        }
        const ValueT& value = table[n].getValue();
        const bool active = node.isValueMaskOn(n);
        if (!active && math::isExactlyEqual(value, background)) continue;
        const CoordBBox box =
            CoordBBox::createCube(node.offsetToGlobalCoord(n), NodeT::ChildNodeType::DIM);
        if (!keep.isInside(box)) tiles.push_back({box, value, active});
    }
}

} // namespace detail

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
    // The tree's own tables, not a value iterator: a tree's top nodes hold 32768 and 4096 tile
    // slots each, and the iterator's per-slot cost was most of a clip.
    const auto& root = tree.root();
    for (auto it = root.cbeginValueAll(); it; ++it) {
        if (!it.isValueOn() && math::isExactlyEqual(*it, background)) continue;
        const CoordBBox box =
            CoordBBox::createCube(it.getCoord(), TreeT::RootNodeType::ChildNodeType::DIM);
        if (!keep.isInside(box)) tiles.push_back({box, *it, it.isValueOn()});
    }
    for (auto it = root.cbeginChildOn(); it; ++it)
        detail::collectTilesOutside(*it, keep, background, tiles);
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
