// SPDX-License-Identifier: Apache-2.0
/// @file LeafBlock.h
/// @brief A leaf of a VDB tree and a halo around it, copied densely, for samples that stay
/// near one leaf (particles sorted by leaf, back-traces from one leaf's faces).
///
/// A sample whose 2x2x2 stencil lies in the block reads it with no tree access; any other goes
/// through the tree. The values are the tree's (a missing leaf is its tile value), so samples
/// from the block are bitwise those of core/LeafStencil.h's.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include "core/LeafStencil.h"

#include <algorithm>
#include <vector>

namespace spindrift {

template<typename TreeT>
class LeafBlock {
public:
    using ValueT = typename TreeT::ValueType;
    using LeafT = typename TreeT::LeafNodeType;
    static constexpr int kLeaf = int(LeafT::DIM);

    LeafBlock(const TreeT& tree, int halo)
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
                    const ValueT* data = leaf ? leaf->buffer().data() : nullptr;
                    const ValueT tile = leaf ? ValueT() : mAcc.getValue(l);
                    const int n = part.max()[2] - part.min()[2] + 1;
                    for (int i = part.min()[0]; i <= part.max()[0]; ++i)
                        for (int j = part.min()[1]; j <= part.max()[1]; ++j) {
                            ValueT* out = &mData[index(Coord(i, j, part.min()[2]))];
                            if (data) {
                                const ValueT* in =
                                    data + LeafT::coordToOffset(Coord(i, j, part.min()[2]));
                                std::copy(in, in + n, out);
                            } else {
                                std::fill(out, out + n, tile);
                            }
                        }
                }
        mLoaded = true;
        mMisses = 0;
    }

    /// True if the 2x2x2 stencil from @a c lies in the block.
    bool holds(const openvdb::Coord& c) const { return holdsBox(c, c.offsetBy(1)); }

    /// True if voxel @a c lies in the block.
    bool holdsVoxel(const openvdb::Coord& c) const { return holdsBox(c, c); }

    /// For samples in leaf order: true if the stencil from @a c is in the block, after moving
    /// the block to @a c's leaf once kReloadAfter samples in a row have missed it. One miss is
    /// a stencil across the halo's edge, cheaper served by the tree; a run of them means the
    /// samples have moved on to the next leaf.
    bool follow(const openvdb::Coord& c)
    {
        if (holds(c)) {
            mMisses = 0;
            return true;
        }
        if (!mLoaded || ++mMisses >= kReloadAfter) load(leafOf(c));
        return holds(c);
    }

    /// follow() for a sample whose stencils all lie in the box [@a lo, @a hi]: true (and the
    /// miss count reset, as follow() on each stencil would) when the block holds the box.
    bool followBox(const openvdb::Coord& lo, const openvdb::Coord& hi)
    {
        if (!holdsBox(lo, hi)) return false;
        mMisses = 0;
        return true;
    }

    /// True if the block holds every voxel of the box [@a lo, @a hi].
    bool holdsBox(const openvdb::Coord& lo, const openvdb::Coord& hi) const
    {
        // Unsigned offsets: one compare per bound and axis (a negative offset wraps high).
        const unsigned side = unsigned(mSide);
        return mLoaded && unsigned(lo[0] - mOrigin[0]) < side &&
               unsigned(lo[1] - mOrigin[1]) < side && unsigned(lo[2] - mOrigin[2]) < side &&
               unsigned(hi[0] - mOrigin[0]) < side && unsigned(hi[1] - mOrigin[1]) < side &&
               unsigned(hi[2] - mOrigin[2]) < side;
    }

    /// The stencil's first value (@a c, which holds() must accept) and the strides to the
    /// others: value (i, j, k) is at(c)[i * strideX() + j * strideY() + k].
    const ValueT* at(const openvdb::Coord& c) const { return &mData[index(c)]; }
    size_t strideY() const { return size_t(mSide); }
    size_t strideX() const { return size_t(mSide) * size_t(mSide); }

    /// The N^3 stencil from @a c (whose first and last voxels the block must hold).
    template<int N>
    void stencil(const openvdb::Coord& c, ValueT (&v)[N][N][N]) const
    {
        const ValueT* base = at(c);
        const size_t sx = strideX(), sy = strideY();
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j)
                for (int k = 0; k < N; ++k) v[i][j][k] = base[i * sx + j * sy + k];
    }

    openvdb::tree::ValueAccessor<const TreeT>& accessor() { return mAcc; }

private:
    static constexpr int kReloadAfter = 6;

    size_t index(const openvdb::Coord& c) const
    {
        const openvdb::Coord o = c - mOrigin;
        return (size_t(o[0]) * size_t(mSide) + size_t(o[1])) * size_t(mSide) + size_t(o[2]);
    }

    openvdb::tree::ValueAccessor<const TreeT> mAcc;
    int mHalo, mSide;
    std::vector<ValueT> mData;
    openvdb::Coord mOrigin;
    bool mLoaded = false;
    int mMisses = 0;
};

/// sampleBox (trilinear, index space) for samples sorted by leaf, such as the markers' phi:
/// a LeafBlock with a 2-voxel halo follows the samples, so markers that moved a cell or two
/// since they were sorted cost no tree access. Values are sampleBox's bitwise.
template<typename TreeT>
class LeafCachedBoxSampler {
public:
    using ValueT = typename TreeT::ValueType;
    explicit LeafCachedBoxSampler(const TreeT& tree) : mBlock(tree, 2) {}

    ValueT operator()(const openvdb::Vec3d& ijk)
    {
        const openvdb::Coord c = floorCoord(ijk);
        if (!mBlock.follow(c)) return sampleBox(mBlock.accessor(), ijk);
        ValueT v[2][2][2];
        mBlock.stencil(c, v);
        return openvdb::tools::BoxSampler::trilinearInterpolation(v, ijk - c.asVec3d());
    }

    /// The tree's value at voxel @a c: from the block where the samples left it, else the tree.
    ValueT value(const openvdb::Coord& c)
    {
        return mBlock.holdsVoxel(c) ? *mBlock.at(c) : mBlock.accessor().getValue(c);
    }

private:
    LeafBlock<TreeT> mBlock;
};

} // namespace spindrift
