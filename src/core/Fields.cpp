// SPDX-License-Identifier: Apache-2.0
#include "core/Fields.h"
#include "core/LeafMasks.h"
#include "core/SparseClip.h"
#include "core/Tiles.h"

#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <limits>
#include <optional>

namespace spindrift {

using namespace openvdb;

Vec3fGrid::Ptr makeVelocityGrid(const math::Transform& xform)
{
    Vec3fGrid::Ptr v = Vec3fGrid::create(Vec3f(0.0f));
    v->setTransform(xform.copy());
    v->setGridClass(GRID_STAGGERED);
    v->setVectorType(VEC_CONTRAVARIANT_RELATIVE);
    v->setName("vel_mac");
    return v;
}

BoolTree::Ptr levelSetInterior(const FloatTree& tree, float iso)
{
    // As sdfInteriorMask: an iso at or above the background would be everywhere.
    iso = std::min(iso, tree.background() - math::Tolerance<float>::value());
    auto mask = std::make_shared<BoolTree>(false);
    forEachTile(
        tree, [&](float value, bool) { return value < iso; },
        [&](const CoordBBox& box, Index level, float, bool) {
            mask->addTile(level, box.min(), true, true);
        });
    tree::LeafManager<const FloatTree> leaves(tree);
    std::vector<std::unique_ptr<BoolTree::LeafNodeType>> inside(leaves.leafCount());
    leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
        const float* v = leaf.buffer().data();
        std::unique_ptr<BoolTree::LeafNodeType> out;
        for (Index i = 0; i < FloatTree::LeafNodeType::SIZE; ++i) {
            if (!(v[i] < iso)) continue;
            if (!out) out = std::make_unique<BoolTree::LeafNodeType>(leaf.origin(), false);
            out->setValueOn(i, true);
        }
        inside[n] = std::move(out);
    });
    for (auto& leaf : inside)
        if (leaf) mask->addLeaf(leaf.release());
    return mask;
}

namespace {

/// Domain cells inside the liquid; deep interior as tiles.
BoolTree::Ptr interiorMask(const FloatGrid& surface, const Coord& cells, float iso)
{
    BoolTree::Ptr mask = levelSetInterior(surface.tree(), iso);
    clipSparse(*mask, CoordBBox(Coord(0), cells - Coord(1)));  // liquid exists only in the domain
    return mask;
}

} // namespace

BoolTree::Ptr liquidCells(const FloatGrid& surface, const Coord& cells, float iso)
{
    BoolTree::Ptr mask = interiorMask(surface, cells, iso);
    mask->voxelizeActiveTiles();
    return mask;
}

BoolTree::Ptr simulatedLiquidCells(const SimState& s, float iso)
{
    if (s.reservoirTop <= 0) return liquidCells(*s.surface, s.cells, iso);
    BoolTree::Ptr mask = interiorMask(*s.surface, s.cells, iso);
    clipSparse(*mask, CoordBBox(Coord(0, s.reservoirTop, 0), s.cells - Coord(1)));
    mask->voxelizeActiveTiles();
    return mask;
}

int reservoirTopRow(const Scene& scene)
{
    if (!(scene.liquid.activeDepth > 0)) return 0;
    const DomainSpec& d = scene.domain;
    double top = std::numeric_limits<double>::infinity();
    for (const ShapeSpec& shape : scene.liquid.initial)
        if (shape.type == ShapeSpec::Type::Ocean)
            top = std::min(top, shape.ocean.level - scene.liquid.activeDepth);
    if (std::isinf(top)) return 0;
    return std::max(0, int(std::lround((top - d.min[1]) / d.voxelSize)));
}

double reservoirBottomFace(const Scene& scene, int reservoirTop)
{
    return scene.domain.min[1] + (reservoirTop - kLevelSetHalfWidth - 1) * scene.domain.voxelSize;
}

void imposeReservoir(SimState& s, const Scene& scene)
{
    const int top = s.reservoirTop;
    if (top <= 0) return;
    const double dx = s.voxelSize(), face = reservoirBottomFace(scene, top);
    const float background = s.surface->background();
    FloatTree& tree = s.surface->tree();
    std::vector<FloatTree::LeafNodeType*> leaves;
    for (auto leaf = tree.beginLeaf(); leaf; ++leaf)
        if (leaf->origin().y() < top) leaves.push_back(&*leaf);
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t n) {
        FloatTree::LeafNodeType& leaf = *leaves[n];
        for (Index i = 0; i < FloatTree::LeafNodeType::SIZE; ++i) {
            const Coord c = leaf.offsetToGlobalCoord(i);
            if (c.y() >= top) continue;
            const float v = float(face - (scene.domain.min[1] + (c.y() + 0.5) * dx));
            if (std::abs(v) < background) leaf.setValueOn(i, v);
            else leaf.setValueOff(i, v < 0 ? -background : background);
        }
    });
    // Markers that drifted into the reservoir would only correct the face we hold.
    ParticleSet& p = s.particles;
    const float below = float(scene.domain.min[1] + top * dx);
    std::vector<uint8_t> keep(p.size(), 1);
    const size_t removed = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, p.size()), size_t(0),
        [&](const tbb::blocked_range<size_t>& r, size_t n) {
            for (size_t i = r.begin(); i != r.end(); ++i)
                if (isMarker(p.kind[i]) && p.position[i].y() < below) { keep[i] = 0; ++n; }
            return n;
        },
        std::plus<size_t>());
    if (removed) {
        p.compact(keep);
        p.sortByLeaf(*s.xform);
    }
}

void fitVelocityTopology(SimState& state, int bandCells)
{
    BoolTree::Ptr region = simulatedLiquidCells(state);
    // A box dilation (NN_FACE_EDGE_VERTEX, bandCells times), one pass per axis.
    if (bandCells > 0 && bandCells < 8) dilateBox(*region, bandCells);
    else if (bandCells > 0)
        tools::dilateActiveValues(*region, bandCells, tools::NN_FACE_EDGE_VERTEX,
                                  tools::IGNORE_TILES);
    // Clip to the domain cells plus one layer on the + sides (they hold the + boundary faces).
    const CoordBBox keep(Coord(0), state.cells);
    clipSparse(*region, keep);
    region->voxelizeActiveTiles();

    Vec3fTree& vel = state.velocity->tree();
    vel.topologyIntersection(*region);  // drop faces that left the band
    vel.topologyUnion(*region);         // add new faces (value: background = 0)
    tools::pruneInactive(vel);
    vel.voxelizeActiveTiles();
}

double liquidCfl(const Scene& scene)
{
    const double cfl = scene.time.effectiveCfl();
    if (!scene.spray.twoWay()) return cfl;
    return std::min(cfl, std::min(scene.spray.cfl, scene.time.maxCfl));
}

int extrapolationCells(const Scene& scene)
{
    if (scene.solver.extrapolationCells > 0) return scene.solver.extrapolationCells;
    return int(std::ceil(liquidCfl(scene))) + 2;
}

double cflStepLength(double fastest, double gravity, double dx, double cfl)
{
    const double speed = fastest + std::sqrt(gravity * dx);
    if (!(speed > 0)) return std::numeric_limits<double>::infinity();
    const double linear = cfl * dx / speed;
    // (u + g dt) dt = cfl dx in its cancellation-free form.
    const double quadratic =
        2 * cfl * dx / (fastest + std::sqrt(fastest * fastest + 4 * gravity * cfl * dx));
    return std::min(linear, quadratic);
}

double liquidVolume(const SimState& s)
{
    // The whole liquid, reservoir included; the interior stays tiles (a deep sea costs its band).
    BoolTree::Ptr inside = interiorMask(*s.surface, s.cells, 0.0f);
    const FloatTree& phiTree = s.surface->tree();
    const double dx = s.voxelSize();
    // The liquid's phi continues into colliders (see advect); those cells hold no liquid. Cells
    // within a cell of a collider's surface count the sub-samples that are liquid and outside
    // the solid; cells deeper in the solid count nothing.
    BoolTree::Ptr solid, nearSolid;
    double nearSum = 0;
    if (s.collider) {
        const FloatTree& solidTree = s.collider->tree();
        solid = levelSetInterior(solidTree, 0.0f);
        nearSolid = std::make_shared<BoolTree>(false);
        tree::LeafManager<const FloatTree> solidLeaves(solidTree);
        std::vector<BoolTree::LeafNodeType*> nearLeaves(solidLeaves.leafCount(), nullptr);
        solidLeaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
            auto out = std::make_unique<BoolTree::LeafNodeType>(leaf.origin(), false);
            bool any = false;
            for (auto it = leaf.cbeginValueOn(); it; ++it)
                if (std::abs(*it) < dx && s.inDomain(it.getCoord())) {
                    out->setValueOn(it.pos());
                    any = true;
                }
            if (any) nearLeaves[n] = out.release();
        });
        for (BoolTree::LeafNodeType* leaf : nearLeaves)
            if (leaf) nearSolid->addLeaf(leaf);
        solid->topologyUnion(*nearSolid);
        inside->topologyDifference(*solid);
        tree::LeafManager<const BoolTree> near(*nearSolid);
        nearSum = tbb::parallel_deterministic_reduce(
            near.leafRange(), 0.0,
            [&](const auto& range, double sum) {
                tree::ValueAccessor<const FloatTree> phi(phiTree), sol(solidTree);
                for (auto leaf = range.begin(); leaf; ++leaf)
                    for (auto it = leaf->cbeginValueOn(); it; ++it)
                        if (phi.getValue(it.getCoord()) < dx)  // else no liquid reaches it
                            sum += cellLiquidFractionOutsideSolid(phi, sol, it.getCoord(), dx);
                return sum;
            },
            std::plus<double>());
    }
    // Band voxels in the domain count by their sub-sampled fraction; interior (inactive) liquid
    // cells count fully. The sums are deterministic reductions: fractions are no longer
    // multiples of 1/64, and volume control must read the same number on every run.
    tree::LeafManager<const FloatTree> band(phiTree);
    const double bandCells = tbb::parallel_deterministic_reduce(
        band.leafRange(), 0.0,
        [&](const auto& range, double sum) {
            std::optional<tree::ValueAccessor<const BoolTree>> solidAcc;
            if (solid) solidAcc.emplace(*solid);
            tree::ValueAccessor<const FloatTree> phi(phiTree);
            for (auto leaf = range.begin(); leaf; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it; ++it)
                    if (s.inDomain(it.getCoord()) &&
                        !(solidAcc && solidAcc->isValueOn(it.getCoord())))
                        sum += cellLiquidFraction(phi, it.getCoord(), dx);
            return sum;
        },
        std::plus<double>());
    inside->topologyDifference(phiTree);
    return (bandCells + nearSum + double(inside->activeVoxelCount())) * dx * dx * dx;
}

double liquidVolumeIn(const SimState& s, const CoordBBox& boxIn)
{
    CoordBBox box = boxIn;
    box.intersect(s.cellBox());
    if (box.empty()) return 0.0;
    const double dx = s.voxelSize();
    const double cells = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<int>(box.min().x(), box.max().x() + 1), 0.0,
        [&](const tbb::blocked_range<int>& r, double sum) {
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            std::optional<tree::ValueAccessor<const FloatTree>> solid;
            if (s.collider) solid.emplace(s.collider->tree());
            for (int i = r.begin(); i != r.end(); ++i)
                for (int j = box.min().y(); j <= box.max().y(); ++j)
                    for (int k = box.min().z(); k <= box.max().z(); ++k) {
                        const Coord c(i, j, k);
                        if (solid) {
                            const float d = solid->getValue(c);
                            if (std::abs(d) < dx) {
                                if (phi.getValue(c) < dx)
                                    sum += cellLiquidFractionOutsideSolid(phi, *solid, c, dx);
                                continue;
                            }
                            if (d < 0) continue;
                        }
                        sum += cellLiquidFraction(phi, c, dx);
                    }
            return sum;
        },
        std::plus<double>());
    return cells * dx * dx * dx;
}

double maxVelocity(const Vec3fGrid& velocity)
{
    tree::LeafManager<const Vec3fTree> leaves(velocity.tree());
    return tbb::parallel_reduce(
        leaves.leafRange(), 0.0,
        [](const auto& range, double m) {
            for (auto leaf = range.begin(); leaf; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it; ++it)
                    for (int a = 0; a < 3; ++a) m = std::max(m, double(std::abs((*it)[a])));
            return m;
        },
        [](double a, double b) { return std::max(a, b); });
}

namespace {
template<typename TreeT, typename IsBad>
bool anyActive(const TreeT& tree, IsBad isBad)
{
    tree::LeafManager<const TreeT> leaves(tree);
    return tbb::parallel_reduce(
        leaves.leafRange(), false,
        [&](const auto& range, bool bad) {
            for (auto leaf = range.begin(); leaf && !bad; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it && !bad; ++it) bad = isBad(*it);
            return bad;
        },
        [](bool a, bool b) { return a || b; });
}
} // namespace

bool hasNonFinite(const FloatGrid& grid)
{
    return anyActive(grid.tree(), [](float v) { return !std::isfinite(v); });
}

bool hasNonFinite(const Vec3fGrid& grid)
{
    return anyActive(grid.tree(), [](const Vec3f& v) {
        return !(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]));
    });
}

} // namespace spindrift
