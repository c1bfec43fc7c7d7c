// SPDX-License-Identifier: Apache-2.0
#include "levelset/Normalize.h"

#include "core/LeafBlock.h"

#include <openvdb/math/Operators.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <cmath>
#include <optional>
#include <vector>

namespace spindrift {

using namespace openvdb;

namespace {

using Block = LeafBlock<FloatTree>;

/// The face-neighbour stencil of reach 3 (NineteenPointStencil's values) at one voxel of a
/// loaded block: what math::ISGradientNormSqrd reads, straight from the block.
class BlockStencil {
public:
    using ValueType = float;
    BlockStencil(const Block& block, const Coord& ijk)
        : mCentre(block.at(ijk)), mSx(std::ptrdiff_t(block.strideX())),
          mSy(std::ptrdiff_t(block.strideY()))
    {
    }
    template<int I, int J, int K>
    const float& getValue() const
    {
        static_assert((I == 0) + (J == 0) + (K == 0) >= 2, "face-neighbour stencil");
        return mCentre[I * mSx + J * mSy + K];
    }
    const float& getValue() const { return *mCentre; }

private:
    const float* mCentre;
    std::ptrdiff_t mSx, mSy;
};

/// The same stencil with the values a voxel beside a collider may not read replaced: past a
/// solid voxel whose face is the collider's other side (its outward normal points away from the
/// voxel), or out of the solid again, lies another body's field (a pool behind a thin wall, at
/// another level). Those samples continue this side's linearly.
class SidedStencil {
public:
    using ValueType = float;
    SidedStencil(const Block& block, const Coord& c, tree::ValueAccessor<const FloatTree>& solid)
    {
        const float* centre = block.at(c);
        const std::ptrdiff_t stride[3] = {std::ptrdiff_t(block.strideX()),
                                          std::ptrdiff_t(block.strideY()), 1};
        mCentre = *centre;
        for (int a = 0; a < 3; ++a) {
            bool cut[7] = {};
            for (int side = -1; side <= 1; side += 2) {
                bool inSolid = false, blocked = false;
                for (int k = 1; k <= 3; ++k) {
                    Coord p = c;
                    p[a] += side * k;
                    if (!blocked) {
                        if (solid.getValue(p) < 0) {
                            const Vec3d n = math::ISGradient<math::CD_2ND>::result(solid, p);
                            blocked = !(n[a] * -side > 0); // its face is not towards c
                            inSolid = true;
                        } else {
                            blocked = inSolid; // out of the solid again: the other side
                        }
                    }
                    cut[3 + side * k] = blocked;
                    mV[a][3 + side * k] = centre[side * k * stride[a]];
                }
            }
            mV[a][3] = mCentre;
            for (int side = -1; side <= 1; side += 2)
                for (int k = 1; k <= 3; ++k) {
                    const int i = 3 + side * k;
                    if (!cut[i]) continue;
                    const int prev = i - side, before = prev - side;
                    const bool line = before >= 0 && before <= 6 && !cut[before];
                    mV[a][i] = line ? 2 * mV[a][prev] - mV[a][before] : mV[a][prev];
                    cut[i] = false;
                }
        }
    }
    template<int I, int J, int K>
    const float& getValue() const
    {
        static_assert((I == 0) + (J == 0) + (K == 0) >= 2, "face-neighbour stencil");
        if constexpr (I != 0) return mV[0][3 + I];
        else if constexpr (J != 0) return mV[1][3 + J];
        else if constexpr (K != 0) return mV[2][3 + K];
        else return mCentre;
    }
    const float& getValue() const { return mCentre; }

private:
    float mCentre;
    float mV[3][7];
};

} // namespace

void normalizeLevelSet(FloatGrid& phi, int iterations, const BoolTree* region,
                       const BoolTree* held, float tolerance, const FloatTree* solidTree)
{
    using LeafT = FloatTree::LeafNodeType;
    constexpr int kReach = 3; // WENO5's one-sided stencils
    // LevelSetTracker's Normalizer with TVD_RK1: the same constants and operation order.
    const float dx = float(phi.voxelSize()[0]);
    const float dt = dx * 0.3f, invDx = 1.0f / dx;
    tree::LeafManager<FloatTree> leaves(phi.tree());
    std::vector<float> next(leaves.leafCount() * LeafT::SIZE);
    for (int n = 0; n < iterations; ++n) {
        // Every leaf reads the previous iteration's values, so the new ones wait in `next`.
        using Range = tree::LeafManager<FloatTree>::LeafRange;
        tbb::parallel_for(leaves.leafRange(), [&](const Range& r) {
            Block block(phi.tree(), kReach);
            std::optional<tree::ValueAccessor<const BoolTree>> inRegion;
            if (region) inRegion.emplace(*region);
            std::optional<tree::ValueAccessor<const BoolTree>> isHeld;
            if (held) isHeld.emplace(*held);
            std::optional<tree::ValueAccessor<const FloatTree>> solid;
            if (solidTree) solid.emplace(*solidTree);
            // A stencil reaching 3 cells meets a collider only within this distance of one.
            const float reach = 3.5f * dx;
            for (auto leaf = r.begin(); leaf; ++leaf) {
                if (inRegion && !inRegion->isValueOn(leaf->origin())) continue;
                block.load(leaf->origin());
                float* out = &next[leaf.pos() * LeafT::SIZE];
                const auto* heldLeaf = isHeld ? isHeld->probeConstLeaf(leaf->origin()) : nullptr;
                for (auto it = leaf->cbeginValueOn(); it; ++it) {
                    if (heldLeaf && heldLeaf->isValueOn(it.pos())) {
                        out[it.pos()] = *it;
                        continue;
                    }
                    float normSqGradPhi, phi0;
                    const float d = solid ? solid->getValue(it.getCoord()) : reach;
                    if (d < reach && d >= 0) {
                        const SidedStencil stencil(block, it.getCoord(), *solid);
                        normSqGradPhi = math::ISGradientNormSqrd<math::HJWENO5_BIAS>::result(stencil);
                        phi0 = stencil.getValue();
                    } else {
                        const BlockStencil stencil(block, it.getCoord());
                        normSqGradPhi = math::ISGradientNormSqrd<math::HJWENO5_BIAS>::result(stencil);
                        phi0 = stencil.getValue();
                    }
                    if (tolerance > 0 &&
                        std::abs(math::Sqrt(normSqGradPhi) * invDx - 1.0f) < tolerance) {
                        out[it.pos()] = phi0;
                        continue;
                    }
                    float v = phi0 / (math::Sqrt(math::Pow2(phi0) + normSqGradPhi) +
                                      math::Tolerance<float>::value());
                    v = phi0 - dt * v * (math::Sqrt(normSqGradPhi) * invDx - 1.0f);
                    out[it.pos()] = v;
                }
            }
        });
        leaves.foreach([&](LeafT& leaf, size_t i) {
            if (region && !region->isValueOn(leaf.origin())) return;
            const float* in = &next[i * LeafT::SIZE];
            float* data = leaf.buffer().data();
            for (auto it = leaf.cbeginValueOn(); it; ++it) data[it.pos()] = in[it.pos()];
        });
    }
}

} // namespace spindrift
