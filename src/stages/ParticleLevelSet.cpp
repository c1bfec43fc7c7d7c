// SPDX-License-Identifier: Apache-2.0
/// @file ParticleLevelSet.cpp
/// @brief The particle level set's two stages: `advectParticles` (before `advect`, in the same
/// velocity u^n) and `correctLevelSet` (after it): correction, reinitialisation, correction,
/// radius adjustment, removal and reincorporation, deletion, and reseeding every N frames.
#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/MacSampler.h"
#include "levelset/ParticleLevelSet.h"
#include "levelset/VolumeControl.h"
#include "sph/Sph.h"
#include "stages/Stage.h"

#include <openvdb/tools/Interpolation.h>

#include <cmath>

namespace spindrift {

using namespace openvdb;

namespace {

class AdvectParticlesStage final : public Stage {
public:
    explicit AdvectParticlesStage(const Scene& scene)
        : mGravity(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                   float(scene.physics.gravity[2])),
          // Off and one-way: removed negatives fly ballistically here (one-way's SPH spray is
          // its own set). SPH-only and two-way: they are the SPH particles, moved by sphMove.
          mMoveSpray(!scene.spray.enabled() || scene.spray.oneWay()),
          mTraceCells(scene.solver.traceStepCells)
    {
    }
    const char* name() const override { return "advectParticles"; }
    void run(SimState& s, StepContext& ctx) override
    {
        const Vec3fGrid& mac = *s.velocity;
        advectParticles(s.particles, ctx.dt, mGravity, s.surface.get(),
                        [&mac] { return LeafCachedMacSampler(mac); }, mMoveSpray,
                        float(mTraceCells * s.voxelSize()));
    }

private:
    Vec3f mGravity;
    bool mMoveSpray; ///< false: SPH particles, moved by sphMove
    double mTraceCells; ///< solver.trace_step_cells: the longest RK2 sub-step, in cells
};

/// Two-way: spray that rejoins the liquid hands the grid its momentum m_p v_p (method.md 4.7's
/// impulse), as a velocity increment split over the two faces per axis of the liquid cell under
/// it. The solve never carried it: faces touching the liquid keep the grid's velocity there,
/// and the particle's volume does not become level set (a marker adds none), so counting the
/// liquid's velocity at the particle as already carried lost about a quarter of a blob's
/// momentum on impact.
void transferRejoinedMomentum(SimState& s, const Scene& scene, const RemovalLog& log)
{
    if (log.rejoinedSpray.empty()) return;
    const float share = float(0.5 / scene.spray.targetParticlesPerCell);
    const float dx = float(s.voxelSize());
    FluidBoundary fb(s, scene);
    auto phi = s.surface->getConstAccessor();
    auto phiAt = [&](const Vec3f& x) {
        return tools::BoxSampler::sample(phi, s.xform->worldToIndex(Vec3d(x)));
    };
    std::vector<Vec3f> dv;
    std::vector<Coord> cell;
    for (const auto& e : log.rejoinedSpray) {
        // The liquid cell one cell under the surface below the particle: its faces are kept by
        // the projection and the extrapolation (an air face's push would be overwritten).
        const Vec3f& x = e.position;
        Vec3f n(phiAt(x + Vec3f(0.5f * dx, 0, 0)) - phiAt(x - Vec3f(0.5f * dx, 0, 0)),
                phiAt(x + Vec3f(0, 0.5f * dx, 0)) - phiAt(x - Vec3f(0, 0.5f * dx, 0)),
                phiAt(x + Vec3f(0, 0, 0.5f * dx)) - phiAt(x - Vec3f(0, 0, 0.5f * dx)));
        if (n.length() > 1e-12f) n.normalize();
        Coord c = s.xform->worldToIndexCellCentered(Vec3d(x - (phiAt(x) + dx) * n));
        if (!fb.isLiquid(c)) {
            Coord best = c;
            float deepest = 0;
            for (int a = 0; a < 3; ++a)
                for (int side = -1; side <= 1; side += 2) {
                    Coord b = c;
                    b[a] += side;
                    if (fb.isLiquid(b) && fb.phi(b) < deepest) {
                        deepest = fb.phi(b);
                        best = b;
                    }
                }
            c = best;
        }
        if (!fb.isLiquid(c)) continue; // no liquid near: nothing to push
        dv.push_back(share * e.velocity);
        cell.push_back(c);
    }
    auto acc = s.velocity->getAccessor();
    for (size_t k = 0; k < dv.size(); ++k) {
        const Coord c = cell[k];
        for (int a = 0; a < 3; ++a) {
            Coord hi = c;
            hi[a] += 1;
            for (const Coord& f : {c, hi}) {
                Vec3f v = acc.getValue(f);
                v[a] += dv[k][a];
                acc.setValue(f, v);
            }
        }
    }
}

/// Bubbles that reach the surface become foam at their position, at the surface's velocity.
void spawnFoam(SimState& s, const RemovalLog& log)
{
    if (log.surfacedBubbles.empty()) return;
    MacSampler u(*s.velocity);
    for (const auto& e : log.surfacedBubbles)
        s.foam.add(e.position, u(e.position), float(0.5 * s.voxelSize()), ParticleKind::Foam);
}

class CorrectLevelSetStage final : public Stage {
public:
    explicit CorrectLevelSetStage(const Scene& scene)
        : mSettings(PlsSettings::fromScene(scene)), mReseedFrames(scene.pls.reseedFrames),
          mFps(scene.time.fps)
    {
    }
    const char* name() const override { return "correctLevelSet"; }

    void run(SimState& s, StepContext& ctx) override
    {
        FloatGrid& phi = *s.surface;
        ParticleSet& p = s.particles;
        const FloatGrid* solid = s.collider.get();
        correctWithEscapedMarkers(phi, p, solid);
        const CoordBBox cells = s.cellBox();
        reinitialize(phi, &cells, solid ? &solid->tree() : nullptr);
        MarkerPhi read; // settle's phi at the markers, but where the correction changed it
        correctWithEscapedMarkers(phi, p, solid, &read);
        const Vec3fGrid& mac = *s.velocity;
        RemovalLog log;
        const SpraySpec& spray = ctx.scene.spray;
        log.rejoinSpray = !(spray.twoWay() || spray.coupling == SpraySpec::Coupling::SphOnly) ||
                          spray.reincorporation.active(s.time);
        const BBoxd domain(s.xform->indexToWorld(Vec3d(-0.5)),
                           s.xform->indexToWorld(s.cells.asVec3d() - Vec3d(0.5)));
        const auto sampleVelocity = [&mac](const Vec3f& x) { return MacSampler(mac)(x); };
        settleMarkers(phi, p, mSettings, sampleVelocity, &log, domain, solid, &read);
        if (sph::removedBecomeSph(spray)) {
            // The SPH particles are their own set: the same rules over it (reincorporation, the
            // domain), then this step's removed negatives join it and rejoined spray leaves it.
            settleMarkers(phi, s.spray, mSettings, sampleVelocity, &log, domain, solid);
            const size_t removed = p.moveKindTo(ParticleKind::Spray, s.spray);
            const size_t rejoined = s.spray.moveKindTo(ParticleKind::Negative, p);
            bookSprayExchange(s, ctx.scene, double(rejoined) - double(removed));
            if (removed || rejoined || s.spray.buckets.empty()) s.spray.sortByLeaf(*s.xform);
        }
        if (spray.oneWay())
            for (const auto& e : log.removedNegative) s.sprayPending.push_back(e.id);
        if (spray.twoWay()) transferRejoinedMomentum(s, ctx.scene, log);
        if (spray.enabled() && spray.foamLifetime > 0) spawnFoam(s, log);

        // Reseed when the step ends a frame that is a multiple of reseed_frames.
        const int frameEnd = int(std::floor((s.time + ctx.dt) * mFps + 1e-6));
        if (mReseedFrames > 0 && frameEnd - s.lastReseedFrame >= mReseedFrames) {
            deleteFarAndSurplus(phi, p, mSettings, /*surplus=*/true);
            seedMarkers(phi, s.cellBox(), p, mSettings,
                        uint64_t(frameEnd), solid);
            s.lastReseedFrame = frameEnd;
        }
        // Sorted for the cache and the checkpoint at a frame's end. Between, the markers stay
        // grouped by the leaf they were sorted into (compaction keeps the order, seeds arrive
        // leaf by leaf), and nothing reads their order but the leaf-cached samplers, whose
        // blocks' halos serve markers a cell or two away: the results are the same, and a
        // sort per substep cost more than the samplers' extra misses.
        if (ctx.endsFrame) p.sortByLeaf(*s.xform);
    }

private:
    PlsSettings mSettings;
    int mReseedFrames;
    double mFps;
};

} // namespace

std::unique_ptr<Stage> makeAdvectParticlesStage(const Scene& scene)
{
    return std::make_unique<AdvectParticlesStage>(scene);
}
std::unique_ptr<Stage> makeCorrectLevelSetStage(const Scene& scene)
{
    return std::make_unique<CorrectLevelSetStage>(scene);
}

} // namespace spindrift
