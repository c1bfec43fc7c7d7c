// SPDX-License-Identifier: Apache-2.0
/// @file MacSampler.h
/// @brief Trilinear sampling of the staggered MAC velocity (one per thread: holds an accessor).
#pragma once

#include <openvdb/openvdb.h>

#include <algorithm>
#include <type_traits>
#include <vector>
#include <cmath>
#include <limits>

namespace spindrift {

/// The trilinear interpolation every MAC sample uses (in double, so samplers agree bitwise).
inline float interpolateStencil(const float (&v)[2][2][2], const openvdb::Vec3d& f)
{
    auto lerp = [](double x, double y, double t) { return x + (y - x) * t; };
    const double z00 = lerp(v[0][0][0], v[0][0][1], f[2]), z01 = lerp(v[0][1][0], v[0][1][1], f[2]);
    const double z10 = lerp(v[1][0][0], v[1][0][1], f[2]), z11 = lerp(v[1][1][0], v[1][1][1], f[2]);
    return float(lerp(lerp(z00, z01, f[1]), lerp(z10, z11, f[1]), f[0]));
}

/// Trilinear sample of velocity component @a a at index-space position @a p, with the min and
/// max of the 8 stencil values (for MacCormack clamping). Component a of voxel ijk sits at
/// ijk - 0.5 e_a, so its samples form a lattice shifted by half a cell along a.
template<typename AccT>
float sampleComponent(AccT& acc, int a, openvdb::Vec3d p, float* lo = nullptr,
                      float* hi = nullptr)
{
    p[a] += 0.5;
    const openvdb::Coord c(int(std::floor(p[0])), int(std::floor(p[1])), int(std::floor(p[2])));
    const openvdb::Vec3d f = p - c.asVec3d();
    float v[2][2][2];
    // Leaf-local fast path: when the 2x2x2 stencil lies in one leaf (7 times in 8 per axis),
    // read its buffer by offset instead of eight accessor walks (the sampler was a quarter of
    // a dam break's time).
    using LeafT = typename std::remove_const_t<typename AccT::TreeType>::LeafNodeType;
    constexpr int kMask = int(LeafT::DIM) - 1;
    const auto* leaf = ((c[0] & kMask) < kMask && (c[1] & kMask) < kMask && (c[2] & kMask) < kMask)
                           ? acc.probeConstLeaf(c)
                           : nullptr;
    if (leaf) {
        const auto* data = leaf->buffer().data();
        const openvdb::Index base = LeafT::coordToOffset(c);
        constexpr openvdb::Index dx = 1u << (2 * LeafT::LOG2DIM), dy = 1u << LeafT::LOG2DIM;
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                for (int k = 0; k < 2; ++k) v[i][j][k] = data[base + i * dx + j * dy + k][a];
    } else {
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                for (int k = 0; k < 2; ++k) v[i][j][k] = acc.getValue(c.offsetBy(i, j, k))[a];
    }
    if (lo || hi) {
        float mn = v[0][0][0], mx = v[0][0][0];
        for (int i = 0; i < 8; ++i) {
            mn = std::min(mn, (&v[0][0][0])[i]);
            mx = std::max(mx, (&v[0][0][0])[i]);
        }
        if (lo) *lo = mn;
        if (hi) *hi = mx;
    }
    return interpolateStencil(v, f);
}

/// Full velocity at index-space position @a p.
template<typename AccT>
openvdb::Vec3d sampleVelocity(AccT& acc, const openvdb::Vec3d& p)
{
    return openvdb::Vec3d(sampleComponent(acc, 0, p), sampleComponent(acc, 1, p),
                          sampleComponent(acc, 2, p));
}

/// World-space sampler of a MAC grid: `Vec3f operator()(const Vec3f& world)`.
class MacSampler {
public:
    explicit MacSampler(const openvdb::Vec3fGrid& mac)
        : mAcc(mac.tree()), mXform(&mac.transform())
    {
    }
    openvdb::Vec3f operator()(const openvdb::Vec3f& world)
    {
        return openvdb::Vec3f(sampleVelocity(mAcc, mXform->worldToIndex(openvdb::Vec3d(world))));
    }

private:
    openvdb::tree::ValueAccessor<const openvdb::Vec3fTree> mAcc;
    const openvdb::math::Transform* mXform;
};

/// MacSampler for particles sorted by leaf (ParticleSet::sortByLeaf): it copies the velocity of
/// the particle's leaf and a halo of kHalo voxels into a dense block once, and samples every
/// particle whose stencils lie in the block from it (particles moving a cell or two in a step
/// stay in it), so thousands of markers per leaf cost no tree access. Anything outside the
/// block is sampled through the tree; both give MacSampler's values bitwise.
class LeafCachedMacSampler {
public:
    explicit LeafCachedMacSampler(const openvdb::Vec3fGrid& mac)
        : mAcc(mac.tree()), mXform(&mac.transform()), mBlock(kSide * kSide * kSide)
    {
    }
    openvdb::Vec3f operator()(const openvdb::Vec3f& world)
    {
        const openvdb::Vec3d p = mXform->worldToIndex(openvdb::Vec3d(world));
        openvdb::Vec3f out;
        for (int a = 0; a < 3; ++a) {
            openvdb::Vec3d q = p;
            q[a] += 0.5;
            const openvdb::Coord c(int(std::floor(q[0])), int(std::floor(q[1])),
                                   int(std::floor(q[2])));
            if (!inBlock(c)) {
                // One miss is a midpoint across the leaf's edge: the tree serves it. A run of
                // misses means the particles have moved on to the next leaf: move the block.
                if (!mLoaded || ++mMisses >= kReloadAfter) load(c);
                if (!inBlock(c)) {
                    out[a] = sampleComponent(mAcc, a, p);
                    continue;
                }
            }
            mMisses = 0;
            const openvdb::Coord o = c - mOrigin;
            const size_t base = (size_t(o[0]) * kSide + size_t(o[1])) * kSide + size_t(o[2]);
            float v[2][2][2];
            for (int i = 0; i < 2; ++i)
                for (int j = 0; j < 2; ++j)
                    for (int k = 0; k < 2; ++k)
                        v[i][j][k] = mBlock[base + (size_t(i) * kSide + size_t(j)) * kSide + k][a];
            out[a] = interpolateStencil(v, q - c.asVec3d());
        }
        return out;
    }

private:
    static constexpr int kLeaf = int(openvdb::Vec3fTree::LeafNodeType::DIM);
    static constexpr int kHalo = 2;
    static constexpr int kSide = kLeaf + 2 * kHalo;
    static constexpr int kReloadAfter = 6;

    /// True if the 2x2x2 stencil from @a c lies in the block.
    bool inBlock(const openvdb::Coord& c) const
    {
        if (!mLoaded) return false;
        for (int d = 0; d < 3; ++d)
            if (c[d] < mOrigin[d] || c[d] + 1 >= mOrigin[d] + kSide) return false;
        return true;
    }

    /// The block around the leaf holding @a c.
    void load(const openvdb::Coord& c)
    {
        const openvdb::Coord leaf(c[0] & ~(kLeaf - 1), c[1] & ~(kLeaf - 1), c[2] & ~(kLeaf - 1));
        mOrigin = leaf - openvdb::Coord(kHalo);
        mMisses = 0;
        size_t n = 0;
        for (int i = 0; i < kSide; ++i)
            for (int j = 0; j < kSide; ++j)
                for (int k = 0; k < kSide; ++k)
                    mBlock[n++] = mAcc.getValue(mOrigin.offsetBy(i, j, k));
        mLoaded = true;
    }

    openvdb::tree::ValueAccessor<const openvdb::Vec3fTree> mAcc;
    const openvdb::math::Transform* mXform;
    std::vector<openvdb::Vec3f> mBlock;
    openvdb::Coord mOrigin;
    bool mLoaded = false;
    int mMisses = 0;
};

} // namespace spindrift
