// SPDX-License-Identifier: Apache-2.0
/// @file LeafMasks.h
/// @brief Morphology on a leaf's 512-bit voxel mask, word by word: the face neighbours of a set
/// of voxels (the level set's band growth) and a box dilation of a whole mask tree (the
/// velocity band). OpenVDB's dilateActiveValues revisits every leaf once per layer; these cost
/// one pass per axis.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NodeMasks.h>

#include <tbb/parallel_for.h>

#include <cstdint>
#include <vector>

namespace spindrift {

/// Voxels of an 8^3 leaf, by offset (x << 6 | y << 3 | z): word x holds the y-z slab, bit 8 y + z.
using LeafVoxels = openvdb::util::NodeMask<3>;

namespace leafmask {

constexpr uint64_t kZ0 = 0x0101010101010101ull; ///< the z = 0 bit of every y row

/// Bits of a word whose z lies in [lo, 7] (every y row).
constexpr uint64_t zFrom(int lo) { return kZ0 * ((0xFFull << lo) & 0xFFull); }
/// Bits of a word whose z lies in [0, hi).
constexpr uint64_t zBelow(int hi) { return kZ0 * ((1ull << hi) - 1); }

/// @a w (one x slab) shifted by @a k along axis 1 (y) or 2 (z), k in [-7, 7]: the part that
/// stays in the leaf and the part that crosses into the neighbour on that side.
inline void shiftWord(uint64_t w, int axis, int k, uint64_t& stay, uint64_t& spill)
{
    if (k == 0) {
        stay = w;
        spill = 0;
    } else if (axis == 1) {
        const int b = 8 * (k > 0 ? k : -k);
        stay = k > 0 ? w << b : w >> b;
        spill = k > 0 ? w >> (64 - b) : w << (64 - b);
    } else if (k > 0) {
        stay = (w << k) & zFrom(k);
        spill = (w >> (8 - k)) & zBelow(k);
    } else {
        const int m = -k;
        stay = (w >> m) & zBelow(8 - m);
        spill = (w << (8 - m)) & zFrom(8 - m);
    }
}

} // namespace leafmask

/// The voxels one face step from @a e: [0] inside its own leaf, [1 + 2 a + s] in the leaf
/// across its -a (s = 0) or +a (s = 1) face.
inline void faceNeighbours(const LeafVoxels& e, LeafVoxels (&out)[7])
{
    for (auto& m : out) m.setOff();
    for (int x = 0; x < 8; ++x) {
        const uint64_t w = e.getWord<uint64_t>(x);
        if (!w) continue;
        (x > 0 ? out[0].getWord<uint64_t>(x - 1) : out[1].getWord<uint64_t>(7)) |= w;
        (x < 7 ? out[0].getWord<uint64_t>(x + 1) : out[2].getWord<uint64_t>(0)) |= w;
        for (int axis = 1; axis < 3; ++axis)
            for (int side = 0; side < 2; ++side) {
                uint64_t stay, spill;
                leafmask::shiftWord(w, axis, side ? 1 : -1, stay, spill);
                out[0].getWord<uint64_t>(x) |= stay;
                out[1 + 2 * axis + side].getWord<uint64_t>(x) |= spill;
            }
    }
}

/// Dilate the active voxels of @a mask by a box of @a radius voxels (0 to 7) on every side:
/// tools::dilateActiveValues(mask, radius, NN_FACE_EDGE_VERTEX, IGNORE_TILES) in three axis
/// passes (a box is the sum of three segments). Active tiles are left as they are.
template<typename TreeT>
void dilateBox(TreeT& mask, int radius)
{
    using namespace openvdb;
    using Leaf = typename TreeT::LeafNodeType;
    static_assert(Leaf::LOG2DIM == 3, "8^3 leaves");
    if (radius <= 0) return;
    for (int axis = 0; axis < 3; ++axis) {
        std::vector<Leaf*> leaves;
        mask.getNodes(leaves);
        // Per leaf: its own dilated voxels, and what crosses into its -axis and +axis
        // neighbours; applied after every leaf is computed.
        std::vector<LeafVoxels> out(3 * leaves.size());
        tbb::parallel_for(size_t(0), leaves.size(), [&](size_t n) {
            const LeafVoxels& in = leaves[n]->getValueMask();
            LeafVoxels& own = out[3 * n];
            LeafVoxels& lo = out[3 * n + 1];
            LeafVoxels& hi = out[3 * n + 2];
            for (int x = 0; x < 8; ++x) {
                const uint64_t w = in.template getWord<uint64_t>(x);
                if (!w) continue;
                for (int k = -radius; k <= radius; ++k) {
                    if (axis == 0) {
                        const int t = x + k;
                        (t < 0 ? lo : t > 7 ? hi : own).template getWord<uint64_t>((t + 8) % 8) |= w;
                    } else {
                        uint64_t stay, spill;
                        leafmask::shiftWord(w, axis, k, stay, spill);
                        own.template getWord<uint64_t>(x) |= stay;
                        (k < 0 ? lo : hi).template getWord<uint64_t>(x) |= spill;
                    }
                }
            }
        });
        tree::ValueAccessor<TreeT> acc(mask);
        for (size_t n = 0; n < leaves.size(); ++n) {
            const Coord o = leaves[n]->origin();
            leaves[n]->getValueMask() |= out[3 * n];
            for (int side = 0; side < 2; ++side) {
                const LeafVoxels& spill = out[3 * n + 1 + side];
                if (spill.isOff()) continue;
                Coord c = o;
                c[axis] += side ? int(Leaf::DIM) : -int(Leaf::DIM);
                acc.touchLeaf(c)->getValueMask() |= spill;
            }
        }
    }
}

} // namespace spindrift
