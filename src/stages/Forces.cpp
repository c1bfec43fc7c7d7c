// SPDX-License-Identifier: Apache-2.0
/// @file Forces.cpp
/// @brief `applyForces`: body forces on the MAC faces (gravity).
#include "../Fields.h"
#include "../Stage.h"

#include <openvdb/tree/LeafManager.h>

namespace spindrift {

using namespace openvdb;

namespace {

class ForcesStage final : public Stage {
public:
    explicit ForcesStage(const Scene& scene)
        : mGravity(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                   float(scene.physics.gravity[2]))
    {
    }
    const char* name() const override { return "applyForces"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const Vec3f dv = mGravity * float(ctx.dt);
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            for (auto it = leaf.beginValueOn(); it; ++it) it.setValue(*it + dv);
        });
    }

private:
    Vec3f mGravity;
};

} // namespace

std::unique_ptr<Stage> makeForcesStage(const Scene& scene)
{
    return std::make_unique<ForcesStage>(scene);
}

} // namespace spindrift
