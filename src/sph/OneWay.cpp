// SPDX-License-Identifier: Apache-2.0
/// @file OneWay.cpp
/// @brief The one-way spray's frame pass, and spray seeded from the fast, thin liquid surface.
#include "sph/OneWay.h"

#include "sph/Hash.h"

#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/MacSampler.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>

namespace spindrift::sph {

using namespace openvdb;

namespace {


double maxParticleSpeed(const ParticleSet& p)
{
    return tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, p.size()), 0.0,
        [&](const tbb::blocked_range<size_t>& r, double m) {
            for (size_t i = r.begin(); i != r.end(); ++i)
                for (int a = 0; a < 3; ++a) {
                    const double v = std::abs(double(p.velocity[i][a]));
                    if (!(v <= m)) m = std::isfinite(v) ? v : std::nan("");
                    if (std::isnan(m)) return m;
                }
            return m;
        },
        [](double a, double b) { return std::isnan(a) || std::isnan(b) ? std::nan("") : std::max(a, b); });
}

/// Delete the particles whose position is inside the liquid (phi < 0): the liquid has them.
size_t absorbIntoLiquid(SimState& view)
{
    ParticleSet& p = view.spray;
    std::vector<uint8_t> keep(p.size(), 1);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        auto acc = view.surface->getConstAccessor();
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d ijk = view.xform->worldToIndex(Vec3d(p.position[i]));
            if (tools::BoxSampler::sample(acc, ijk) < 0) keep[i] = 0;
        }
    });
    const size_t before = p.size();
    if (std::find(keep.begin(), keep.end(), 0) != keep.end()) {
        p.compact(keep);
        p.sortByLeaf(*view.xform);
    }
    return before - p.size();
}

} // namespace

SimState oneWayView(SimState& liquid, FloatGrid::Ptr surface, Vec3fGrid::Ptr velocity)
{
    SimState v;
    v.xform = liquid.xform;
    v.cells = liquid.cells;
    v.collider = liquid.collider;
    v.surface = std::move(surface);
    v.velocity = std::move(velocity);
    v.spray = std::move(liquid.spray);
    v.sph = std::move(liquid.sph);
    v.sourceCarry = std::move(liquid.sourceCarry);
    v.time = liquid.time;
    return v;
}

void moveBack(SimState& view, SimState& liquid)
{
    liquid.spray = std::move(view.spray);
    liquid.sph = std::move(view.sph);
    liquid.sourceCarry = std::move(view.sourceCarry);
}

size_t emitFromSurface(SimState& view, const Scene& scene, const SurfaceEmissionSpec& spec,
                       double dt)
{
    const double dx = view.voxelSize();
    const float r = float(std::cbrt(3.0 / (4.0 * M_PI) * particleVolume(view, scene)));
    const int w = spec.thickness;
    const uint64_t stepKey = uint64_t(std::llround(view.time * 1e7));
    using Leaf = FloatTree::LeafNodeType;
    tree::LeafManager<const FloatTree> leaves(view.surface->tree());
    struct Seed {
        Vec3f x, v;
    };
    std::vector<std::vector<Seed>> out(leaves.leafCount());
    leaves.foreach([&](const Leaf& leaf, size_t n) {
        FluidBoundary fb(view, scene);
        auto phi = view.surface->getConstAccessor();
        MacSampler u(*view.velocity);
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            const float ph = *it;
            if (!(ph <= 0.0f && ph > -float(dx))) continue;
            const Coord c = it.getCoord();
            if (!fb.isLiquid(c)) continue;
            const Vec3f xc(view.xform->indexToWorld(c));
            const Vec3f uc = u(xc);
            if (uc.length() < spec.speed) continue;
            int liquid = 0, cells = 0;
            for (int i = -w; i <= w; ++i)
                for (int j = -w; j <= w; ++j)
                    for (int k = -w; k <= w; ++k) {
                        const Coord b = c.offsetBy(i, j, k);
                        if (!view.inDomain(b) || fb.isSolidCell(b)) continue;
                        ++cells;
                        if (phi.getValue(b) < 0) ++liquid;
                    }
            if (liquid >= 0.3 * cells) continue;
            // Outward normal from central differences of phi.
            Vec3d g;
            for (int a = 0; a < 3; ++a) {
                Coord lo = c, hi = c;
                lo[a] -= 1;
                hi[a] += 1;
                g[a] = phi.getValue(hi) - phi.getValue(lo);
            }
            if (g.length() < 1e-12) continue;
            g.normalize();
            uint64_t h = mix(stepKey ^ mix(uint64_t(uint32_t(c.x())) ^
                                           (uint64_t(uint32_t(c.y())) << 21) ^
                                           (uint64_t(uint32_t(c.z())) << 42)));
            const double expected = spec.rate * dt;
            const int count = int(std::floor(expected + unit(h)));
            for (int k = 0; k < count; ++k) {
                h = mix(h);
                const double offset = -ph + dx * (0.5 + 0.5 * unit(h));
                Vec3d t(unit(mix(h + 1)) - 0.5, unit(mix(h + 2)) - 0.5, unit(mix(h + 3)) - 0.5);
                t -= g * t.dot(g); // tangential jitter within the cell
                const Vec3d x = Vec3d(xc) + g * offset + t * dx;
                if (!view.inDomain(view.xform->worldToIndexCellCentered(x))) continue;
                out[n].push_back({Vec3f(x), uc});
            }
        }
    });
    size_t added = 0;
    for (const auto& list : out)
        for (const Seed& s : list) {
            view.spray.add(s.x, s.v, r, ParticleKind::Spray);
            ++added;
        }
    return added;
}

OneWaySpray::OneWaySpray(const Scene& scene)
    : mScene(scene), mSettings(Settings::fromScene(scene))
{
}

OneWayStats OneWaySpray::advance(SimState& view, double frameEnd,
                                 const std::function<bool()>& interrupted)
{
    OneWayStats stats;
    const double dx = view.voxelSize();
    const auto& g = mScene.physics.gravity;
    const double gmag = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    const double liquidSpeed = maxVelocity(*view.velocity);
    while (view.time < frameEnd - 1e-12 * frameEnd) {
        if (interrupted && interrupted()) throw Interrupted();
        const double timeLeft = frameEnd - view.time;
        double dt = std::min(timeLeft, cflStepLength(std::max(maxParticleSpeed(view.spray),
                                                              liquidSpeed),
                                                     gmag, dx,
                                                     std::min(mScene.spray.cfl, mScene.time.maxCfl)));
        dt = timeLeft / std::max(1.0, std::ceil(timeLeft / dt - 1e-9));

        if (mScene.spray.surfaceEmission.enabled)
            stats.emitted += emitFromSurface(view, mScene, mScene.spray.surfaceEmission, dt);
        move(view, mScene, mSettings, mWs, dt);
        if (const size_t n = absorbIntoLiquid(view)) {
            stats.absorbed += n;
            // move() recorded v^n before the compaction: v^n = v - dt g for every particle.
            mWs.startVelocity = view.spray.velocity;
            for (Vec3f& v : mWs.startVelocity) v -= float(dt) * mSettings.gravity;
        }
        computeWeights(view, mSettings, mWs);
        rasterise(view, mSettings, mWs);
        SubstepDiagnostics diag;
        solve(view, mScene, mSettings, dt, diag);
        gather(view, mScene, mSettings, mWs, dt);
        view.time = dt >= timeLeft ? frameEnd : view.time + dt;
        ++stats.substeps;
        stats.maxSpeed = maxParticleSpeed(view.spray);
        if (!std::isfinite(stats.maxSpeed))
            throw SimulationError("the one-way spray produced NaN or infinite velocities at t = " +
                                  std::to_string(view.time) + " s");
    }
    return stats;
}

} // namespace spindrift::sph
