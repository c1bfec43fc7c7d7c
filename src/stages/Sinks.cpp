// SPDX-License-Identifier: Apache-2.0
/// @file Sinks.cpp
/// @brief `liquidSinks`: while a sink is active the liquid inside its shape is removed (phi =
/// max(phi, -phi_sink)), with the markers, spray and foam inside it. Volume control's target
/// falls by what the sinks remove, so it does not put the liquid back.
#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "stages/Stage.h"

#include <spindrift/Shapes.h>

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>

#include <tbb/parallel_for.h>

#include <atomic>

namespace spindrift {

using namespace openvdb;

namespace {

class LiquidSinksStage final : public Stage {
public:
    explicit LiquidSinksStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "liquidSinks"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const auto& sinks = mScene.liquid.sinks;
        if (s.shift != mShift) { // domain.follow moved the window: the shapes stay in the world
            mShapes.clear();
            mShift = s.shift;
        }
        if (mShapes.empty())
            for (const auto& sink : sinks)
                mShapes.push_back(shapeToLevelSet(sink.shape, *s.xform, kLevelSetHalfWidth));
        // The difference changes phi only within the sinks' bands: measure the volume there.
        CoordBBox region;
        for (size_t i = 0; i < sinks.size(); ++i)
            if (s.time + ctx.dt > sinks[i].start && s.time < sinks[i].end)
                region.expand(mShapes[i]->evalActiveVoxelBoundingBox());
        if (region.empty()) return;
        region.expand(int(kLevelSetHalfWidth) + 1);
        const double before = liquidVolumeIn(s, region);
        bool any = false;
        for (size_t i = 0; i < sinks.size(); ++i) {
            if (!(s.time + ctx.dt > sinks[i].start && s.time < sinks[i].end)) continue;
            any = true;
            FloatGrid::Ptr shape = mShapes[i]->deepCopy();
            tools::csgDifference(*s.surface, *shape);
            for (ParticleSet* set : {&s.particles, &s.spray, &s.foam}) removeInside(*set, *mShapes[i]);
        }
        if (!any) return;
        outsideBeyond(s.surface->tree(), s.cellBox());
        s.volumeTarget -= std::max(0.0, before - liquidVolumeIn(s, region));
    }

private:
    static void removeInside(ParticleSet& p, const FloatGrid& shape)
    {
        if (p.empty()) return;
        std::vector<uint8_t> keep(p.size(), 1);
        std::atomic<bool> removed{false};
        tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const auto& r) {
            auto acc = shape.getConstAccessor();
            for (size_t i = r.begin(); i != r.end(); ++i) {
                const Vec3d x = shape.transform().worldToIndex(Vec3d(p.position[i]));
                if (tools::BoxSampler::sample(acc, x) < 0) {
                    keep[i] = 0;
                    removed = true;
                }
            }
        });
        if (removed) p.compact(keep);
    }

    const Scene& mScene;
    std::vector<FloatGrid::Ptr> mShapes;
    openvdb::Coord mShift{0, 0, 0}; ///< the window's shift the shapes are rasterised in
};

} // namespace

std::unique_ptr<Stage> makeLiquidSinksStage(const Scene& scene)
{
    return std::make_unique<LiquidSinksStage>(scene);
}

} // namespace spindrift
