// SPDX-License-Identifier: Apache-2.0
/// @file Foam.cpp
/// @brief `foam`: surfaced bubbles float on the liquid. Each foam particle moves with the grid
/// velocity and is put back on the surface (x -= phi n), so it never sinks below it; over a
/// liquid that has fallen away (phi > 2 dx) it falls ballistically. It dies after
/// spray.foam_lifetime seconds, outside the domain or inside a collider.
#include "core/MacSampler.h"
#include "stages/Stage.h"

#include <openvdb/tools/Interpolation.h>

#include <tbb/parallel_for.h>

#include <optional>

namespace spindrift {

using namespace openvdb;

namespace {

class FoamStage final : public Stage {
public:
    explicit FoamStage(const Scene& scene)
        : mLifetime(float(scene.spray.foamLifetime)),
          mGravity(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                   float(scene.physics.gravity[2]))
    {
    }
    const char* name() const override { return "foam"; }

    void run(SimState& s, StepContext& ctx) override
    {
        ParticleSet& f = s.foam;
        if (f.empty()) return;
        const float h = float(ctx.dt), dx = float(s.voxelSize());
        const BBoxd domain(s.xform->indexToWorld(Vec3d(-0.5)),
                           s.xform->indexToWorld(s.cells.asVec3d() - Vec3d(0.5)));
        std::vector<uint8_t> keep(f.size(), 1);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, f.size(), 512), [&](const auto& r) {
            MacSampler u(*s.velocity);
            auto phi = s.surface->getConstAccessor();
            std::optional<FloatGrid::ConstAccessor> solid;
            if (s.collider) solid.emplace(s.collider->getConstAccessor());
            auto sample = [&](const Vec3f& x) {
                return tools::BoxSampler::sample(phi, s.xform->worldToIndex(Vec3d(x)));
            };
            for (size_t i = r.begin(); i != r.end(); ++i) {
                Vec3f& x = f.position[i];
                Vec3f& v = f.velocity[i];
                if (sample(x) < 2 * dx) {
                    v = u(x);
                    x += h * v;
                    // Back onto the surface along the normal (two projections: phi is trilinear).
                    for (int it = 0; it < 2; ++it) {
                        const float d = sample(x);
                        Vec3f g(sample(x + Vec3f(0.5f * dx, 0, 0)) - sample(x - Vec3f(0.5f * dx, 0, 0)),
                                sample(x + Vec3f(0, 0.5f * dx, 0)) - sample(x - Vec3f(0, 0.5f * dx, 0)),
                                sample(x + Vec3f(0, 0, 0.5f * dx)) - sample(x - Vec3f(0, 0, 0.5f * dx)));
                        const float len = g.length();
                        if (len < 1e-12f || std::abs(d) > 2 * dx) break;
                        x -= d * (g / len);
                    }
                } else {
                    x += h * v + (0.5f * h * h) * mGravity;
                    v += h * mGravity;
                }
                f.age[i] += h;
                if (f.age[i] > mLifetime || !domain.isInside(Vec3d(x))) keep[i] = 0;
                else if (solid && tools::BoxSampler::sample(*solid, s.xform->worldToIndex(Vec3d(x))) < 0)
                    keep[i] = 0;
            }
        });
        if (std::find(keep.begin(), keep.end(), 0) != keep.end()) f.compact(keep);
    }

private:
    float mLifetime;
    Vec3f mGravity;
};

} // namespace

std::unique_ptr<Stage> makeFoamStage(const Scene& scene) { return std::make_unique<FoamStage>(scene); }

} // namespace spindrift
