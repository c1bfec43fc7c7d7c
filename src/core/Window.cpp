// SPDX-License-Identifier: Apache-2.0
#include "core/Window.h"

#include "core/Colliders.h"
#include "core/Fields.h"
#include "core/Ocean.h"
#include "core/SparseClip.h"
#include "core/Tiles.h"
#include "levelset/LevelSetAdvect.h"
#include "levelset/ParticleLevelSet.h"
#include "mist/AirSim.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace spindrift {

using namespace openvdb;

Window windowOf(const SimState& s)
{
    const Vec3d lo = s.xform->indexToWorld(Vec3d(-0.5));
    const Vec3d hi = s.xform->indexToWorld(s.cells.asVec3d() - Vec3d(0.5));
    return {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
}

Coord followShift(const Scene& scene, double t)
{
    const FollowSpec& f = scene.domain.follow;
    if (!f.enabled()) return Coord(0);
    ShapeSpec keyed;
    const ShapeSpec* target = &keyed;
    if (!f.collider.empty()) {
        for (const ShapeSpec& c : scene.colliders)
            if (c.name == f.collider) target = &c;
    } else {
        keyed.motion.translate = f.translate;
    }
    const Vec3d d = rigidPoseAt(*target, t).translation - rigidPoseAt(*target, 0).translation;
    const double q = (scene.mist.enabled ? scene.mist.coarsening : 1) * scene.domain.voxelSize;
    return Coord(int(std::lround(d[0] / q)) * int(std::lround(q / scene.domain.voxelSize)), 0,
                 int(std::lround(d[2] / q)) * int(std::lround(q / scene.domain.voxelSize)));
}

template<typename GridT>
void shiftIndexSpace(GridT& grid, const Coord& delta, const math::Transform& xform)
{
    using TreeT = typename GridT::TreeType;
    using ValueT = typename TreeT::ValueType;
    using LeafT = typename TreeT::LeafNodeType;
    const TreeT& src = grid.tree();
    const ValueT background = src.background();
    auto dst = std::make_shared<TreeT>(background);
    // Tiles above the leaf level land as tiles where the moved box covers whole nodes, as
    // leaves at its edges.
    forEachTile(
        src,
        [&](const ValueT& v, bool active) { return active || !math::isExactlyEqual(v, background); },
        [&](const CoordBBox& box, Index, const ValueT& v, bool active) {
            dst->sparseFill(CoordBBox(box.min() - delta, box.max() - delta), v, active);
        },
        [](const CoordBBox&) { return true; });
    // Every leaf a moved leaf touches, each voxel read back from the source (a leaf, a tile or
    // the background there).
    for (auto leaf = src.cbeginLeaf(); leaf; ++leaf) {
        const CoordBBox b = leaf->getNodeBoundingBox();
        for (int x : {b.min().x(), b.max().x()})
            for (int y : {b.min().y(), b.max().y()})
                for (int z : {b.min().z(), b.max().z()}) dst->touchLeaf(Coord(x, y, z) - delta);
    }
    tree::LeafManager<TreeT> leaves(*dst);
    leaves.foreach([&](LeafT& leaf, size_t) {
        tree::ValueAccessor<const TreeT> acc(src);
        for (Index i = 0; i < LeafT::SIZE; ++i) {
            const Coord c = leaf.offsetToGlobalCoord(i) + delta;
            leaf.setValueOnly(i, acc.getValue(c));
            leaf.setActiveState(i, acc.isValueOn(c));
        }
    });
    grid.setTree(dst);
    grid.setTransform(xform.copy());
}

template void shiftIndexSpace(FloatGrid&, const Coord&, const math::Transform&);
template void shiftIndexSpace(Vec3fGrid&, const Coord&, const math::Transform&);

namespace {

/// The cells (new index) that enter when the window moves by @a delta: a slab per axis moved,
/// through the full height and reaching @a pad cells beyond the domain's sides (the band's
/// ghost cells behind the walls are the sea's, as the initial state makes them).
std::vector<CoordBBox> enteringCells(const Coord& cells, const Coord& delta, int pad)
{
    std::vector<CoordBBox> boxes;
    const Coord lo(-pad), hi = cells + Coord(pad - 1);
    for (int a : {0, 2}) {
        const int d = delta[a];
        if (d == 0) continue;
        CoordBBox b(lo, hi);
        if (d > 0) b.min()[a] = std::max(lo[a], cells[a] - d);
        else b.max()[a] = std::min(hi[a], -d - 1);
        boxes.push_back(b);
    }
    return boxes;
}

/// The cells (old index) the window moved by @a delta no longer covers.
std::vector<CoordBBox> leavingCells(const Coord& cells, const Coord& delta)
{
    std::vector<CoordBBox> boxes;
    for (int a : {0, 2}) {
        const int d = delta[a];
        if (d == 0) continue;
        CoordBBox b(Coord(0), cells - Coord(1));
        if (d > 0) b.max()[a] = std::min(cells[a] - 1, d - 1);
        else b.min()[a] = std::max(0, cells[a] + d);
        boxes.push_back(b);
    }
    return boxes;
}

/// The sea of @a ocean at time @a t in @a box of the level set: the band's values, inside
/// below it down to the sea's bottom face @a bottom (world y), outside above.
void fillSea(FloatGrid& surface, const OceanSpec& ocean, const OceanField& sea, double bottom,
             const CoordBBox& box, double t)
{
    const math::Transform& xf = surface.transform();
    const float bg = surface.background();
    surface.tree().sparseFill(box, bg, false); // what was there is gone
    tree::ValueAccessor<FloatTree> acc(surface.tree());
    for (int i = box.min().x(); i <= box.max().x(); ++i)
        for (int k = box.min().z(); k <= box.max().z(); ++k) {
            const Vec3d w = xf.indexToWorld(Vec3d(i, 0, k));
            const auto g = sea.slope(w[0], w[2], t);
            const double norm = std::sqrt(1 + g[0] * g[0] + g[1] * g[1]);
            const double ys = ocean.level + sea.elevation(w[0], w[2], t);
            const int top = std::min(box.max().y(),
                                     int(std::ceil(xf.worldToIndex(Vec3d(0, ys + bg * norm, 0))[1])));
            for (int j = box.min().y(); j <= top; ++j) {
                const double y = xf.indexToWorld(Vec3d(i, j, k))[1];
                const double phi = std::max((y - ys) / norm, bottom - y);
                if (std::abs(phi) < bg) acc.setValueOn(Coord(i, j, k), float(phi));
                else acc.setValueOff(Coord(i, j, k), phi < 0 ? -bg : bg);
            }
        }
}

} // namespace

void moveWindow(SimState& s, const Scene& scene, const Coord& delta, double t)
{
    if (delta == Coord(0)) return;
    const int pad = int(kLevelSetHalfWidth) + 2; // as makeInitialState's clip behind walls
    double volume = 0;
    for (const CoordBBox& b : leavingCells(s.cells, delta)) volume -= liquidVolumeIn(s, b);

    // The transform, then every grid in index space: the same world place in the moved window.
    math::Transform::Ptr xf = s.xform->copy();
    xf->postTranslate(delta.asVec3d() * s.voxelSize());
    s.xform = xf;
    s.shift += delta;
    for (FloatGrid::Ptr g : {s.surface, s.pressure, s.collider, s.sph.weight, s.sph.pressure})
        if (g) shiftIndexSpace(*g, delta, *xf);
    for (Vec3fGrid::Ptr g : {s.velocity, s.colliderVelocity, s.sph.faceWeight, s.sph.rasterised,
                             s.sph.spread, s.sph.velocity})
        if (g) shiftIndexSpace(*g, delta, *xf);
    if (s.air) {
        const int c = scene.mist.coarsening; // followShift moves in multiples of it
        shiftIndexSpace(*s.air, Coord(delta.x() / c, 0, delta.z() / c), *mist::airTransform(s, c));
    }

    // What left: the liquid beyond the sides' ghost cells, the particles outside.
    const CoordBBox cells = s.cellBox();
    const int far = 1 << 28;
    clipSparse(s.surface->tree(), CoordBBox(Coord(-pad, -far, -pad), cells.max() + Coord(pad, far, pad)));
    const Window w = windowOf(s);
    const BBoxd box(Vec3d(w.min[0], w.min[1], w.min[2]), Vec3d(w.max[0], w.max[1], w.max[2]));
    deleteOutside(s.particles, box, nullptr);
    for (ParticleSet* set : {&s.spray, &s.foam, &s.mist}) deleteOutside(*set, box, nullptr);

    // What enters: the sea (the initial state's, at time t), or air without one.
    const std::vector<CoordBBox> entering = enteringCells(s.cells, delta, pad);
    const ShapeSpec* ocean = nullptr;
    for (const ShapeSpec& shape : scene.liquid.initial)
        if (shape.type == ShapeSpec::Type::Ocean && !ocean) ocean = &shape;
    // One sea for the move (a spectrum's components and its FFT at t are built once).
    const std::optional<OceanField> sea =
        ocean ? std::optional<OceanField>(std::in_place, ocean->ocean) : std::nullopt;
    for (const CoordBBox& b : entering) {
        if (!ocean) {
            s.surface->tree().sparseFill(b, s.surface->background(), false);
            continue;
        }
        double bottom = s.reservoirTop > 0 ? reservoirBottomFace(scene, s.reservoirTop)
                                           : ocean->ocean.floor;
        if (s.reservoirTop == 0 && scene.domain.boundary[2] == BoundaryType::Wall)
            bottom -= pad * s.voxelSize();
        fillSea(*s.surface, ocean->ocean, *sea, bottom, b, t);
    }
    s.surface->tree().prune();
    outsideBeyond(s.surface->tree(), cells);
    if (s.pressure)
        for (const CoordBBox& b : entering) s.pressure->tree().sparseFill(b, 0.0f, false);

    // The velocity: the band's topology refitted, the entering faces the sea's (or still air).
    for (const CoordBBox& b : entering) s.velocity->tree().sparseFill(b, Vec3f(0.0f), false);
    fitVelocityTopology(s, extrapolationCells(scene));
    if (ocean && !ocean->ocean.waves.empty()) {
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                if (std::none_of(entering.begin(), entering.end(),
                                 [&](const CoordBBox& b) { return b.isInside(c); }))
                    continue;
                Vec3f u;
                for (int a = 0; a < 3; ++a) {
                    Vec3d face = c.asVec3d();
                    face[a] -= 0.5;
                    const Vec3d p = xf->indexToWorld(face);
                    u[a] = float(sea->velocity(Vec3{p[0], p[1], p[2]}, t, a));
                }
                it.setValue(u);
            }
        });
    }

    // Markers for the water that entered, then the reservoir's rows.
    if (scene.pls.enabled) {
        const PlsSettings pls = PlsSettings::fromScene(scene);
        const size_t before = s.particles.size();
        for (CoordBBox b : entering) {
            b.intersect(cells);
            if (!b.empty())
                seedMarkers(*s.surface, b, s.particles, pls,
                            uint64_t(std::llround(t * 1e6)) + 11, s.collider.get());
        }
        if (s.particles.size() != before) adjustRadii(*s.surface, s.particles, pls);
    }
    for (ParticleSet* set : {&s.particles, &s.spray, &s.foam, &s.mist}) set->sortByLeaf(*xf);
    if (s.reservoirTop > 0) imposeReservoir(s, scene);

    for (CoordBBox b : entering) {
        b.intersect(cells);
        if (!b.empty()) volume += liquidVolumeIn(s, b);
    }
    s.volumeTarget += volume;
}

} // namespace spindrift
