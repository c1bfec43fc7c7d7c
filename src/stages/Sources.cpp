// SPDX-License-Identifier: Apache-2.0
/// @file Sources.cpp
/// @brief `liquidSources`: while a source is active its shape is liquid (phi = min(phi,
/// phi_source)) and every face inside it moves at the source's velocity. Volume control's target
/// grows by what the sources add.
#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "stages/Stage.h"

#include <spindrift/Shapes.h>

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>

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
        if (mShapes.empty())
            for (const auto& src : sources) mShapes.push_back(shapeToLevelSet(src.shape, *s.xform, 3.0f));
        bool any = false;
        for (const auto& src : sources) any = any || (s.time + ctx.dt > src.start && s.time < src.end);
        if (!any) return;
        const double before = liquidVolume(s);
        for (size_t i = 0; i < sources.size(); ++i) {
            const LiquidSourceSpec& src = sources[i];
            if (!(s.time + ctx.dt > src.start && s.time < src.end)) continue;
            FloatGrid::Ptr shape = mShapes[i]->deepCopy();
            tools::csgUnion(*s.surface, *shape);
            fillVelocity(s, *mShapes[i], src.shape.velocity);
        }
        const CoordBBox cells = s.cellBox();
        outsideBeyond(s.surface->tree(), cells);
        s.volumeTarget += std::max(0.0, liquidVolume(s) - before);
    }

private:
    /// Faces whose centre lies inside the source take its velocity.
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
            bool inside = false;
            Vec3f u = vel.getValue(c);
            for (int a = 0; a < 3; ++a) {
                Vec3d face = c.asVec3d();
                face[a] -= 0.5;
                if (tools::BoxSampler::sample(phi, face) < 0) {
                    u[a] = float(velocity[a]);
                    inside = true;
                }
            }
            if (inside) vel.setValue(c, u);
        }
    }

    const Scene& mScene;
    std::vector<FloatGrid::Ptr> mShapes;
};

} // namespace

std::unique_ptr<Stage> makeLiquidSourcesStage(const Scene& scene)
{
    return std::make_unique<LiquidSourcesStage>(scene);
}

} // namespace spindrift
