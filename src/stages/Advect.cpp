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
/// that each cross at most one cell: above CFL 1 a single midpoint step cuts across curved
/// streamlines, and the level set loses volume (20 % of a dam break at CFL 50). At CFL <= 1 it
/// is the one RK2 step, with no extra samples.
template<typename AccT>
Vec3d traceBack(AccT& vel, Vec3d p, double h, const Coord& cells)
{
    constexpr int kMaxSubsteps = 256;  // a CFL-256 step still ends; the last one takes the rest
    double left = h;
    for (int k = 0; k < kMaxSubsteps && left != 0.0; ++k) {
        const Vec3d v = sampleVelocity(vel, p);
        const double cellsMoved = v.length() * std::abs(left);
        double step = left;
        if (cellsMoved > 1.0 && k + 1 < kMaxSubsteps) step = left / std::ceil(cellsMoved);
        const Vec3d mid = clampToDomain(p - 0.5 * step * v, cells);
        p = clampToDomain(p - step * sampleVelocity(vel, mid), cells);
        left = step == left ? 0.0 : left - step;
    }
    return p;
}

class AdvectStage final : public Stage {
public:
    explicit AdvectStage(const Scene& scene)
        : mMacCormack(scene.solver.velocityAdvection == SolverSpec::Advection::MacCormack),
          mReinitialize(!scene.pls.enabled), mBand(scene.solver.maccormackBand),
          mExtrapolation(extrapolationCells(scene))
    {
        for (int i = 0; i < 6; ++i) mWalls[i] = scene.domain.boundary[i] == BoundaryType::Wall;
    }
    const char* name() const override { return "advect"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const double h = ctx.dt / s.voxelSize();
        // What u^n carries out through open sides leaves the liquid volume's target too.
        s.volumeTarget = std::max(0.0, s.volumeTarget - ctx.dt * openSideOutflow(s, ctx.scene));
        Vec3fTree::Ptr velocity = advectVelocity(s, h);
        advectLevelSet(s, h);
        s.velocity->setTree(velocity);
        fitVelocityTopology(s, mExtrapolation);
    }

private:
    /// Semi-Lagrangian advection of one velocity component field by @a h (may be negative for
    /// the MacCormack backward step), reading @a src and writing @a dst on dst's topology.
    static void semiLagrangian(const Vec3fTree& src, const Vec3fTree& velField, Vec3fTree& dst,
                               double h, const Coord& cells)
    {
        tree::LeafManager<Vec3fTree> leaves(dst);
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            tree::ValueAccessor<const Vec3fTree> vel(velField), in(src);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                Vec3f u;
                for (int a = 0; a < 3; ++a) {
                    Vec3d face = it.getCoord().asVec3d();
                    face[a] -= 0.5;
                    u[a] = sampleComponent(in, a, traceBack(vel, face, h, cells));
                }
                it.setValue(u);
            }
        });
    }

    Vec3fTree::Ptr advectVelocity(const SimState& s, double h) const
    {
        const Vec3fTree& u0 = s.velocity->tree();
        auto forward = std::make_shared<Vec3fTree>(u0);
        semiLagrangian(u0, u0, *forward, h, s.cells);
        if (!mMacCormack) return forward;

        // Backward step from the forward result, then correct and clamp.
        auto backward = std::make_shared<Vec3fTree>(u0);
        semiLagrangian(*forward, u0, *backward, -h, s.cells);
        const float bandWorld = float(mBand * s.voxelSize());
        tree::LeafManager<Vec3fTree> leaves(*forward);
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            tree::ValueAccessor<const Vec3fTree> vel(u0), back(*backward);
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            std::unique_ptr<tree::ValueAccessor<const FloatTree>> solid;
            if (s.collider) solid.reset(new tree::ValueAccessor<const FloatTree>(s.collider->tree()));
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord ijk = it.getCoord();
                if (std::abs(phi.getValue(ijk)) < bandWorld) continue; // first order near interface
                if (solid && solid->getValue(ijk) < bandWorld) continue; // ... and colliders
                Vec3f u = *it;
                const Vec3f uOld = vel.getValue(ijk), uBack = back.getValue(ijk);
                for (int a = 0; a < 3; ++a) {
                    Vec3d face = ijk.asVec3d();
                    face[a] -= 0.5;
                    float lo, hi;
                    sampleComponent(vel, a, traceBack(vel, face, h, s.cells), &lo, &hi);
                    const float corrected = u[a] + 0.5f * (uOld[a] - uBack[a]);
                    u[a] = std::clamp(corrected, lo, hi);
                }
                it.setValue(u);
            }
        });
        return forward;
    }

    void advectLevelSet(SimState& s, double h) const
    {
        const FloatTree& phi0 = s.surface->tree();
        const double maxShift = maxVelocity(*s.velocity) * std::abs(h);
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
                    vel = tree::ValueAccessor<const Vec3fTree>(u),
                    solid = s.collider ? std::optional<tree::ValueAccessor<const FloatTree>>(
                                             s.collider->tree())
                                       : std::nullopt](const Coord& c) mutable -> float {
                if (solid && solid->getValue(c) < 0) {
                    // Inside a collider phi copies the value just outside it, along the
                    // collider's normal, so the collider's face is no liquid surface either.
                    return valueOutsideSolid(in, *solid, c, dx);
                }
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
                const Vec3d back = traceBack(vel, inside.asVec3d(), h, s.cells);
                float v = sampleLevelSet(in, back);
                if (anyOpen) v = std::max(v, float(outside - 0.5 * dx));
                return v;
            };
        }, mReinitialize, &domain);
    }

    bool mMacCormack;
    bool mWalls[6];
    /// With the particle level set, `correctLevelSet` reinitialises after its first correction.
    bool mReinitialize;
    int mBand;
    int mExtrapolation;
};

} // namespace

std::unique_ptr<Stage> makeAdvectStage(const Scene& scene)
{
    return std::make_unique<AdvectStage>(scene);
}

} // namespace spindrift
