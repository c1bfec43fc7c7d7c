// SPDX-License-Identifier: Apache-2.0
/// @file Extrapolate.cpp
/// @brief `extrapolate`: carry liquid face velocities out into the band of air faces that the
/// next advection reads, and hold solid faces at the solid's velocity.
///
/// Breadth-first, one layer of faces per pass, until the band of `extrapolationCells(scene)` cells
/// is filled. Each new face takes its already known face neighbours of the same component,
/// weighted upwind along phi (by how much nearer the liquid each lies: grad u . grad phi = 0 to
/// first order, as PhysBAM's extrapolation along the interface normal, reference method.md
/// section 5.5); where none lies nearer (beyond the level set's band, where phi is flat), their
/// plain mean. It never crosses solid faces, which stay at the solid velocity (zero for walls and
/// static colliders, the collider's motion for moving ones).
///
/// Upwind, not the plain mean: above a still surface on a row of cell centres the surface cells
/// are liquid in some columns and air in others, and the plain mean gave an air column's face
/// the velocities of the liquid columns beside it. Its surface then moved with its neighbours'
/// flow, not its own, and a grid-scale ripple grew from the solver's round-off by 3-10x a second
/// (0.003 m/s after 4 s beside a collider). Upwind, a face above a flat surface takes its own
/// column's velocity.
#include "core/AirProjection.h"
#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/Multigrid.h"
#include "stages/Stage.h"

#include <openvdb/tree/LeafManager.h>

namespace spindrift {

using namespace openvdb;

namespace {

/// Per face component: bit a set = component a known. Bit 3+a: the face is solid.
using KnownTree = Int32Tree;
constexpr int kSolidShift = 3;

class ExtrapolateStage final : public Stage {
public:
    explicit ExtrapolateStage(const Scene& scene)
        : mScene(scene), mLayers(extrapolationCells(scene))
    {
    }
    const char* name() const override { return "extrapolate"; }

    void run(SimState& s, StepContext&) override
    {
        Vec3fTree& vel = s.velocity->tree();
        KnownTree::Ptr known(new KnownTree(vel, 0, TopologyCopy()));
        classify(s, *known);
        // The velocity band is a box dilation (Chebyshev distance), the sweeps grow in city-block
        // steps: up to 3 x layers sweeps reach every face of the band.
        std::vector<uint8_t> done;
        for (int layer = 0; layer < 3 * mLayers; ++layer)
            if (!sweep(vel, *known, s.surface->tree(), done)) break;
        zeroUnreached(vel, *known);
        if (mScene.solver.airProjection) projectAirBand(s, mScene, mLayers, &mMultigrid);
    }

private:
    /// Faces of liquid cells are known; solid faces are known and set to the solid velocity.
    void classify(SimState& s, KnownTree& known) const
    {
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            FluidBoundary fb(s, mScene);
            tree::ValueAccessor<KnownTree> k(known);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord hi = it.getCoord();
                Vec3f u = *it;
                int bits = 0;
                for (int a = 0; a < 3; ++a) {
                    Coord lo = hi;
                    lo[a] -= 1;
                    if (fb.isSolidFace(hi, a)) {
                        u[a] = fb.solidVelocity(hi, a);
                        bits |= (1 << a) | (1 << (kSolidShift + a));
                    } else if (fb.isLiquid(lo) || fb.isLiquid(hi)) {
                        bits |= 1 << a;
                    }
                }
                it.setValue(u);
                k.setValueOnly(hi, bits);
            }
        });
    }

    /// Faces no liquid value reaches (e.g. behind a collider) carry no information: zero them,
    /// so they neither accumulate gravity nor steer the next advection.
    static void zeroUnreached(Vec3fTree& vel, const KnownTree& known)
    {
        tree::LeafManager<Vec3fTree> leaves(vel);
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            tree::ValueAccessor<const KnownTree> k(known);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const int bits = k.getValue(it.getCoord());
                if ((bits & 7) == 7) continue;
                Vec3f u = *it;
                for (int a = 0; a < 3; ++a)
                    if (!(bits & (1 << a))) u[a] = 0.0f;
                it.setValue(u);
            }
        });
    }

    /// One layer: unknown faces with known neighbours take their mean. False if nothing changed.
    /// Every face reads the values and the known bits as the layer found them: the updates
    /// are gathered per leaf and applied after the pass (no copy of either tree per layer).
    /// Leaves whose faces are all known (@a done, in LeafManager order: the layers add no
    /// voxels, so the order holds) are skipped from then on.
    static bool sweep(Vec3fTree& vel, KnownTree& known, const FloatTree& phiTree,
                      std::vector<uint8_t>& done)
    {
        using Leaf = Vec3fTree::LeafNodeType;
        struct Update {
            Index pos;
            Vec3f u;
            int bits;
        };
        tree::LeafManager<Vec3fTree> leaves(vel);
        if (done.size() != leaves.leafCount()) done.assign(leaves.leafCount(), 0);
        std::vector<std::vector<Update>> updates(leaves.leafCount());
        leaves.foreach([&](const Leaf& leaf, size_t n) {
            if (done[n]) return;
            tree::ValueAccessor<const Vec3fTree> in(vel);
            tree::ValueAccessor<const KnownTree> k(known);
            tree::ValueAccessor<const FloatTree> phi(phiTree);
            // phi at a face: the mean of its two cells'.
            const auto facePhi = [&](const Coord& c, int a) {
                Coord lo = c;
                lo[a] -= 1;
                return 0.5 * (double(phi.getValue(c)) + double(phi.getValue(lo)));
            };
            const auto* kLeaf = k.probeConstLeaf(leaf.origin());
            bool complete = true;
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                const Coord ijk = it.getCoord();
                const int bits = kLeaf ? kLeaf->getValue(it.pos()) : k.getValue(ijk);
                if ((bits & 7) == 7) continue;
                Vec3f u = *it;
                int newBits = bits;
                for (int a = 0; a < 3; ++a) {
                    if (bits & (1 << a)) continue;
                    double sum = 0, upwindSum = 0, upwindWeight = 0;
                    int count = 0;
                    const double self = facePhi(ijk, a);
                    for (int d = 0; d < 3; ++d)
                        for (int side = -1; side <= 1; side += 2) {
                            Coord nb = ijk;
                            nb[d] += side;
                            const int nbBits = k.getValue(nb);
                            // Solid faces do not spread into the air: only liquid-made values.
                            if ((nbBits & (1 << a)) && !(nbBits & (1 << (kSolidShift + a)))) {
                                const double v = in.getValue(nb)[a];
                                sum += v;
                                ++count;
                                const double w = self - facePhi(nb, a);
                                if (w > 0) {
                                    upwindSum += w * v;
                                    upwindWeight += w;
                                }
                            }
                        }
                    if (count > 0) {
                        u[a] = float(upwindWeight > 0 ? upwindSum / upwindWeight : sum / count);
                        newBits |= 1 << a;
                    }
                }
                if ((newBits & 7) != 7) complete = false;
                if (newBits != bits) updates[n].push_back({it.pos(), u, newBits});
            }
            done[n] = complete;
        });
        std::atomic<bool> changed{false};
        leaves.foreach([&](Leaf& leaf, size_t n) {
            if (updates[n].empty()) return;
            changed = true;
            tree::ValueAccessor<KnownTree> k(known);
            auto* kLeaf = k.probeLeaf(leaf.origin());
            for (const Update& up : updates[n]) {
                leaf.setValueOnly(up.pos, up.u);
                if (kLeaf) kLeaf->setValueOnly(up.pos, up.bits);
                else k.setValueOnly(leaf.offsetToGlobalCoord(up.pos), up.bits);
            }
        });
        return changed;
    }

    const Scene& mScene;
    int mLayers;
    MultigridStorage mMultigrid; ///< the air solve's hierarchy arrays, reused between substeps
};

} // namespace

std::unique_ptr<Stage> makeExtrapolateStage(const Scene& scene)
{
    return std::make_unique<ExtrapolateStage>(scene);
}

} // namespace spindrift
