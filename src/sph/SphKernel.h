// SPDX-License-Identifier: Apache-2.0
/// @file SphKernel.h
/// @brief The diffuse SPH kernel (Losasso et al. 2008, eq. 6) and the leaf-local gather that
/// every SPH grid is built with (private to the library).
///
/// k_p(x) = max(0, 1 - |x - x_p|^2 / r^2), r = kernel_radius * dx. Positions are in the
/// simulation's index space (cell centres on integers; the face of axis a stored in voxel ijk sits
/// at ijk - e_a / 2).
///
/// Gather: the particle store is sorted by leaf, so the particles that can reach an output leaf
/// are those of its own bucket and of its 26 neighbours (the kernel reaches at most 4 cells, a
/// leaf is 8). Each output leaf is filled by one thread from those buckets: no atomics, no dense
/// array, cost following the occupied leaves.
#pragma once

#include <spindrift/SimState.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace spindrift::sph {

constexpr int kLeafDim = 8;

struct Kernel {
    float r;     ///< radius (cells)
    float invR2; ///< 1 / r^2
    explicit Kernel(double radiusCells) : r(float(radiusCells)), invR2(float(1.0 / (radiusCells * radiusCells))) {}
    float operator()(const openvdb::Vec3f& d) const
    {
        const float k = 1.0f - d.lengthSqr() * invR2;
        return k > 0.0f ? k : 0.0f;
    }
    /// Integer range [lo, hi] of sample coordinates within the radius of @a x along one axis,
    /// for samples at integers + @a offset.
    void range(float x, float offset, int& lo, int& hi) const
    {
        lo = int(std::ceil(x - offset - r));
        hi = int(std::floor(x - offset + r));
    }
};

/// Calls f(ijk, k) for each cell centre within the kernel of @a x (index space).
template<typename F>
void forCells(const Kernel& K, const openvdb::Vec3f& x, F&& f)
{
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) K.range(x[a], 0.0f, lo[a], hi[a]);
    for (int i = lo[0]; i <= hi[0]; ++i)
        for (int j = lo[1]; j <= hi[1]; ++j)
            for (int k = lo[2]; k <= hi[2]; ++k) {
                const float w = K(openvdb::Vec3f(float(i), float(j), float(k)) - x);
                if (w > 0) f(openvdb::Coord(i, j, k), w);
            }
}

/// Calls f(ijk, k) for each face of @a axis (stored in voxel ijk at ijk - e_axis / 2) within
/// the kernel of @a x, and inside @a clip when given.
template<typename F>
void forFaces(const Kernel& K, const openvdb::Vec3f& x, int axis, F&& f,
              const openvdb::CoordBBox* clip = nullptr)
{
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        K.range(x[a], a == axis ? -0.5f : 0.0f, lo[a], hi[a]);
        if (clip) {
            lo[a] = std::max(lo[a], clip->min()[a]);
            hi[a] = std::min(hi[a], clip->max()[a]);
        }
    }
    for (int i = lo[0]; i <= hi[0]; ++i)
        for (int j = lo[1]; j <= hi[1]; ++j)
            for (int k = lo[2]; k <= hi[2]; ++k) {
                openvdb::Vec3f p{float(i), float(j), float(k)};
                p[axis] -= 0.5f;
                const float w = K(p - x);
                if (w > 0) f(openvdb::Coord(i, j, k), w);
            }
}

/// Index-space positions of the SPH particles, and which particles take part.
struct SphParticleView {
    std::vector<openvdb::Vec3f> xi; ///< index space
    std::vector<uint8_t> active;    ///< 1 for SPH particles (kind Spray)
};

inline SphParticleView makeView(const ParticleSet& p, const openvdb::math::Transform& xform)
{
    SphParticleView v;
    v.xi.resize(p.size());
    v.active.resize(p.size());
    tbb::parallel_for(size_t(0), p.size(), [&](size_t i) {
        v.xi[i] = openvdb::Vec3f(xform.worldToIndex(p.position[i]));
        v.active[i] = p.kind[i] == ParticleKind::Spray;
    });
    return v;
}

struct CoordHash {
    size_t operator()(const openvdb::Coord& c) const
    {
        return size_t(c.x()) * 73856093u ^ size_t(c.y()) * 19349663u ^ size_t(c.z()) * 83492791u;
    }
};

/// Output leaves (origins) that SPH particles can reach, and for each the buckets to read.
struct LeafPlan {
    std::vector<openvdb::Coord> origins;
    std::vector<std::vector<int>> buckets; ///< per origin: indices into ParticleSet::buckets
};

inline LeafPlan planLeaves(const ParticleSet& p, const SphParticleView& view)
{
    std::unordered_map<openvdb::Coord, int, CoordHash> bucketOf;
    for (size_t b = 0; b < p.buckets.size(); ++b) {
        const auto& bk = p.buckets[b];
        bool any = false;
        for (size_t i = bk.begin; i < bk.end && !any; ++i) any = view.active[i];
        if (any) bucketOf.emplace(bk.origin, int(b));
    }
    std::unordered_map<openvdb::Coord, int, CoordHash> slot;
    LeafPlan plan;
    for (const auto& [origin, b] : bucketOf) {
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const openvdb::Coord o = origin.offsetBy(dx * kLeafDim, dy * kLeafDim, dz * kLeafDim);
                    if (slot.emplace(o, int(plan.origins.size())).second) plan.origins.push_back(o);
                }
    }
    plan.buckets.resize(plan.origins.size());
    tbb::parallel_for(size_t(0), plan.origins.size(), [&](size_t k) {
        const openvdb::Coord o = plan.origins[k];
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    auto it = bucketOf.find(o.offsetBy(dx * kLeafDim, dy * kLeafDim, dz * kLeafDim));
                    if (it != bucketOf.end()) plan.buckets[k].push_back(it->second);
                }
        // Deterministic order: bucket order in the (sorted) store.
        std::sort(plan.buckets[k].begin(), plan.buckets[k].end());
    });
    // Deterministic leaf order, independent of the hash map's iteration order.
    std::vector<size_t> order(plan.origins.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return plan.origins[a] < plan.origins[b];
    });
    LeafPlan sorted;
    for (size_t i : order) {
        sorted.origins.push_back(plan.origins[i]);
        sorted.buckets.push_back(std::move(plan.buckets[i]));
    }
    return sorted;
}

/// For each planned leaf in parallel: @a fn(leafIndex, origin, visit), where visit(f) calls
/// f(particleIndex) for every active particle whose support may touch the leaf.
template<typename Fn>
void forEachPlannedLeaf(const ParticleSet& p, const SphParticleView& view, const LeafPlan& plan,
                        float reach, const Fn& fn)
{
    tbb::parallel_for(size_t(0), plan.origins.size(), [&](size_t k) {
        const openvdb::Coord o = plan.origins[k];
        const openvdb::Vec3f lo = o.asVec3s() - openvdb::Vec3f(reach);
        const openvdb::Vec3f hi = o.asVec3s() + openvdb::Vec3f(kLeafDim - 1 + reach);
        auto visit = [&](auto&& f) {
            for (int b : plan.buckets[k]) {
                const auto& bk = p.buckets[size_t(b)];
                for (size_t i = bk.begin; i < bk.end; ++i) {
                    if (!view.active[i]) continue;
                    const openvdb::Vec3f& x = view.xi[i];
                    if (x.x() < lo.x() || x.y() < lo.y() || x.z() < lo.z() || x.x() > hi.x() ||
                        x.y() > hi.y() || x.z() > hi.z())
                        continue;
                    f(i);
                }
            }
        };
        fn(k, o, visit);
    });
}

} // namespace spindrift::sph
