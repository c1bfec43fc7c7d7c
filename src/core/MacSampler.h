// SPDX-License-Identifier: Apache-2.0
/// @file MacSampler.h
/// @brief Trilinear sampling of the staggered MAC velocity (one per thread: holds an accessor).
#pragma once

#include <openvdb/openvdb.h>

#include "core/LeafStencil.h"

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

/// The min and max of a stencil's 8 values (MacCormack's clamp), into whichever is given.
inline void stencilExtrema(const float (&v)[2][2][2], float* lo, float* hi)
{
    if (!lo && !hi) return;
    float mn = v[0][0][0], mx = v[0][0][0];
    for (int i = 0; i < 8; ++i) {
        mn = std::min(mn, (&v[0][0][0])[i]);
        mx = std::max(mx, (&v[0][0][0])[i]);
    }
    if (lo) *lo = mn;
    if (hi) *hi = mx;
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
    // The 2x2x2 block read leaf-locally (core/LeafStencil.h), then its component a.
    openvdb::Vec3f w[2][2][2];
    fetchBlock<2>(acc, c, w);
    float v[2][2][2];
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 2; ++k) v[i][j][k] = w[i][j][k][a];
    stencilExtrema(v, lo, hi);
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

/// The MAC velocity around one leaf, copied densely: the leaf's 8^3 voxels and a halo of
/// `halo` voxels on every side, read from the neighbouring leaves' buffers (a missing leaf is
/// one tile value). A sample whose stencil lies in the block reads it with no tree access; any
/// other goes through the tree. Both give sampleComponent's values bitwise.
class VelocityBlock {
public:
    VelocityBlock(const openvdb::Vec3fTree& tree, int halo)
        : mAcc(tree), mHalo(halo), mSide(kLeaf + 2 * halo),
          mData(size_t(mSide) * size_t(mSide) * size_t(mSide))
    {
    }
    bool loaded() const { return mLoaded; }
    /// The origin of the leaf the block is centred on.
    openvdb::Coord leafOrigin() const { return mOrigin + openvdb::Coord(mHalo); }
    static openvdb::Coord leafOf(const openvdb::Coord& c)
    {
        return openvdb::Coord(c[0] & ~(kLeaf - 1), c[1] & ~(kLeaf - 1), c[2] & ~(kLeaf - 1));
    }

    /// Copy the block around the leaf at @a leafOrigin.
    void load(const openvdb::Coord& leafOrigin)
    {
        using openvdb::Coord;
        mOrigin = leafOrigin - Coord(mHalo);
        const openvdb::CoordBBox block(mOrigin, mOrigin + Coord(mSide - 1));
        const Coord first = leafOf(block.min()), last = leafOf(block.max());
        for (int x = first[0]; x <= last[0]; x += kLeaf)
            for (int y = first[1]; y <= last[1]; y += kLeaf)
                for (int z = first[2]; z <= last[2]; z += kLeaf) {
                    const Coord l(x, y, z);
                    openvdb::CoordBBox part(l, l + Coord(kLeaf - 1));
                    part.intersect(block);
                    const auto* leaf = mAcc.probeConstLeaf(l);
                    const openvdb::Vec3f* data = leaf ? leaf->buffer().data() : nullptr;
                    const openvdb::Vec3f tile = leaf ? openvdb::Vec3f(0.0f) : mAcc.getValue(l);
                    for (int i = part.min()[0]; i <= part.max()[0]; ++i)
                        for (int j = part.min()[1]; j <= part.max()[1]; ++j) {
                            openvdb::Vec3f* out = &mData[index(Coord(i, j, part.min()[2]))];
                            if (data) {
                                const auto* in =
                                    data + LeafT::coordToOffset(Coord(i, j, part.min()[2]));
                                std::copy(in, in + (part.max()[2] - part.min()[2] + 1), out);
                            } else {
                                std::fill(out, out + (part.max()[2] - part.min()[2] + 1), tile);
                            }
                        }
                }
        mLoaded = true;
    }

    /// True if the 2x2x2 stencil from @a c lies in the block.
    bool holds(const openvdb::Coord& c) const
    {
        if (!mLoaded) return false;
        for (int d = 0; d < 3; ++d)
            if (c[d] < mOrigin[d] || c[d] + 1 >= mOrigin[d] + mSide) return false;
        return true;
    }

    /// sampleComponent(tree, a, p, lo, hi).
    float component(int a, const openvdb::Vec3d& p, float* lo = nullptr, float* hi = nullptr)
    {
        openvdb::Vec3d q = p;
        q[a] += 0.5;
        const openvdb::Coord c(int(std::floor(q[0])), int(std::floor(q[1])), int(std::floor(q[2])));
        if (!holds(c)) return sampleComponent(mAcc, a, p, lo, hi);
        return componentInBlock(a, q, c, lo, hi);
    }
    openvdb::Vec3d velocity(const openvdb::Vec3d& p)
    {
        return openvdb::Vec3d(component(0, p), component(1, p), component(2, p));
    }
    openvdb::tree::ValueAccessor<const openvdb::Vec3fTree>& accessor() { return mAcc; }

    /// The sample from a stencil known to lie in the block (@a q shifted, @a c its floor).
    float componentInBlock(int a, const openvdb::Vec3d& q, const openvdb::Coord& c,
                           float* lo = nullptr, float* hi = nullptr) const
    {
        const size_t base = index(c), sy = size_t(mSide), sx = sy * sy;
        float v[2][2][2];
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                for (int k = 0; k < 2; ++k) v[i][j][k] = mData[base + i * sx + j * sy + k][a];
        stencilExtrema(v, lo, hi);
        return interpolateStencil(v, q - c.asVec3d());
    }

private:
    using LeafT = openvdb::Vec3fTree::LeafNodeType;
    static constexpr int kLeaf = int(LeafT::DIM);

    size_t index(const openvdb::Coord& c) const
    {
        const openvdb::Coord o = c - mOrigin;
        return (size_t(o[0]) * size_t(mSide) + size_t(o[1])) * size_t(mSide) + size_t(o[2]);
    }

    openvdb::tree::ValueAccessor<const openvdb::Vec3fTree> mAcc;
    int mHalo, mSide;
    std::vector<openvdb::Vec3f> mData;
    openvdb::Coord mOrigin;
    bool mLoaded = false;
};

/// MacSampler for particles sorted by leaf (ParticleSet::sortByLeaf): a VelocityBlock with a
/// 2-voxel halo around the particle's leaf, so thousands of markers per leaf (moving a cell or
/// two in a step) cost no tree access. Values are MacSampler's bitwise.
class LeafCachedMacSampler {
public:
    explicit LeafCachedMacSampler(const openvdb::Vec3fGrid& mac)
        : mBlock(mac.tree(), 2), mXform(&mac.transform())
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
            if (!mBlock.holds(c)) {
                // One miss is a midpoint across the leaf's edge: the tree serves it. A run of
                // misses means the particles have moved on to the next leaf: move the block.
                if (!mBlock.loaded() || ++mMisses >= kReloadAfter) {
                    mBlock.load(VelocityBlock::leafOf(c));
                    mMisses = 0;
                }
                if (!mBlock.holds(c)) {
                    out[a] = sampleComponent(mBlock.accessor(), a, p);
                    continue;
                }
            }
            mMisses = 0;
            out[a] = mBlock.componentInBlock(a, q, c);
        }
        return out;
    }

private:
    static constexpr int kReloadAfter = 6;
    VelocityBlock mBlock;
    const openvdb::math::Transform* mXform;
    int mMisses = 0;
};

} // namespace spindrift
