// SPDX-License-Identifier: Apache-2.0
/// @file BoundaryLayer.cpp
/// @brief `boundaryLayer` (liquid.boundary_layer): relaxation zones that blend the level set
/// and the velocity toward the analytic sea, so waves enter and leave the domain without
/// reflecting.
///
/// Within `width` of a chosen side, at a point a fraction chi of the way from the layer's inner
/// edge (chi = 0) to the side (chi = 1), each step moves phi and u the fraction
/// w(chi) (1 - exp(-dt / time_constant)) of the way to the sea's, with Jacobsen, Fuhrman and
/// Fredsoe's weight w = (exp(chi^2) - 1) / (e - 1) (core/RelaxationZone.h): it rises smoothly from the
/// working zone, so the layer's own edge reflects little, and reaches full strength at the side.
/// The sea is the ocean in liquid.initial at the step's end: its waves enter from a layer and are
/// absorbed by one on the far side, and a sea without waves simply absorbs. Runs after the
/// level set has moved and before the forces; the projection then makes the blend divergence
/// free. Markers inside a layer are deleted (they would correct phi back toward the simulated
/// surface), and volume control's target follows what the layers bring in or take out.
/// An open side behind a layer opens onto the sea (DomainSpec::seaSide): a wall whose faces
/// move with the sea's velocity, set here, so the waves' water crosses it.
/// The work is the layers' leaves only (and the sea sides' liquid faces).
#include "core/Fields.h"
#include "core/Ocean.h"
#include "core/RelaxationZone.h"
#include "core/Window.h"
#include "stages/Stage.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <vector>

namespace spindrift {

using namespace openvdb;

namespace {

/// What a thread knows of the sea over the 8 x 8 columns of the leaf it is in, @a N kinds of
/// column (face orientations): valid for one stage, time and leaf, cleared when they change.
template<typename T, int N>
struct LeafColumns {
    const void* stage = nullptr;
    double t = -1;
    Coord leaf{std::numeric_limits<int>::max()};
    std::optional<T> column[N][8][8];

    std::optional<T>& at(const void* owner, double time, const Coord& c, int kind)
    {
        const Coord origin = c & ~7;
        if (stage != owner || t != time || leaf != origin) {
            stage = owner;
            t = time;
            leaf = origin;
            for (auto& a : column)
                for (auto& b : a)
                    for (auto& x : b) x.reset();
        }
        return column[kind][c.x() & 7][c.z() & 7];
    }
};

class BoundaryLayerStage final : public Stage {
public:
    explicit BoundaryLayerStage(const Scene& scene)
        : mSpec(scene.liquid.boundaryLayer), mSea(firstOcean(scene.liquid)),
          mLevel(firstOcean(scene.liquid).level),
          mMin(scene.domain.min), mMax(scene.domain.max), mSeaSide(scene.domain.seaSide)
    {
        for (bool open : mSeaSide) mOpenSides = mOpenSides || open;
    }
    const char* name() const override { return "boundaryLayer"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const Window window = windowOf(s); // domain.follow moves it
        mMin = window.min;
        mMax = window.max;
        const double t = s.time + ctx.dt;
        const double rate = 1.0 - std::exp(-ctx.dt / mSpec.timeConstant);
        const CoordBBox region = layerCells(s);
        const double before = liquidVolumeIn(s, region);
        relaxLevelSet(s, t, rate);
        relaxVelocity(s, t, rate);
        if (mOpenSides) s.seaVelocity = seaSideVelocity(s, t);
        deleteMarkers(s.particles);
        s.volumeTarget += liquidVolumeIn(s, region) - before;
    }

private:
    /// w(chi) at world @a p: 0 outside every layer, rising to 1 at a chosen side.
    double weight(const Vec3d& p) const
    {
        return relaxationWeight(mSpec, mMin, mMax, p[0], p[2]);
    }
    /// True if leaf box @a box (index) reaches into a layer.
    bool touches(const SimState& s, const CoordBBox& box) const
    {
        const Vec3d lo = s.xform->indexToWorld(box.min().asVec3d() - Vec3d(0.5));
        const Vec3d hi = s.xform->indexToWorld(box.max().asVec3d() + Vec3d(0.5));
        const double w = mSpec.width;
        return (mSpec.sides[0] && lo[0] < mMin[0] + w) || (mSpec.sides[1] && hi[0] > mMax[0] - w) ||
               (mSpec.sides[2] && lo[2] < mMin[2] + w) || (mSpec.sides[3] && hi[2] > mMax[2] - w);
    }
    /// The cells whose measured volume the blend can change: the level set's active voxels in
    /// the layers' leaves, a cell around (the measure reads its neighbours).
    CoordBBox layerCells(const SimState& s) const
    {
        CoordBBox box;
        for (auto leaf = s.surface->tree().cbeginLeaf(); leaf; ++leaf) {
            const CoordBBox b = leaf->getNodeBoundingBox();
            if (touches(s, b)) leaf->evalActiveBoundingBox(box, true);
        }
        if (!box.empty()) box.expand(1);
        return box;
    }

    /// @a visit(it, c) for every active voxel of @a tree, in parallel over the leaves that reach
    /// into a layer, that lies in the domain, above the reservoir (it keeps its face) and outside
    /// the colliders.
    template<typename TreeT, typename Visit>
    void forEachLayerVoxel(const SimState& s, TreeT& tree, const Visit& visit) const
    {
        const int top = s.reservoirTop;
        tree::LeafManager<TreeT> leaves(tree);
        leaves.foreach([&](typename TreeT::LeafNodeType& leaf, size_t) {
            if (!touches(s, leaf.getNodeBoundingBox())) return;
            std::optional<tree::ValueAccessor<const FloatTree>> solid;
            if (s.collider) solid.emplace(s.collider->tree());
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                if (c.y() < top || !s.inDomain(c)) continue;
                if (solid && solid->getValue(c) < 0) continue;
                visit(it, c);
            }
        });
    }

    void relaxLevelSet(SimState& s, double t, double rate) const
    {
        const double background = s.surface->background();
        forEachLayerVoxel(s, s.surface->tree(), [&](auto& it, const Coord& c) {
            const Vec3d p = s.xform->indexToWorld(c);
            const double a = rate * weight(p);
            if (a <= 0) return;
            // The sea's surface once per column of the leaf (a spectrum's is most of the
            // stage's cost): (y - level - eta) / sqrt(1 + |grad eta|^2), as surfaceDistance.
            struct Surface {
                double height, norm;
            };
            thread_local LeafColumns<Surface, 1> columns;
            std::optional<Surface>& col = columns.at(this, t, c, 0);
            if (!col) {
                const auto r = mSea.surface(p[0], p[2], t);
                col = Surface{mLevel + r[0], std::sqrt(1 + r[1] * r[1] + r[2] * r[2])};
            }
            const double target =
                std::clamp((p[1] - col->height) / col->norm, -background, background);
            it.setValue(float(*it + a * (target - *it)));
        });
    }

    void relaxVelocity(SimState& s, double t, double rate) const
    {
        forEachLayerVoxel(s, s.velocity->tree(), [&](auto& it, const Coord& c) {
            // The sea's columns once per leaf, per face orientation (an x-face's column lies
            // half a cell from the cell's): a spectrum's chop is inverted there, not per face.
            thread_local LeafColumns<OceanField::Column, 3> columns;
            Vec3f u = *it;
            for (int axis = 0; axis < 3; ++axis) {
                Vec3d face = c.asVec3d();
                face[axis] -= 0.5; // the MAC face on the cell's negative side
                const Vec3d p = s.xform->indexToWorld(face);
                const double a = rate * weight(p);
                if (a <= 0) continue;
                auto& col = columns.at(this, t, c, axis);
                if (!col) col = mSea.column(p[0], p[2], t);
                const double target = mSea.velocity(*col, p[1], axis);
                u[axis] = float(u[axis] + a * (target - u[axis]));
            }
            it.setValue(u);
        });
    }

    /// The sea's normal velocity at time @a t on the faces of the sides that open onto it
    /// (DomainSpec::seaSide), for the cells next to them that are liquid or within a cell of
    /// it: the pressure solve and the extrapolation read them as a wall's velocity, so the waves
    /// and their water cross the side as the layer's weight 1 there says they should.
    Vec3fGrid::Ptr seaSideVelocity(const SimState& s, double t) const
    {
        struct Face {
            Coord voxel;
            float u;
        };
        auto grid = Vec3fGrid::create(Vec3f(0));
        grid->setTransform(s.xform->copy());
        grid->setGridClass(GRID_STAGGERED);
        tree::ValueAccessor<Vec3fTree> out(grid->tree());
        const float near = float(s.voxelSize());
        for (int side : {0, 1, 4, 5}) {
            if (!mSeaSide[side]) continue;
            const int a = side / 2, b = a == 0 ? 2 : 0;
            const int inside = side % 2 == 0 ? 0 : s.cells[a] - 1;
            const int faceIndex = side % 2 == 0 ? 0 : s.cells[a];
            std::vector<std::vector<Face>> columns(size_t(s.cells[b]));
            tbb::parallel_for(0, s.cells[b], [&](int n) {
                tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
                Coord c;
                c[a] = inside;
                c[b] = n;
                std::optional<OceanField::Column> col;
                for (c[1] = s.reservoirTop; c[1] < s.cells[1]; ++c[1]) {
                    if (!(phi.getValue(c) < near)) continue;
                    Coord f = c;
                    f[a] = faceIndex;
                    Vec3d face = f.asVec3d();
                    face[a] -= 0.5;
                    const Vec3d p = s.xform->indexToWorld(face);
                    if (!col) col = mSea.column(p[0], p[2], t);
                    columns[size_t(n)].push_back({f, float(mSea.velocity(*col, p[1], a))});
                }
            });
            for (const auto& column : columns)
                for (const Face& f : column) {
                    Vec3f u = out.getValue(f.voxel);
                    u[a] = f.u;
                    out.setValue(f.voxel, u);
                }
        }
        return grid;
    }

    void deleteMarkers(ParticleSet& p) const
    {
        if (p.empty()) return;
        std::vector<uint8_t> keep(p.size(), 1);
        std::atomic<bool> any{false};
        tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 4096), [&](const auto& r) {
            for (size_t i = r.begin(); i != r.end(); ++i)
                if (isMarker(p.kind[i]) && weight(Vec3d(p.position[i])) > 0) {
                    keep[i] = 0;
                    any = true;
                }
        });
        if (any) p.compact(keep);
    }

    BoundaryLayerSpec mSpec;
    OceanField mSea;
    double mLevel; ///< the sea's still level (m)
    Vec3 mMin, mMax;
    std::array<bool, 6> mSeaSide;
    bool mOpenSides = false;
};

} // namespace

std::unique_ptr<Stage> makeBoundaryLayerStage(const Scene& scene)
{
    return std::make_unique<BoundaryLayerStage>(scene);
}

} // namespace spindrift
