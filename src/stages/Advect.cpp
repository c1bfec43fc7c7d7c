// SPDX-License-Identifier: Apache-2.0
/// @file Advect.cpp
/// @brief `advect`: move the level set and the MAC velocity through the current velocity.
///
/// Velocity: modified MacCormack (Selle, Fedkiw, Kim, Liu, Rossignac 2008): forward and backward
/// semi-Lagrangian steps, error correction, clamped to the forward stencil's extrema; within
/// `solver.maccormack_band` cells of the interface or a collider it falls back to first-order
/// semi-Lagrangian (Losasso et al. 2008, section III). Level set: semi-Lagrangian with an RK2
/// trace on a band dilated by the step's displacement, then reinitialised to |grad phi| = 1.
#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "core/MacSampler.h"
#include "core/Rk2Path.h"
#include "core/SolidExtension.h"
#include "stages/Stage.h"
#include "levelset/VolumeControl.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <optional>
#include <cmath>

namespace spindrift {

using namespace openvdb;

namespace {

/// Clamp an index-space point to the domain's cell centres' hull (walls and open sides alike:
/// values beyond the domain are never trusted).
Vec3d clampToDomain(Vec3d p, const Coord& cells)
{
    for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a], -0.5, cells[a] - 0.5);
    return p;
}

/// RK2 back-trace of index position @a p over @a h = dt/dx (index units per m/s), in sub-steps
/// that each cross at most @a maxCells cells (`solver.trace_step_cells`; a single midpoint
/// step across many cells lost 20 % of a dam break at CFL 50). A trace shorter than that is the
/// one RK2 step, with no extra samples. @a vel is a VelocityBlock.
Vec3d traceBack(VelocityBlock& vel, const Vec3d& p, double h, const Coord& cells, double maxCells)
{
    return rk2Path(p, -h, maxCells, [&](const Vec3d& x) { return vel.velocity(x); },
                   [&](const Vec3d& x) { return clampToDomain(x, cells); });
}

/// Index position of voxel @a ijk's face on its negative @a axis side, ijk - 0.5 e_axis (where
/// the MAC grid stores component @a axis).
Vec3d faceOf(const Coord& ijk, int axis)
{
    Vec3d p = ijk.asVec3d();
    p[axis] -= 0.5;
    return p;
}

/// traceBack of the three faces of cell @a ijk (ijk - 0.5 e_a), their samples interleaved
/// (VelocityBlock::velocities): each face ends where traceBack would take it.
void traceFaces(VelocityBlock& vel, const Coord& ijk, double h, const Coord& cells,
                double maxCells, Vec3d (&p)[3])
{
    for (int a = 0; a < 3; ++a) p[a] = faceOf(ijk, a);
    rk2Paths<3>(
        p, -h, maxCells, [&](const Vec3d(&x)[3], Vec3d(&v)[3]) { vel.velocities(x, v); },
        [&](const Vec3d& x) { return vel.velocity(x); },
        [&](const Vec3d& x) { return clampToDomain(x, cells); });
}

/// The halo a leaf's velocity block needs for traces of up to @a cellsMoved cells (a stencil
/// reaches one cell beyond the trace's end); longer traces fall back to the tree.
int traceHalo(double cellsMoved) { return std::clamp(int(std::ceil(cellsMoved)) + 1, 2, 6); }

class AdvectStage final : public Stage {
public:
    explicit AdvectStage(const Scene& scene)
        : mMacCormack(scene.solver.velocityAdvection == SolverSpec::Advection::MacCormack),
          mReinitialize(!scene.pls.enabled), mBand(scene.solver.maccormackBand),
          mExtrapolation(extrapolationCells(scene)), mTraceCells(scene.solver.traceStepCells),
          // Two-way's solve holds SPH faces in the air: every face is traced there.
          mAirCells(scene.spray.twoWay()
                        ? 0.0
                        : kAirFaceCells + (scene.physics.vorticity > 0 ? 2.0 : 0.0))
    {
        for (int i = 0; i < 6; ++i) mWalls[i] = scene.domain.boundary[i] == BoundaryType::Wall;
    }
    const char* name() const override { return "advect"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const double h = ctx.dt / s.voxelSize();
        // What u^n carries out through open sides leaves the liquid volume's target too.
        s.volumeTarget = std::max(0.0, s.volumeTarget - ctx.dt * openSideOutflow(s, ctx.scene));
        const double cellsMoved = maxVelocity(*s.velocity) * std::abs(h);
        // The level set first: the faces it leaves far from liquid need no trace. MacCormack's
        // band is judged on phi^n.
        const FloatTree::ConstPtr phiOld = s.surface->treePtr();
        advectLevelSet(s, h, cellsMoved);
        Vec3fTree::Ptr velocity = advectVelocity(s, *phiOld, h, cellsMoved);
        s.velocity->setTree(velocity);
        fitVelocityTopology(s, mExtrapolation);
    }

private:
    /// Modified MacCormack on the faces: one forward trace per face gives the semi-Lagrangian
    /// value and the clamp's extrema together; the backward step and the correction run only on
    /// the faces that take it (beyond `maccormack_band` of the interface and colliders, judged
    /// on @a phiOld). Faces whose two cells both lie `mAirCells` or more into the air of the new
    /// level set keep u^n: the extrapolation overwrites every face that is not a liquid cell's
    /// before anything reads it, so tracing the velocity band's outer layers was wasted.
    Vec3fTree::Ptr advectVelocity(const SimState& s, const FloatTree& phiOld, double h,
                                  double cellsMoved) const
    {
        using LeafT = Vec3fTree::LeafNodeType;
        const Vec3fTree& u0 = s.velocity->tree();
        const int halo = traceHalo(cellsMoved);
        auto forward = std::make_shared<Vec3fTree>(u0);
        tree::LeafManager<Vec3fTree> leaves(*forward);
        // Per leaf, for the faces MacCormack corrects: the forward stencil's extrema, and after
        // the correction the corrected value (in lo).
        struct Correction {
            util::NodeMask<LeafT::LOG2DIM> on;
            std::vector<Vec3f> lo, hi;
        };
        std::vector<Correction> corr(mMacCormack ? leaves.leafCount() : 0);
        const float bandWorld = float(mBand * s.voxelSize());
        const float airWorld = float(mAirCells * s.voxelSize());
        leaves.foreach([&](LeafT& leaf, size_t n) {
            VelocityBlock vel(u0, halo);
            vel.load(leaf.origin());
            std::optional<tree::ValueAccessor<const FloatTree>> phi, solid, phiNew;
            if (mMacCormack) {
                phi.emplace(phiOld);
                if (s.collider) solid.emplace(s.collider->tree());
            }
            if (mAirCells > 0) phiNew.emplace(s.surface->tree());
            const auto nearLiquid = [&](const Coord& c) {
                return !phiNew || phiNew->getValue(c) < airWorld;
            };
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord ijk = it.getCoord();
                // Which faces are traced: all three when the cell is near liquid, else those
                // shared with a cell below that is.
                int traced = 7;
                if (!nearLiquid(ijk)) {
                    traced = 0;
                    for (int a = 0; a < 3; ++a)
                        if (nearLiquid(ijk.offsetBy(a == 0 ? -1 : 0, a == 1 ? -1 : 0,
                                                    a == 2 ? -1 : 0)))
                            traced |= 1 << a;
                    if (traced == 0) continue;
                }
                // First order near the interface and colliders (and on partly traced cells:
                // air faces the extrapolation overwrites).
                const bool correct = mMacCormack && traced == 7 &&
                                     !(std::abs(phi->getValue(ijk)) < bandWorld) &&
                                     !(solid && solid->getValue(ijk) < bandWorld);
                Vec3f u = *it, lo(0.0f), hi(0.0f);
                Vec3d p[3];
                if (traced == 7) traceFaces(vel, ijk, h, s.cells, mTraceCells, p);
                for (int a = 0; a < 3; ++a) {
                    if (!(traced & (1 << a))) continue;
                    if (traced != 7) p[a] = traceBack(vel, faceOf(ijk, a), h, s.cells, mTraceCells);
                    u[a] = correct ? vel.component(a, p[a], &lo[a], &hi[a])
                                   : vel.component(a, p[a]);
                }
                it.setValue(u);
                if (correct) {
                    // Leaves wholly inside the band never correct: no arrays for them.
                    if (corr[n].lo.empty()) {
                        corr[n].lo.resize(LeafT::SIZE);
                        corr[n].hi.resize(LeafT::SIZE);
                    }
                    corr[n].on.setOn(it.pos());
                    corr[n].lo[it.pos()] = lo;
                    corr[n].hi[it.pos()] = hi;
                }
            }
        });
        if (!mMacCormack) return forward;

        // Backward from the forward result, then correct and clamp (into lo: forward is read
        // by the neighbours' backward samples until every leaf is done).
        leaves.foreach([&](const LeafT& leaf, size_t n) {
            Correction& c = corr[n];
            if (c.on.isOff()) return;
            VelocityBlock vel(u0, halo), fwd(*forward, halo);
            vel.load(leaf.origin());
            fwd.load(leaf.origin());
            for (auto it = c.on.beginOn(); it; ++it) {
                const Index pos = it.pos();
                const Coord ijk = leaf.offsetToGlobalCoord(pos);
                const Vec3f u = leaf.getValue(pos), uOld = vel.accessor().getValue(ijk);
                Vec3f out;
                Vec3d p[3];
                traceFaces(vel, ijk, -h, s.cells, mTraceCells, p);
                for (int a = 0; a < 3; ++a) {
                    const float uBack = fwd.component(a, p[a]);
                    const float corrected = u[a] + 0.5f * (uOld[a] - uBack);
                    out[a] = std::clamp(corrected, c.lo[pos][a], c.hi[pos][a]);
                }
                c.lo[pos] = out;
            }
        });
        leaves.foreach([&](LeafT& leaf, size_t n) {
            for (auto it = corr[n].on.beginOn(); it; ++it)
                leaf.setValueOnly(it.pos(), corr[n].lo[it.pos()]);
        });
        return forward;
    }

    void advectLevelSet(SimState& s, double h, double maxShift) const
    {
        const FloatTree& phi0 = s.surface->tree();
        const Vec3fTree& u = s.velocity->tree();
        // Ghost cells beyond walls copy the nearest domain cell (d phi / dn = 0: the surface
        // meets a wall at a right angle, so reinitialisation sees no corner to round off).
        // Beyond open sides phi >= the distance past the side plane, which drains liquid.
        const double dx = s.voxelSize();
        bool anyOpen = false;
        for (bool w : mWalls) anyOpen = anyOpen || !w;
        const int margin = int(std::ceil(kLevelSetHalfWidth)) + 1;
        const CoordBBox keep(Coord(-margin), s.cells + Coord(margin - 1));
        const CoordBBox domain = s.cellBox();
        resampleLevelSet(*s.surface, int(std::ceil(maxShift)) + 1, keep, [&] {
            return [&, in = tree::ValueAccessor<const FloatTree>(phi0),
                    vel = VelocityBlock(u, traceHalo(maxShift)),
                    // A trace ends within traceHalo - 1 cells; its samples reach 2 beyond.
                    phiBlock = LeafBlock<FloatTree>(phi0, traceHalo(maxShift) + 1),
                    solid = s.collider ? std::optional<tree::ValueAccessor<const FloatTree>>(
                                             s.collider->tree())
                                       : std::nullopt](const Coord& c) mutable -> float {
                // Inside a collider phi keeps its value until extendIntoSolid continues the
                // advected liquid into it (below).
                if (solid && solid->getValue(c) < 0) return in.getValue(c);
                Coord inside = c;
                double outside = -std::numeric_limits<double>::max();
                for (int a = 0; a < 3; ++a) {
                    if (c[a] < 0) {
                        if (mWalls[2 * a]) inside[a] = 0;
                        else outside = std::max(outside, -c[a] * dx);
                    } else if (c[a] >= s.cells[a]) {
                        if (mWalls[2 * a + 1]) inside[a] = s.cells[a] - 1;
                        else outside = std::max(outside, (c[a] - s.cells[a] + 1) * dx);
                    }
                }
                const Coord leaf = VelocityBlock::leafOf(c);
                if (!vel.loaded() || vel.leafOrigin() != leaf) {
                    vel.load(leaf);
                    phiBlock.load(leaf);
                }
                const Vec3d back = traceBack(vel, inside.asVec3d(), h, s.cells, mTraceCells);
                float v = sampleLevelSet(phiBlock, back);
                if (anyOpen) v = std::max(v, float(outside - 0.5 * dx));
                return v;
            };
        }, false);
        // Reinitialisation continues the advected liquid into the colliders first; without it,
        // that is this stage's last word.
        const FloatTree* solid = s.collider ? &s.collider->tree() : nullptr;
        if (mReinitialize) reinitializeLevelSet(*s.surface, &domain, solid);
        else if (solid) extendIntoSolid(s.surface->tree(), *solid, dx);
    }

    bool mMacCormack;
    bool mWalls[6];
    /// With the particle level set, `correctLevelSet` reinitialises after its first correction.
    bool mReinitialize;
    int mBand;
    int mExtrapolation;
    double mTraceCells;
    /// Faces with both cells at least this many cells into the air are not traced (0: all
    /// are). Two: the particle level set's correction moves the surface by under a marker
    /// radius, and the projection reads only liquid cells' faces; vorticity confinement's
    /// stencil reaches two cells more.
    double mAirCells;
    static constexpr double kAirFaceCells = 2.0;
};

} // namespace

std::unique_ptr<Stage> makeAdvectStage(const Scene& scene)
{
    return std::make_unique<AdvectStage>(scene);
}

} // namespace spindrift
