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

} // namespace

void normalizeLevelSet(FloatGrid& phi, int iterations, const BoolTree* region,
                       const BoolTree* held, float tolerance)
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
                    const BlockStencil stencil(block, it.getCoord());
                    const float normSqGradPhi =
                        math::ISGradientNormSqrd<math::HJWENO5_BIAS>::result(stencil);
                    const float phi0 = stencil.getValue();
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
