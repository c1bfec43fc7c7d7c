// SPDX-License-Identifier: Apache-2.0
/// @file MoveColliders.cpp
/// @brief `moveColliders`: place the moving colliders where they are at the end of the substep,
/// so the projection's Neumann faces see the solid's new position and velocity. Built only when
/// a collider moves.
#include "core/Colliders.h"
#include "stages/Stage.h"

namespace spindrift {

namespace {

class MoveCollidersStage final : public Stage {
public:
    explicit MoveCollidersStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "moveColliders"; }

    void run(SimState& s, StepContext& ctx) override
    {
        if (!mColliders) {
            mColliders = std::make_unique<ColliderSet>(mScene, *s.xform);
            mShift = s.shift;
        }
        if (s.shift != mShift) { // domain.follow moved the window
            mColliders->moveWindow(s.shift - mShift, *s.xform);
            mShift = s.shift;
        }
        mColliders->place(s, s.time + ctx.dt);
    }

private:
    const Scene& mScene;
    std::unique_ptr<ColliderSet> mColliders; ///< loaded on first use (assets, sequence frames)
    openvdb::Coord mShift{0, 0, 0};          ///< the window's shift mColliders is placed in
};

} // namespace

std::unique_ptr<Stage> makeMoveCollidersStage(const Scene& scene)
{
    return std::make_unique<MoveCollidersStage>(scene);
}

} // namespace spindrift
