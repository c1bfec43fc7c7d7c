// SPDX-License-Identifier: Apache-2.0
/// @file LeafStencil.h
/// @brief Interpolation stencils read straight from a leaf's buffer when they lie in one leaf.
///
/// An accessor walk per stencil value (8 for trilinear, 27 for triquadratic) was most of the
/// samplers' cost: when the whole N^3 block falls inside one leaf (for N = 2, 7 times in 8 per
/// axis) one probe and offsets into the buffer read it; otherwise the accessor does. The values
/// and the interpolation are OpenVDB's, so results are bitwise those of tools::BoxSampler and
/// tools::QuadraticSampler.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <cmath>
#include <type_traits>

namespace spindrift {

/// The N^3 values from @a lo (inclusive) through @a acc (N <= DIM of a leaf).
template<int N, typename AccT, typename ValueT>
void fetchBlock(AccT& acc, const openvdb::Coord& lo, ValueT (&v)[N][N][N])
{
    using LeafT = typename std::remove_const_t<typename AccT::TreeType>::LeafNodeType;
    constexpr int kLast = int(LeafT::DIM) - N;  // the block's first offset that still fits
    constexpr int kMask = int(LeafT::DIM) - 1;
    const auto* leaf = ((lo[0] & kMask) <= kLast && (lo[1] & kMask) <= kLast &&
                        (lo[2] & kMask) <= kLast)
                           ? acc.probeConstLeaf(lo)
                           : nullptr;
    if (leaf) {
        const auto* data = leaf->buffer().data();
        const openvdb::Index base = LeafT::coordToOffset(lo);
        constexpr openvdb::Index sx = 1u << (2 * LeafT::LOG2DIM), sy = 1u << LeafT::LOG2DIM;
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j)
                for (int k = 0; k < N; ++k) v[i][j][k] = data[base + i * sx + j * sy + k];
        return;
    }
    // The block straddles leaves: probe each of the (up to 8) leaves it touches once, rather
    // than walking the tree for every value; a tile or background region reads through @a acc.
    const LeafT* leaves[8];
    bool probed[8] = {false, false, false, false, false, false, false, false};
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < N; ++j)
            for (int k = 0; k < N; ++k) {
                const openvdb::Coord c = lo.offsetBy(i, j, k);
                const int slot = (((lo[0] & kMask) + i) >> LeafT::LOG2DIM) |
                                 ((((lo[1] & kMask) + j) >> LeafT::LOG2DIM) << 1) |
                                 ((((lo[2] & kMask) + k) >> LeafT::LOG2DIM) << 2);
                if (!probed[slot]) {
                    leaves[slot] = acc.probeConstLeaf(c);
                    probed[slot] = true;
                }
                v[i][j][k] = leaves[slot] ? leaves[slot]->buffer().data()[LeafT::coordToOffset(c)]
                                          : acc.getValue(c);
            }
}

inline openvdb::Coord floorCoord(const openvdb::Vec3d& p)
{
    return openvdb::Coord(int(std::floor(p[0])), int(std::floor(p[1])), int(std::floor(p[2])));
}

/// tools::BoxSampler::sample(acc, p), leaf-local.
template<typename AccT>
auto sampleBox(AccT& acc, const openvdb::Vec3d& p)
{
    using ValueT = typename std::remove_const_t<typename AccT::TreeType>::ValueType;
    const openvdb::Coord c = floorCoord(p);
    ValueT v[2][2][2];
    fetchBlock<2>(acc, c, v);
    return openvdb::tools::BoxSampler::trilinearInterpolation(v, p - c.asVec3d());
}

} // namespace spindrift
