// SPDX-License-Identifier: Apache-2.0
/// @file ParticleLevelSet.cpp
/// @brief The particle level set's two stages: `advectParticles` (before `advect`, in the same
/// velocity u^n) and `correctLevelSet` (after it): correction, reinitialisation, correction,
/// radius adjustment, removal and reincorporation, deletion, and reseeding every N frames.
#include "core/Fields.h"
#include "core/MacSampler.h"
#include "levelset/ParticleLevelSet.h"
#include "stages/Stage.h"

#include <cmath>

namespace spindrift {

using namespace openvdb;

namespace {

class AdvectParticlesStage final : public Stage {
public:
    explicit AdvectParticlesStage(const Scene& scene)
        : mGravity(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                   float(scene.physics.gravity[2])),
          mMoveSpray(!scene.spray.enabled())
    {
    }
    const char* name() const override { return "advectParticles"; }
    void run(SimState& s, StepContext& ctx) override
    {
        const Vec3fGrid& mac = *s.velocity;
        advectParticles(s.particles, ctx.dt, mGravity, s.surface.get(),
                        [&mac] { return MacSampler(mac); }, mMoveSpray);
    }

private:
    Vec3f mGravity;
    bool mMoveSpray; ///< false: SPH particles, moved by sphMove
};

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
        reinitialize(phi, &cells);
        correctWithEscapedMarkers(phi, p, solid);
        adjustRadii(phi, p, mSettings);
        deleteAtLocalMaxima(phi, p);
        const Vec3fGrid& mac = *s.velocity;
        removeAndReincorporate(phi, p, mSettings,
                               [&mac](const Vec3f& x) { return MacSampler(mac)(x); });
        deleteFarAndSurplus(phi, p, mSettings, /*surplus=*/false);
        const BBoxd domain(s.xform->indexToWorld(Vec3d(-0.5)),
                           s.xform->indexToWorld(s.cells.asVec3d() - Vec3d(0.5)));
        deleteOutside(p, domain, s.collider.get());

        // Reseed when the step ends a frame that is a multiple of reseed_frames.
        const int frameEnd = int(std::floor((s.time + ctx.dt) * mFps + 1e-6));
        if (mReseedFrames > 0 && frameEnd - s.lastReseedFrame >= mReseedFrames) {
            deleteFarAndSurplus(phi, p, mSettings, /*surplus=*/true);
            seedMarkers(phi, s.cellBox(), p, mSettings,
                        uint64_t(frameEnd), solid);
            s.lastReseedFrame = frameEnd;
        }
        p.sortByLeaf(*s.xform);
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
