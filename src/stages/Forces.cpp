// SPDX-License-Identifier: Apache-2.0
/// @file Forces.cpp
/// @brief `applyForces`: body forces on the MAC faces: gravity, and vorticity confinement
/// (Fedkiw, Stam, Jensen 2001: f = eps dx (N x omega), N = grad|omega| / |grad|omega||) in the
/// liquid when physics.vorticity > 0; with strength 0 none of that work is done.
#include "core/Fields.h"
#include "stages/Stage.h"

#include <memory>

#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

namespace spindrift {

using namespace openvdb;

namespace {

class ForcesStage final : public Stage {
public:
    explicit ForcesStage(const Scene& scene)
        : mGravity(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                   float(scene.physics.gravity[2])),
          mVorticity(float(scene.physics.vorticity))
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
        if (mVorticity > 0) confineVorticity(s, float(ctx.dt));
    }

private:
    /// A cell-centred field computed on @a topology from a per-cell function.
    template<typename Fn>
    static Vec3fTree::Ptr cellField(const BoolTree& topology, Fn fn)
    {
        auto out = std::make_shared<Vec3fTree>(topology, Vec3f(0.0f), TopologyCopy());
        tree::LeafManager<Vec3fTree> leaves(*out);
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            auto f = fn;  // per-task copy holds its own accessors
            for (auto it = leaf.beginValueOn(); it; ++it) it.setValue(f(it.getCoord()));
        });
        return out;
    }

    void confineVorticity(SimState& s, float dt) const
    {
        const float dx = float(s.voxelSize());
        BoolTree::Ptr liquid = simulatedLiquidCells(s);
        if (liquid->empty()) return;
        BoolTree region(*liquid);
        tools::dilateActiveValues(region, 2, tools::NN_FACE_EDGE_VERTEX, tools::IGNORE_TILES);
        const Vec3fTree& mac = s.velocity->tree();

        // Cell-centred velocity, its curl, then the confinement force.
        auto centred = cellField(region, [acc = tree::ValueAccessor<const Vec3fTree>(mac)](
                                             const Coord& c) mutable {
            const Vec3f lo = acc.getValue(c);
            return Vec3f(0.5f * (lo[0] + acc.getValue(c.offsetBy(1, 0, 0))[0]),
                         0.5f * (lo[1] + acc.getValue(c.offsetBy(0, 1, 0))[1]),
                         0.5f * (lo[2] + acc.getValue(c.offsetBy(0, 0, 1))[2]));
        });
        auto omega = cellField(region, [acc = tree::ValueAccessor<const Vec3fTree>(*centred),
                                        dx](const Coord& c) mutable {
            auto d = [&](int axis, int comp) {
                Coord p = c, m = c;
                p[axis] += 1;
                m[axis] -= 1;
                return (acc.getValue(p)[comp] - acc.getValue(m)[comp]) / (2 * dx);
            };
            return Vec3f(d(1, 2) - d(2, 1), d(2, 0) - d(0, 2), d(0, 1) - d(1, 0));
        });
        const float eps = mVorticity;
        auto force = cellField(*liquid, [acc = tree::ValueAccessor<const Vec3fTree>(*omega), dx,
                                         eps](const Coord& c) mutable {
            Vec3f grad;
            for (int a = 0; a < 3; ++a) {
                Coord p = c, m = c;
                p[a] += 1;
                m[a] -= 1;
                grad[a] = (acc.getValue(p).length() - acc.getValue(m).length()) / (2 * dx);
            }
            const float len = grad.length();
            if (len < 1e-12f) return Vec3f(0.0f);
            return eps * dx * (grad / len).cross(acc.getValue(c));
        });

        // Faces take the mean of their two cells' forces.
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            tree::ValueAccessor<const Vec3fTree> f(*force);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord hi = it.getCoord();
                Vec3f u = *it;
                const Vec3f fHi = f.getValue(hi);
                for (int a = 0; a < 3; ++a) {
                    Coord lo = hi;
                    lo[a] -= 1;
                    u[a] += dt * 0.5f * (f.getValue(lo)[a] + fHi[a]);
                }
                it.setValue(u);
            }
        });
    }

    Vec3f mGravity;
    float mVorticity;
};

} // namespace

std::unique_ptr<Stage> makeForcesStage(const Scene& scene)
{
    return std::make_unique<ForcesStage>(scene);
}

} // namespace spindrift
