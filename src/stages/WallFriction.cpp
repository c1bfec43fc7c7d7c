// SPDX-License-Identifier: Apache-2.0
/// @file WallFriction.cpp
/// @brief `wallFriction` (physics.wall_friction = f > 0): before the forces and the
/// projection, the tangential velocity on faces between two liquid cells (half a cell or more
/// inside the liquid) beside a wall or collider moves toward the solid's by the fraction f,
/// u <- u_s + (1 - f)(u - u_s). f = 1 is no slip (the face half a cell from the solid holds the
/// solid's velocity, independent of the step); 0 < f < 1 is partial slip applied per substep,
/// so it takes more off when there are more substeps (as production solvers' collision
/// friction). Faces into the solid are the projection's, not touched here. The still reservoir
/// of liquid.active_depth is liquid, not a wall: no friction on it.
///
/// Before the forces, because friction takes the flow's velocity, not the gravity the pressure
/// is about to balance: after them, a wetted wall's faces kept only the pressure's push, which
/// held a film a cell thick up the wall.
#include "core/Boundary.h"
#include "stages/Stage.h"

#include <openvdb/tree/LeafManager.h>

#include <memory>

namespace spindrift {

using namespace openvdb;

namespace {

class WallFrictionStage final : public Stage {
public:
    explicit WallFrictionStage(const Scene& scene)
        : mKeep(float(1.0 - scene.physics.wallFriction))
    {
        // A side open onto the sea is a wall to the solve only: the sea slides past it.
        for (int i = 0; i < 6; ++i)
            mWall[i] = scene.domain.boundary[i] == BoundaryType::Wall && !scene.domain.seaSide[i];
    }
    const char* name() const override { return "wallFriction"; }

    void run(SimState& s, StepContext&) override
    {
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            std::unique_ptr<tree::ValueAccessor<const FloatTree>> solid;
            std::unique_ptr<tree::ValueAccessor<const Vec3fTree>> solidVel;
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            const float inside = -0.5f * float(s.voxelSize());
            if (s.collider) solid.reset(new tree::ValueAccessor<const FloatTree>(s.collider->tree()));
            if (s.colliderVelocity)
                solidVel.reset(new tree::ValueAccessor<const Vec3fTree>(s.colliderVelocity->tree()));
            // A wall through a wall side, or inside a collider; the solid's velocity there.
            auto solidAt = [&](const Coord& c, int axis, float& velocity) {
                velocity = 0.0f;
                for (int a = 0; a < 3; ++a)
                    if ((c[a] < 0 && mWall[2 * a]) || (c[a] >= s.cells[a] && mWall[2 * a + 1]))
                        return true;
                if (!solid || !(solid->getValue(c) < 0)) return false;
                if (solidVel) velocity = solidVel->getValue(c)[axis];
                return true;
            };
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord ijk = it.getCoord();
                Vec3f u = *it;
                bool changed = false;
                for (int a = 0; a < 3; ++a) {
                    Coord lo = ijk;
                    lo[a] -= 1;
                    float v;
                    if (solidAt(ijk, a, v) || solidAt(lo, a, v)) continue; // a solid face
                    // The face's two cells' neighbours across the other two axes.
                    bool beside = false;
                    float us = 0.0f;
                    for (int b = 0; b < 3 && !beside; ++b) {
                        if (b == a) continue;
                        for (int side = -1; side <= 1 && !beside; side += 2)
                            for (const Coord& c : {ijk, lo}) {
                                Coord n = c;
                                n[b] += side;
                                if (solidAt(n, a, v)) {
                                    beside = true;
                                    us = v;
                                    break;
                                }
                            }
                    }
                    if (!beside) continue;
                    // Liquid on both sides, half a cell in from its surface: a face at the free
                    // surface moves with it. Held there, the contact line stayed where the
                    // liquid had wetted the wall and the level set gained volume at it (a no-slip
                    // dam break, volume control off: +10 % with every face beside the wall, +3.3 %
                    // with those between two liquid cells, none with these).
                    if (!(phi.getValue(ijk) < inside && phi.getValue(lo) < inside)) continue;
                    u[a] = us + mKeep * (u[a] - us);
                    changed = true;
                }
                if (changed) it.setValue(u);
            }
        });
    }

private:
    float mKeep;  ///< 1 - f
    bool mWall[6];
};

} // namespace

std::unique_ptr<Stage> makeWallFrictionStage(const Scene& scene)
{
    return std::make_unique<WallFrictionStage>(scene);
}

} // namespace spindrift
