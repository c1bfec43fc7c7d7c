// SPDX-License-Identifier: Apache-2.0
/// @file Sources.cpp
/// @brief `liquidSources`: while a source is active its shape is liquid (phi = min(phi,
/// phi_source)) and every face inside it moves at the source's velocity. Volume control's target
/// grows by what the sources add: the shape's volume as it switches on, then a moving source's
/// flux Q = integral over its surface of max(0, v.n) dA (|v| times the area it presents to v),
/// and a still source (v = 0) what refilling it adds. Counting a moving source's refill instead
/// would book the advection's rounding of the shape's edges, refilled every substep, as inflow
/// (+10 % on a 4-cell jet, measured).
#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "levelset/ParticleLevelSet.h"
#include "stages/Stage.h"

#include <spindrift/Shapes.h>

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>

#include <tbb/parallel_for.h>

#include <cmath>

namespace spindrift {

using namespace openvdb;

namespace {

class LiquidSourcesStage final : public Stage {
public:
    explicit LiquidSourcesStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "liquidSources"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const auto& sources = mScene.liquid.sources;
        if (s.shift != mShift) { // domain.follow moved the window: the shapes stay in the world
            mShapes.clear();
            mFlux.clear();
            mShift = s.shift;
        }
        if (mShapes.empty())
            for (const auto& src : sources) {
                mShapes.push_back(shapeToLevelSet(src.shape, *s.xform, 3.0f));
                mFlux.push_back(outflux(src.shape, *mShapes.back()));
            }
        bool any = false, refill = false;
        double flux = 0;
        for (size_t i = 0; i < sources.size(); ++i) {
            const LiquidSourceSpec& src = sources[i];
            if (!(s.time + ctx.dt > src.start && s.time < src.end)) continue;
            any = true;
            const bool starts = s.time <= src.start;
            refill = refill || starts || mFlux[i] == 0;
            flux += mFlux[i];
        }
        if (!any) return;
        // The union changes phi only within the shapes' bands: measure the volume there.
        CoordBBox region;
        for (size_t i = 0; i < sources.size(); ++i)
            if (s.time + ctx.dt > sources[i].start && s.time < sources[i].end)
                region.expand(mShapes[i]->evalActiveVoxelBoundingBox());
        region.expand(int(kLevelSetHalfWidth) + 1);
        const double before = liquidVolumeIn(s, region);
        for (size_t i = 0; i < sources.size(); ++i) {
            const LiquidSourceSpec& src = sources[i];
            if (!(s.time + ctx.dt > src.start && s.time < src.end)) continue;
            FloatGrid::Ptr shape = mShapes[i]->deepCopy();
            tools::csgUnion(*s.surface, *shape);
            fillVelocity(s, *mShapes[i], src.shape.velocity);
        }
        const CoordBBox cells = s.cellBox();
        outsideBeyond(s.surface->tree(), cells);
        if (mScene.pls.enabled) seedAroundSources(s, ctx.dt);
        const double gained = std::max(0.0, liquidVolumeIn(s, region) - before);
        s.volumeTarget += refill ? std::max(gained, flux * ctx.dt) : flux * ctx.dt;
    }

private:
    /// New liquid needs markers, or the particle level set cannot hold it: a jet left to the
    /// plain level set thins as it lengthens (it delivered 79 % of its flux to a sink 0.26 m
    /// away, measured). Seed the band cells around the active sources.
    void seedAroundSources(SimState& s, double dt) const
    {
        CoordBBox box;
        for (size_t i = 0; i < mShapes.size(); ++i) {
            const LiquidSourceSpec& src = mScene.liquid.sources[i];
            if (!(s.time + dt > src.start && s.time < src.end)) continue;
            box.expand(mShapes[i]->evalActiveVoxelBoundingBox());
        }
        box.expand(2);
        box.intersect(s.cellBox());
        if (box.empty()) return;
        ParticleSet& p = s.particles;
        // The source's shape is liquid now: air-side markers carried into it would carve the
        // new liquid away at the next correction.
        std::vector<uint8_t> keep(p.size(), 1);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const auto& r) {
            std::vector<tree::ValueAccessor<const FloatTree>> shapes;
            for (size_t i = 0; i < mShapes.size(); ++i) shapes.emplace_back(mShapes[i]->tree());
            for (size_t n = r.begin(); n != r.end(); ++n) {
                if (p.kind[n] != ParticleKind::Positive) continue;
                const Vec3d x = s.xform->worldToIndex(Vec3d(p.position[n]));
                for (size_t i = 0; i < shapes.size(); ++i) {
                    const LiquidSourceSpec& src = mScene.liquid.sources[i];
                    if (!(s.time + dt > src.start && s.time < src.end)) continue;
                    if (tools::BoxSampler::sample(shapes[i], x) < 0) keep[n] = 0;
                }
            }
        });
        const size_t before = p.size();
        p.compact(keep);
        const size_t kept = p.size();
        const PlsSettings pls = PlsSettings::fromScene(mScene);
        seedMarkers(*s.surface, box, p, pls, uint64_t(std::llround(s.time * 1e6)) + 7,
                    s.collider.get());
        if (p.size() != kept) adjustRadii(*s.surface, p, pls);
        if (p.size() != before || kept != before) p.sortByLeaf(*s.xform);
    }

    /// Q = integral of max(0, v.n) dA over the shape's surface (m^3/s): exact for boxes and
    /// spheres, else from the level set with a smeared delta (width 1.5 cells).
    static double outflux(const ShapeSpec& shape, const FloatGrid& phi)
    {
        const Vec3d v(shape.velocity[0], shape.velocity[1], shape.velocity[2]);
        if (v.lengthSqr() == 0) return 0.0;
        if (shape.type == ShapeSpec::Type::Box) {
            double q = 0;
            for (int a = 0; a < 3; ++a) {
                const int b = (a + 1) % 3, c = (a + 2) % 3;
                q += std::abs(v[a]) * (shape.max[b] - shape.min[b]) * (shape.max[c] - shape.min[c]);
            }
            return q;
        }
        if (shape.type == ShapeSpec::Type::Sphere) return M_PI * shape.radius * shape.radius * v.length();
        const double dx = phi.voxelSize()[0], eps = 1.5 * dx;
        double q = 0;
        auto acc = phi.getConstAccessor();
        for (auto it = phi.cbeginValueOn(); it; ++it) {
            const double p = *it;
            if (std::abs(p) >= eps) continue;
            Vec3d grad;
            for (int a = 0; a < 3; ++a) {
                Coord hi = it.getCoord(), lo = hi;
                hi[a] += 1;
                lo[a] -= 1;
                grad[a] = (acc.getValue(hi) - acc.getValue(lo)) / (2 * dx);
            }
            const double delta = (1 + std::cos(M_PI * p / eps)) / (2 * eps);
            q += std::max(0.0, v.dot(grad)) * delta * dx * dx * dx;
        }
        return q;
    }

    /// Every face of a cell whose centre the source fills takes its velocity (the faces inside
    /// it and those that bound it). The bounding faces matter: left to the projection, the back
    /// face of a moving source became a sink that drew the air beside it in at half the jet's
    /// speed, and the jet thinned (97 % of its flux delivered, and 94 % with 2-cell trace
    /// sub-steps; now 100 % either way, also for a box whose sides lie between faces).
    static void fillVelocity(SimState& s, const FloatGrid& shape, const Vec3& velocity)
    {
        CoordBBox box;
        shape.tree().evalActiveVoxelBoundingBox(box);
        CoordBBox domain = s.cellBox();
        domain.expand(1);
        box.intersect(domain);
        auto phi = shape.getConstAccessor();
        auto vel = s.velocity->getAccessor();
        for (auto it = box.begin(); it; ++it) {
            const Coord c = *it;
            const bool filled = phi.getValue(c) < 0;
            bool inside = false;
            Vec3f u = vel.getValue(c);
            for (int a = 0; a < 3; ++a) {
                Coord below = c; // face voxel c holds the face between cells c - e_a and c
                below[a] -= 1;
                if (filled || phi.getValue(below) < 0) {
                    u[a] = float(velocity[a]);
                    inside = true;
                }
            }
            if (inside) vel.setValue(c, u);
        }
    }

    const Scene& mScene;
    std::vector<FloatGrid::Ptr> mShapes;
    std::vector<double> mFlux; ///< per source: Q (m^3/s), 0 for still sources
    openvdb::Coord mShift{0, 0, 0}; ///< the window's shift the shapes are rasterised in
};

} // namespace

std::unique_ptr<Stage> makeLiquidSourcesStage(const Scene& scene)
{
    return std::make_unique<LiquidSourcesStage>(scene);
}

} // namespace spindrift
