// SPDX-License-Identifier: Apache-2.0
/// @file LevelSetAdvect.h
/// @brief Semi-Lagrangian update of a narrow-band level set, shared by the `advect` stage (MAC
/// velocity, walls, colliders) and `spindrift verify` (analytic velocity fields).
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <unordered_map>
#include <vector>

#include "core/LeafBlock.h"
#include "core/LeafMasks.h"
#include "core/Tiles.h"
#include "core/LeafStencil.h"
#include "core/SparseClip.h"
#include "core/SolidExtension.h"
#include "levelset/Normalize.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

namespace spindrift {

/// Triquadratic interpolation of phi at index-space @a ijk, clamped to the min/max of the eight
/// surrounding voxels. The quadratic keeps thin features far better than trilinear, but alone it
/// overshoots next to a thinning sheet and creates spurious zero crossings (blobs of new liquid);
/// the clamp makes it monotone without giving up its accuracy in smooth regions.
inline float interpolateLevelSet(float (&v)[3][3][3], const openvdb::Vec3d& frac)
{
    float lo = std::numeric_limits<float>::max(), hi = -lo;
    for (int d = 0; d < 8; ++d) {
        const float x = v[1 + (d & 1)][1 + ((d >> 1) & 1)][1 + ((d >> 2) & 1)];
        lo = std::min(lo, x);
        hi = std::max(hi, x);
    }
    return std::clamp(
        float(openvdb::tools::QuadraticSampler::triquadraticInterpolation(v, frac)), lo, hi);
}

template<typename AccessorT>
float sampleLevelSet(AccessorT& acc, const openvdb::Vec3d& ijk)
{
    using namespace openvdb;
    // QuadraticSampler's 27 values (from floor - 1), read once; the clamp's 8 are among them.
    const Coord base = floorCoord(ijk);
    float v[3][3][3];
    fetchBlock<3>(acc, base.offsetBy(-1), v);
    return interpolateLevelSet(v, ijk - base.asVec3d());
}

/// sampleLevelSet from a dense block around a leaf (core/LeafBlock.h), through the block's
/// tree where the 27 values are not all in it: the same values, so the same result.
inline float sampleLevelSet(LeafBlock<openvdb::FloatTree>& block, const openvdb::Vec3d& ijk)
{
    using namespace openvdb;
    const Coord base = floorCoord(ijk);
    const Coord first = base.offsetBy(-1);
    if (!block.holdsVoxel(first) || !block.holdsVoxel(base.offsetBy(1)))
        return sampleLevelSet(block.accessor(), ijk);
    float v[3][3][3];
    block.stencil(first, v);
    return interpolateLevelSet(v, ijk - base.asVec3d());
}

/// Make every inside (negative) tile wholly outside @a domain an outside one. The flood fill
/// cannot tell there: beyond walls the band's ghost cells copy the domain's values out to the
/// edge of the kept region without crossing zero, so it calls the whole space behind a wall
/// that liquid touches inside, and every later clip against the kept region voxelized those
/// tiles across the wall's full area (1.3 GB for a 40 x 30 x 10 m domain at 1 cm). Ghost values
/// the solver reads are band voxels; these tiles are only ever read as signs.
inline void outsideBeyond(openvdb::FloatTree& tree, const openvdb::CoordBBox& domain)
{
    using namespace openvdb;
    const float background = tree.background();
    replaceTileValues(
        tree, [](float value, bool active) { return !active && value < 0; },
        [&](const CoordBBox& box, float) {
            return domain.hasOverlap(box) ? std::nullopt : std::optional<float>(background);
        });
}

/// Give every inactive voxel beyond @a domain, in the leaves that straddle its sides, the sign of
/// the domain cell nearest to it (the ghost-cell rule: beyond a wall phi copies the last cell).
/// The flood fill alone signs those voxels, and after them the tiles next in its scan, from the
/// band's ghost values behind the wall: where liquid touches an upper wall whose cell count is
/// not a multiple of the leaf size, the liquid behind the wall then called the tiles above the
/// band inside, a slab of false liquid up the wall's full height (seen on a 50-cell pool).
/// Returns whether it changed a sign (the tiles' flood fill must then run again).
inline bool signGhostsFromDomain(openvdb::FloatTree& tree, const openvdb::CoordBBox& domain)
{
    using namespace openvdb;
    using Leaf = FloatTree::LeafNodeType;
    const float background = tree.background();
    std::vector<Leaf*> straddling;
    for (auto leaf = tree.beginLeaf(); leaf; ++leaf)
        if (!domain.isInside(leaf->getNodeBoundingBox()) &&
            domain.hasOverlap(leaf->getNodeBoundingBox()))
            straddling.push_back(&*leaf);
    std::atomic<bool> changed{false};
    tbb::parallel_for(size_t(0), straddling.size(), [&](size_t n) {
        Leaf& leaf = *straddling[n];
        tree::ValueAccessor<const FloatTree> acc(tree);
        for (auto it = leaf.beginValueOff(); it; ++it) {
            const Coord c = it.getCoord();
            if (domain.isInside(c)) continue;
            const Coord in = Coord::minComponent(Coord::maxComponent(c, domain.min()), domain.max());
            const float sign = leaf.getNodeBoundingBox().isInside(in) ? leaf.getValue(in)
                                                                      : acc.getValue(in);
            const float v = sign < 0 ? -background : background;
            if (v != *it) {
                it.setValue(v);
                changed = true;
            }
        }
    });
    return changed;
}

/// The flood fill gives a tile the sign of the last value of the child before it in its scan. A
/// band that is not closed there (a leaf face holding inside values with no leaf beyond it, as
/// the phi copied into colliders can leave where a run-up thins on a slope) makes it call whole
/// rows of air tiles inside: a slab of false liquid (seen on ocean_lighthouse's bank, +3 % of
/// the volume in a substep, then 14 m/s jets). In a closed band an inside tile never touches an
/// outside value in the domain, so inside tiles that do are outside; repeated until none is
/// left (false slabs connect to the air, true interiors are walled by the band's inside half).
/// Faces are probed voxel by voxel up to leaf-sized tiles, every 8th voxel beyond (a false
/// region meets the air over whole tiles). Costs the inside tiles' faces, not their volume.
inline void clearFalseInsideTiles(openvdb::FloatTree& tree, const openvdb::CoordBBox& domain)
{
    using namespace openvdb;
    const float background = tree.background();
    for (int pass = 0; pass < 64; ++pass) {
        struct Tile { CoordBBox box; Index level; };
        std::vector<Tile> tiles;
        forEachTile(
            tree, [](float value, bool active) { return !active && value < 0; },
            [&](const CoordBBox& box, Index level, float, bool) {
                if (domain.hasOverlap(box)) tiles.push_back({box, level});
            });
        if (tiles.empty()) return;
        std::vector<uint8_t> outside(tiles.size(), 0);
        tbb::parallel_for(size_t(0), tiles.size(), [&](size_t n) {
            tree::ValueAccessor<const FloatTree> acc(tree);
            const CoordBBox& b = tiles[n].box;
            const int step = b.dim().x() > int(FloatTree::LeafNodeType::DIM) ? 8 : 1;
            for (int a = 0; a < 3 && !outside[n]; ++a) {
                const int u = (a + 1) % 3, v = (a + 2) % 3;
                for (int side : {b.min()[a] - 1, b.max()[a] + 1}) {
                    if (side < domain.min()[a] || side > domain.max()[a]) continue;
                    for (int i = b.min()[u]; i <= b.max()[u] && !outside[n]; i += step)
                        for (int j = b.min()[v]; j <= b.max()[v]; j += step) {
                            Coord c;
                            c[a] = side;
                            c[u] = i;
                            c[v] = j;
                            if (!domain.isInside(c)) continue;
                            // Only an outside tile: a lone positive voxel in a leaf may be the
                            // band's own inconsistency (a full tank's leaves around a collider),
                            // and flipping on it would clear a true interior.
                            if (acc.getValueDepth(c) < int(FloatTree::DEPTH) - 1 &&
                                acc.getValue(c) > 0) {
                                outside[n] = 1;
                                break;
                            }
                        }
                }
            }
        });
        bool changed = false;
        for (size_t n = 0; n < tiles.size(); ++n)
            if (outside[n]) {
                tree.addTile(tiles[n].level, tiles[n].box.min(), background, false);
                changed = true;
            }
        if (!changed) return;
    }
}

/// Reinitialise phi to |grad phi| = 1 on its band (LevelSetTracker's PDE, run leaf-locally by
/// normalizeLevelSet), trim the band back to its half width and flood the signs of the tiles
/// inside (and, given the simulation @a domain, call the tiles beyond it outside; see
/// outsideBeyond). Normalising comes first: a full
/// tank's only crossing is the one clipping makes at the edge of the kept region, and
/// normalisation is what turns it into band values. (FastSweeping's sdfToSdf was measured as
/// the alternative: it lost the whole Zalesak sphere at 50^3 and ran 20x slower.)
/// Given the colliders' level set @a solid, the liquid's field is first continued into it
/// (extendIntoSolid) and the voxels so continued are read, not changed. Normalised with the
/// rest, they left the continuation during the very iterations that read them, and the liquid
/// beside a curved face followed (a sphere through a still surface on a row of faces grew 1.6x
/// a second after 6 s, to 8.8e-5 m/s at 10 s; held, 3e-8). Solid voxels with no liquid band
/// beside them (a thin floor's underside) are normalised as before: they close the band there,
/// and held at their old value the flood fill called the air under a floor liquid.
inline void reinitializeLevelSet(openvdb::FloatGrid& surface,
                                 const openvdb::CoordBBox* domain = nullptr,
                                 const openvdb::FloatTree* solid = nullptr)
{
    openvdb::BoolTree continued(false);
    if (solid) extendIntoSolid(surface.tree(), *solid, surface.voxelSize()[0], 0.0, &continued);
    normalizeLevelSet(surface, int(openvdb::LEVEL_SET_HALF_WIDTH), nullptr,
                      solid ? &continued : nullptr, kNormalizeTolerance, solid);
    openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(surface);
    tracker.prune();
    openvdb::tools::signedFloodFill(surface.tree());
    // Tiles only (minLevel 1): a leaf pass would sign the ghosts from the band again.
    if (domain && signGhostsFromDomain(surface.tree(), *domain))
        openvdb::tools::signedFloodFill(surface.tree(), true, 1, 1);
    if (domain) {
        outsideBeyond(surface.tree(), *domain);
        clearFalseInsideTiles(surface.tree(), *domain);
    }
}

/// Voxels of a level set's leaf that one step of band growth added.
struct FreshVoxels {
    openvdb::FloatTree::LeafNodeType* leaf;
    LeafVoxels on;
};

/// Grow @a phi's band by the voxels across a face from the voxels of @a from (every band voxel,
/// when null) and return them (active, not yet evaluated). A neighbour joins when the voxel's
/// new value lies inside the half width (the interface has come towards the band's edge), or
/// when the neighbour's present value has the other sign (a crossing the band would otherwise
/// carry hidden in its inactive values: ghost corners and collider interiors copy values that
/// need not be a distance, and a full tank's only crossing is at the kept region's edge).
/// Nothing beyond @a keep joins. Leaf-local masks: an OpenVDB dilation of the band's topology
/// per layer cost as much as evaluating the band.
inline std::vector<FreshVoxels> growBand(openvdb::FloatTree& phi,
                                         const std::vector<FreshVoxels>* from,
                                         const openvdb::CoordBBox& keep)
{
    using namespace openvdb;
    using Leaf = FloatTree::LeafNodeType;
    const float reach = phi.background();
    std::vector<FreshVoxels> edge;
    if (from) edge = *from;
    else
        for (auto leaf = phi.beginLeaf(); leaf; ++leaf)
            edge.push_back({&*leaf, leaf->getValueMask()});
    // Per edge leaf, per class (0: inside the half width, 1: at or below -background, 2: at or
    // above it),
    // the voxels a face away, in the leaf and its six neighbours.
    struct Reach {
        Coord origin[7];
        LeafVoxels on[3][7];
    };
    std::vector<Reach> reached(edge.size());
    tbb::parallel_for(size_t(0), edge.size(), [&](size_t n) {
        Leaf& leaf = *edge[n].leaf;
        LeafVoxels from[3];
        for (auto it = edge[n].on.beginOn(); it; ++it) {
            const float v = leaf.getValue(it.pos());
            from[std::abs(v) < reach ? 0 : v < 0 ? 1 : 2].setOn(it.pos());
        }
        for (int c = 0; c < 3; ++c) faceNeighbours(from[c], reached[n].on[c]);
        const Coord o = leaf.origin();
        const int d = int(Leaf::DIM);
        reached[n].origin[0] = o;
        for (int a = 0; a < 3; ++a)
            for (int side = 0; side < 2; ++side) {
                Coord c = o;
                c[a] += side ? d : -d;
                reached[n].origin[1 + 2 * a + side] = c;
            }
    });
    // Serial: new leaves are made here (from the tile they replace: a tile inside the liquid
    // gives its sign to the leaf's inactive voxels, as a topology union does).
    std::vector<FreshVoxels> fresh;
    std::unordered_map<Leaf*, size_t> slot;
    tree::ValueAccessor<FloatTree> acc(phi);
    for (const Reach& r : reached)
        for (int k = 0; k < 7; ++k)
            for (int c = 0; c < 3; ++c) {
                if (r.on[c][k].isOff()) continue;
                const CoordBBox box = CoordBBox::createCube(r.origin[k], Leaf::DIM);
                if (!keep.hasOverlap(box)) continue;
                LeafVoxels on = r.on[c][k];
                if (!keep.isInside(box))  // the kept region's edge: nothing beyond it is kept
                    for (auto it = r.on[c][k].beginOn(); it; ++it)
                        if (!keep.isInside(r.origin[k] + Leaf::offsetToLocalCoord(it.pos())))
                            on.setOff(it.pos());
                if (on.isOff()) continue;
                Leaf* leaf = acc.probeLeaf(r.origin[k]);
                if (c > 0) {
                    // Only neighbours of the other sign (negative sources: positive ones).
                    const auto otherSign = [c](float v) { return c == 1 ? v > 0 : v < 0; };
                    if (!leaf) {
                        if (!otherSign(acc.getValue(r.origin[k]))) continue;
                    } else {
                        for (auto it = on.beginOn(); it; ++it)
                            if (!otherSign(leaf->getValue(it.pos()))) on.setOff(it.pos());
                        if (on.isOff()) continue;
                    }
                }
                if (!leaf) leaf = acc.touchLeaf(r.origin[k]);
                const LeafVoxels added = on & !leaf->getValueMask();
                if (added.isOff()) continue;
                leaf->getValueMask() |= added;
                const auto [it, inserted] = slot.emplace(leaf, fresh.size());
                if (inserted) fresh.push_back({leaf, added});
                else fresh[it->second].on |= added;
            }
    return fresh;
}

/// Give every band voxel of @a phi the value of a per-thread functor from @a makeValue(),
/// clamped to the half width.
template<typename ValueFactory>
void evaluateBand(openvdb::FloatTree& phi, const ValueFactory& makeValue)
{
    using namespace openvdb;
    const float background = phi.background();
    tree::LeafManager<FloatTree> leaves(phi);
    tbb::parallel_for(leaves.leafRange(), [&](const tree::LeafManager<FloatTree>::LeafRange& r) {
        auto value = makeValue(); // one per range: it may hold per-leaf blocks
        for (auto leaf = r.begin(); leaf; ++leaf)
            for (auto it = leaf->beginValueOn(); it; ++it)
                it.setValue(std::clamp(value(it.getCoord()), -background, background));
    });
}

/// evaluateBand on the voxels of @a fresh only.
template<typename ValueFactory>
void evaluateBand(const std::vector<FreshVoxels>& fresh, float background,
                  const ValueFactory& makeValue)
{
    using namespace openvdb;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, fresh.size()), [&](const auto& r) {
        auto value = makeValue();
        for (size_t n = r.begin(); n != r.end(); ++n) {
            auto& leaf = *fresh[n].leaf;
            for (auto it = fresh[n].on.beginOn(); it; ++it) {
                const float v = value(leaf.offsetToGlobalCoord(it.pos()));
                leaf.setValueOnly(it.pos(), std::clamp(v, -background, background));
            }
        }
    });
}

/// Give every band voxel the value of a per-thread functor `float(const Coord&)` from
/// @a makeValue() (it reads the old phi, still owned by @a surface during the loop), growing the
/// band by up to @a dilation cells (the step's displacement) only where its edge still holds
/// values inside the half width (growBand); clip to @a keep, and reinitialise (above) unless @a normalize
/// is false. The particle level set passes false: its markers must correct the advected phi
/// before reinitialisation moves it, and it reinitialises itself.
///
/// The band grows a layer at a time from its edge where the interface came towards it, not by
/// the whole displacement everywhere: most of the interface moves far less than the fastest
/// point, and a uniform dilation of 4 cells on a half width of 4 evaluated, reinitialised and
/// then trimmed away twice the band. A voxel is evaluated if a chain of face neighbours with
/// values inside the half width links it to the old band (every voxel the trim keeps), or if
/// it is an inactive neighbour of the other sign (see growBand).
template<typename ValueFactory>
void resampleLevelSet(openvdb::FloatGrid& surface, int dilation, const openvdb::CoordBBox& keep,
                      const ValueFactory& makeValue, bool normalize = true,
                      const openvdb::CoordBBox* domain = nullptr)
{
    using namespace openvdb;
    auto phi = std::make_shared<FloatTree>(surface.tree());
    evaluateBand(*phi, makeValue);
    // Grown from every value under the half width: all the trim keeps. (Grown only from values
    // half a cell inside it, 3 % faster on a dam break, a thin sheet's breakup on a block in
    // two-way coupling ended 13 % over its volume instead of 2 %.)
    std::vector<FreshVoxels> fresh;
    for (int layer = 0; layer < dilation; ++layer) {
        fresh = growBand(*phi, layer == 0 ? nullptr : &fresh, keep);
        if (fresh.empty()) break;
        evaluateBand(fresh, phi->background(), makeValue);
    }
    clipSparse(*phi, keep);
    surface.setTree(phi);
    if (normalize) reinitializeLevelSet(surface, domain);
}

} // namespace spindrift
