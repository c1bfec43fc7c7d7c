// SPDX-License-Identifier: Apache-2.0
/// @file MacSampler.h
/// @brief Trilinear sampling of the staggered MAC velocity (one per thread: holds an accessor).
#pragma once

#include <openvdb/openvdb.h>

#include "core/LeafBlock.h"
#include "core/LeafStencil.h"
#include "core/WorldToIndex.h"

#include <algorithm>
#include <type_traits>
#include <vector>
#include <cmath>
#include <limits>

namespace spindrift {

/// @a x, held as a float. GCC 12 compiles C++ with -fexcess-precision=fast, under which its
/// vectoriser may drop a double's rounding to float when the float is widened again at once
/// (seen in the velocity samples, whose components the traces use as doubles): the samplers
/// must agree bitwise, so the rounded value is pinned in a register the compiler cannot see
/// through.
inline float keepFloat(float x)
{
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    asm("" : "+x"(x));
#elif defined(__GNUC__) && defined(__aarch64__)
    asm("" : "+w"(x));
#endif
    return x;
}

/// The trilinear interpolation every MAC sample uses (in double, so samplers agree bitwise).
/// Always inlined: as a call it cost a velocity sample as much as the arithmetic (the stencil
/// went through memory).
[[gnu::always_inline]] inline double interpolateStencilUnrounded(const float (&v)[2][2][2],
                                                                 const openvdb::Vec3d& f)
{
    auto lerp = [](double x, double y, double t) { return x + (y - x) * t; };
    const double z00 = lerp(v[0][0][0], v[0][0][1], f[2]), z01 = lerp(v[0][1][0], v[0][1][1], f[2]);
    const double z10 = lerp(v[1][0][0], v[1][0][1], f[2]), z11 = lerp(v[1][1][0], v[1][1][1], f[2]);
    return lerp(lerp(z00, z01, f[1]), lerp(z10, z11, f[1]), f[0]);
}

/// interpolateStencilUnrounded, rounded to the float every sampler returns.
[[gnu::always_inline]] inline float interpolateStencil(const float (&v)[2][2][2],
                                                       const openvdb::Vec3d& f)
{
    return keepFloat(float(interpolateStencilUnrounded(v, f)));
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

/// The MAC velocity around one leaf, copied densely (core/LeafBlock.h) with a halo of `halo`
/// voxels on every side. Samples give sampleComponent's values bitwise.
class VelocityBlock {
public:
    VelocityBlock(const openvdb::Vec3fTree& tree, int halo) : mBlock(tree, halo) {}
    bool loaded() const { return mBlock.loaded(); }
    /// The origin of the leaf the block is centred on.
    openvdb::Coord leafOrigin() const { return mBlock.leafOrigin(); }
    static openvdb::Coord leafOf(const openvdb::Coord& c) { return Block::leafOf(c); }
    /// Copy the block around the leaf at @a leafOrigin.
    void load(const openvdb::Coord& leafOrigin) { mBlock.load(leafOrigin); }
    /// True if the 2x2x2 stencil from @a c lies in the block.
    bool holds(const openvdb::Coord& c) const { return mBlock.holds(c); }
    /// LeafBlock::follow: for samples in leaf order.
    bool follow(const openvdb::Coord& c) { return mBlock.follow(c); }

    /// sampleComponent(tree, a, p, lo, hi).
    float component(int a, const openvdb::Vec3d& p, float* lo = nullptr, float* hi = nullptr)
    {
        openvdb::Vec3d q = p;
        q[a] += 0.5;
        const openvdb::Coord c(int(std::floor(q[0])), int(std::floor(q[1])), int(std::floor(q[2])));
        if (!holds(c)) return sampleComponent(accessor(), a, p, lo, hi);
        return componentInBlock(a, q, c, lo, hi);
    }
    /// (component(0, p), component(1, p), component(2, p)), sharing their floors.
    openvdb::Vec3d velocity(const openvdb::Vec3d& p) { return sample<false>(p); }
    /// velocity(p) in float, for samples in leaf order: the block follows them
    /// (LeafBlock::follow). The same values (each component is a float), rounded once, where
    /// the vector is made, rather than pinned one by one.
    openvdb::Vec3f followingVelocity(const openvdb::Vec3d& p)
    {
        return sample<true, openvdb::Vec3f>(p);
    }
    /// velocity at @a N points: the same values, with the samples' arithmetic interleaved
    /// when the block holds them all (each alone is a chain of dependent loads and sums;
    /// several at once keep the core busy).
    template<int N>
    void velocities(const openvdb::Vec3d (&p)[N], openvdb::Vec3d (&v)[N])
    {
        samples<false>(p, v);
    }
    /// followingVelocity at each of @a N points in turn, as velocities() interleaves them.
    template<int N>
    void followingVelocities(const openvdb::Vec3d (&p)[N], openvdb::Vec3f (&v)[N])
    {
        samples<true>(p, v);
    }
    openvdb::tree::ValueAccessor<const openvdb::Vec3fTree>& accessor() { return mBlock.accessor(); }

    /// The sample from a stencil known to lie in the block (@a q shifted, @a c its floor).
    float componentInBlock(int a, const openvdb::Vec3d& q, const openvdb::Coord& c,
                           float* lo = nullptr, float* hi = nullptr) const
    {
        float v[2][2][2];
        stencilOf(mBlock.at(c), a, v);
        stencilExtrema(v, lo, hi);
        return interpolateStencil(v, q - c.asVec3d());
    }

private:
    using Block = LeafBlock<openvdb::Vec3fTree>;

    /// Component @a a of the 2x2x2 stencil whose first voxel is @a base in the block.
    void stencilOf(const openvdb::Vec3f* base, int a, float (&v)[2][2][2]) const
    {
        const size_t sx = mBlock.strideX(), sy = mBlock.strideY();
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
                for (int k = 0; k < 2; ++k) v[i][j][k] = base[i * sx + j * sy + k][a];
    }

    /// Component a's stencil starts at floor(p + 0.5 e_a), which is floor(p) but along a.
    template<bool Follow, typename Out = openvdb::Vec3d>
    Out sample(const openvdb::Vec3d& p)
    {
        using Real = typename Out::ValueType;
        constexpr bool kPin = std::is_same_v<Real, double>; // a float result rounds itself
        const openvdb::Coord lo = floorCoord(p);
        Out out;
        // Every component's stencil lies in [lo, lo + 2]. One test serves the three, with the
        // answer (and the block's state after) each of theirs would have given.
        const openvdb::Coord hi = lo.offsetBy(2);
        if (Follow ? mBlock.followBox(lo, hi) : mBlock.holdsBox(lo, hi)) {
            const openvdb::Vec3f* base = mBlock.at(lo);
            const openvdb::Vec3d f(p[0] - lo[0], p[1] - lo[1], p[2] - lo[2]);
            const double x = componentFrom<0>(base, p, lo, f), y = componentFrom<1>(base, p, lo, f),
                         z = componentFrom<2>(base, p, lo, f);
            if constexpr (kPin) {
                // Each rounded to float, after all three sums (so they may share registers).
                out = Out(keepFloat(float(x)), keepFloat(float(y)), keepFloat(float(z)));
            } else {
                out = Out(Real(x), Real(y), Real(z)); // a float result rounds itself
            }
            return out;
        }
        for (int a = 0; a < 3; ++a) {
            openvdb::Vec3d q = p;
            q[a] += 0.5;
            openvdb::Coord c = lo;
            c[a] = int(std::floor(q[a]));
            const bool inBlock = Follow ? follow(c) : holds(c);
            out[a] = inBlock ? componentInBlock(a, q, c) : sampleComponent(accessor(), a, p);
        }
        return out;
    }

    /// sample<Follow, Out>() at each of @a N points: interleaved (manyInBlock) when the block
    /// holds every point's box [lo, lo + 2], else one after another. Following, the first
    /// point's test is the one that may reset the block's misses, as its own sample's would.
    template<bool Follow, int N, typename Out>
    void samples(const openvdb::Vec3d (&p)[N], Out (&v)[N])
    {
        openvdb::Coord lo[N];
        bool all = true;
        for (int i = 0; i < N; ++i) {
            lo[i] = floorCoord(p[i]);
            const openvdb::Coord hi = lo[i].offsetBy(2);
            all = all && (Follow && i == 0 ? mBlock.followBox(lo[i], hi) : mBlock.holdsBox(lo[i], hi));
        }
        if (!all) {
            for (int i = 0; i < N; ++i) v[i] = sample<Follow, Out>(p[i]);
            return;
        }
        manyInBlock(p, lo, v);
    }

    /// sample() at @a N points whose boxes [lo, lo + 2] the block holds, their sums
    /// interleaved; each point's values and roundings are sample()'s.
    template<int N, typename Out>
    void manyInBlock(const openvdb::Vec3d (&p)[N], const openvdb::Coord (&lo)[N],
                     Out (&out)[N]) const
    {
        using Real = typename Out::ValueType;
        double c[N][3];
        for (int i = 0; i < N; ++i) {
            const openvdb::Vec3f* base = mBlock.at(lo[i]);
            const openvdb::Vec3d f(p[i][0] - lo[i][0], p[i][1] - lo[i][1], p[i][2] - lo[i][2]);
            c[i][0] = componentFrom<0>(base, p[i], lo[i], f);
            c[i][1] = componentFrom<1>(base, p[i], lo[i], f);
            c[i][2] = componentFrom<2>(base, p[i], lo[i], f);
        }
        for (int i = 0; i < N; ++i) {
            if constexpr (std::is_same_v<Real, double>) {
                out[i] = Out(keepFloat(float(c[i][0])), keepFloat(float(c[i][1])),
                             keepFloat(float(c[i][2])));
            } else {
                out[i] = Out(Real(c[i][0]), Real(c[i][1]), Real(c[i][2])); // rounds itself
            }
        }
    }

    /// componentInBlock(A, q, c) with q = p + 0.5 e_A and c its floor, for a block that holds
    /// [lo, lo + 2] (@a base = at(lo), @a f = p - lo): the same values in the same order, the
    /// component and the strides known at compile time.
    template<int A>
    double componentFrom(const openvdb::Vec3f* base, const openvdb::Vec3d& p,
                         const openvdb::Coord& lo, openvdb::Vec3d f) const
    {
        const double qa = p[A] + 0.5;
        const int ca = int(std::floor(qa));
        f[A] = qa - ca;
        const size_t stride = A == 0 ? mBlock.strideX() : A == 1 ? mBlock.strideY() : 1;
        float v[2][2][2];
        stencilOf(base + size_t(ca - lo[A]) * stride, A, v);
        return interpolateStencilUnrounded(v, f); // the caller rounds it to float
    }

    Block mBlock;
};

/// MacSampler for particles sorted by leaf (ParticleSet::sortByLeaf): a VelocityBlock with a
/// 2-voxel halo around the particle's leaf, so thousands of markers per leaf (moving a cell or
/// two in a step) cost no tree access. Values are MacSampler's bitwise.
class LeafCachedMacSampler {
public:
    explicit LeafCachedMacSampler(const openvdb::Vec3fGrid& mac)
        : mBlock(mac.tree(), 2), mToIndex(mac.transform())
    {
    }
    openvdb::Vec3f operator()(const openvdb::Vec3f& world)
    {
        return mBlock.followingVelocity(mToIndex(openvdb::Vec3d(world)));
    }
    /// operator() at each of @a N points, the samples interleaved.
    template<int N>
    void operator()(const openvdb::Vec3f (&x)[N], openvdb::Vec3f (&v)[N])
    {
        openvdb::Vec3d p[N];
        for (int i = 0; i < N; ++i) p[i] = mToIndex(openvdb::Vec3d(x[i]));
        mBlock.followingVelocities(p, v);
    }

private:
    VelocityBlock mBlock;
    WorldToIndex mToIndex;
};

} // namespace spindrift
