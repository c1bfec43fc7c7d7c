// SPDX-License-Identifier: Apache-2.0
/// @file Tiles.h
/// @brief `forEachTile`: a tree's tiles above the leaf level, read from the nodes' tables.
///
/// A value iterator limited to the tile levels still steps through every slot of every internal
/// node (a tree's top nodes hold 32768 and 4096 slots each): 2 ms a call at 64^3, called several
/// times a substep. The tables are read directly here, and whole nodes can be skipped.
#pragma once

#include <openvdb/openvdb.h>

#include <type_traits>
#include <vector>

namespace spindrift {

namespace detail {

/// @a fn(node, n, box, value, active) for the wanted tiles of @a node (const or not) and its
/// internal children.
template<typename NodeT, typename Want, typename Fn, typename Enter>
void forEachTileIn(NodeT& node, Want& want, Fn& fn, Enter& enter)
{
    using namespace openvdb;
    if (!enter(node.getNodeBoundingBox())) return;
    const auto* table = node.getTable();
    for (Index n = 0; n < NodeT::NUM_VALUES; ++n) {
        if (node.isChildMaskOn(n)) {
            if constexpr (NodeT::LEVEL > 1) {
                using ChildT = typename std::remove_const_t<NodeT>::ChildNodeType;
                std::conditional_t<std::is_const_v<NodeT>, const ChildT, ChildT>& child =
                    *table[n].getChild();
                forEachTileIn(child, want, fn, enter);
            }
            continue;
        }
        const auto value = table[n].getValue();
        const bool active = node.isValueMaskOn(n);
        if (!want(value, active)) continue;
        fn(node, n,
           CoordBBox::createCube(node.offsetToGlobalCoord(n), NodeT::ChildNodeType::DIM),
           value, active);
    }
}

/// The box of the root's tile at @a origin.
template<typename TreeT>
openvdb::CoordBBox rootTileBox(const openvdb::Coord& origin)
{
    return openvdb::CoordBBox::createCube(origin, TreeT::RootNodeType::ChildNodeType::DIM);
}

} // namespace detail

/// Call `fn(box, level, value, active)` for every tile of @a tree above the leaf level, the
/// root's included, for which `want(value, active)` holds (level is addTile's: 1 and 2 for the
/// internal nodes' tiles, 3 for the root's). @a want is asked first: the top nodes' slots are
/// mostly tiles, and most callers want few of them. Internal nodes whose bounding box
/// @a enter(box) rejects are not read.
template<typename TreeT, typename Want, typename Fn, typename Enter>
void forEachTile(const TreeT& tree, Want&& want, Fn&& fn, Enter&& enter)
{
    using namespace openvdb;
    const auto& root = tree.root();
    for (auto it = root.cbeginValueAll(); it; ++it)
        if (want(*it, it.isValueOn()))
            fn(detail::rootTileBox<TreeT>(it.getCoord()), Index(TreeT::RootNodeType::LEVEL), *it,
               it.isValueOn());
    auto inNode = [&](const auto& node, Index, const CoordBBox& box, const auto& value,
                      bool active) {
        fn(box, Index(std::decay_t<decltype(node)>::LEVEL), value, active);
    };
    for (auto it = root.cbeginChildOn(); it; ++it) detail::forEachTileIn(*it, want, inNode, enter);
}

/// Give each tile above the leaf level for which `want(value, active)` holds the value
/// `replace(box, value)` returns, if it returns one (a std::optional), keeping its state. In
/// place, in the nodes' tables: no descent from the root per tile (a flood fill can sign a
/// quarter of a million tiles beyond a wall, every substep).
template<typename TreeT, typename Want, typename Replace>
void replaceTileValues(TreeT& tree, Want&& want, Replace&& replace)
{
    using namespace openvdb;
    using ValueT = typename TreeT::ValueType;
    auto& root = tree.root();
    struct RootTile {
        Coord origin;
        ValueT value;
        bool active;
    };
    std::vector<RootTile> rootTiles;
    for (auto it = root.cbeginValueAll(); it; ++it)
        if (want(*it, it.isValueOn()))
            if (const auto v = replace(detail::rootTileBox<TreeT>(it.getCoord()), *it))
                rootTiles.push_back({it.getCoord(), *v, it.isValueOn()});
    for (const RootTile& t : rootTiles) root.addTile(t.origin, t.value, t.active);
    auto inNode = [&](auto& node, Index n, const CoordBBox& box, const ValueT& value,
                      bool active) {
        if (const auto v = replace(box, value)) node.addTile(n, *v, active);
    };
    auto all = [](const CoordBBox&) { return true; };
    for (auto it = root.beginChildOn(); it; ++it) detail::forEachTileIn(*it, want, inNode, all);
}

/// forEachTile over every node.
template<typename TreeT, typename Want, typename Fn>
void forEachTile(const TreeT& tree, Want&& want, Fn&& fn)
{
    forEachTile(tree, want, fn, [](const openvdb::CoordBBox&) { return true; });
}

} // namespace spindrift
