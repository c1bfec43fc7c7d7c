// SPDX-License-Identifier: Apache-2.0
/// @file FollowWindow.cpp
/// @brief `followWindow` (domain.follow): first in the substep, moves the simulated window in
/// whole cells to where its target is at the substep's end (core/Window.h), so the stages after
/// it see a window that holds the target. Built only with domain.follow.
#include "core/Window.h"
#include "stages/Stage.h"

namespace spindrift {

namespace {

class FollowWindowStage final : public Stage {
public:
    explicit FollowWindowStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "followWindow"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const openvdb::Coord want = followShift(mScene, s.time + ctx.dt);
        if (want != s.shift) moveWindow(s, mScene, want - s.shift, s.time);
    }

private:
    const Scene& mScene;
};

} // namespace

std::unique_ptr<Stage> makeFollowWindowStage(const Scene& scene)
{
    return std::make_unique<FollowWindowStage>(scene);
}

} // namespace spindrift
