// SPDX-License-Identifier: Apache-2.0
#include "levelset/ParticleLevelSet.h"

#include "core/LeafBlock.h"
#include "core/WorldToIndex.h"
#include "levelset/LevelSetAdvect.h"

#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <limits>
#include <mutex>
#include <cmath>
#include <optional>
#include <random>
#include <unordered_map>

namespace spindrift {

using namespace openvdb;

PlsSettings PlsSettings::fromScene(const Scene& scene)
{
    PlsSettings s;
    s.particlesPerCell = scene.pls.particlesPerCell;
    s.removal = scene.pls.removedParticles;
    return s;
}

namespace {

using Accessor = FloatGrid::ConstAccessor;

float sampleWorld(Accessor& acc, const math::Transform& xform, const Vec3f& x)
{
    return sampleBox(acc, xform.worldToIndex(Vec3d(x)));
}

/// phi at world x from samples near one leaf (markers sorted by leaf, seeds of one leaf).
using PhiSampler = LeafCachedBoxSampler<FloatTree>;
float sampleWorld(PhiSampler& phiAt, const WorldToIndex& toIndex, const Vec3f& x)
{
    return phiAt(toIndex(Vec3d(x)));
}

/// Unit normal of phi at world x (central differences of the trilinear field).
Vec3f normalAt(PhiSampler& phiAt, const WorldToIndex& toIndex, const Vec3f& x)
{
    const Vec3d p = toIndex(Vec3d(x));
    Vec3d g;
    for (int a = 0; a < 3; ++a) {
        Vec3d lo = p, hi = p;
        lo[a] -= 0.5;
        hi[a] += 0.5;
        g[a] = phiAt(hi) - phiAt(lo);
    }
    const double len = g.length();
    return len > 1e-12 ? Vec3f(g / len) : Vec3f(0.0f);
}

uint64_t hashCell(const Coord& c, uint64_t seed)
{
    uint64_t h = seed * 0x9E3779B97F4A7C15ull;
    for (int a = 0; a < 3; ++a) {
        h ^= uint64_t(uint32_t(c[a])) + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
        h *= 0xBF58476D1CE4E5B9ull;
    }
    return h ^ (h >> 31);
}

/// Room for @a n particles in every array of @a p, one array at a time: appends of many small
/// sets then neither reallocate nor leave the doubling's spare capacity. An array that grows
/// grows by an eighth at least, so the small seedings of every substep (sources, conversion)
/// reallocate now and then, not each time.
void reserveAll(ParticleSet& p, size_t n)
{
    const auto room = [n](auto& v) {
        if (n > v.capacity()) v.reserve(std::max(n, v.capacity() + v.capacity() / 8));
    };
    room(p.position);
    room(p.velocity);
    room(p.radius);
    room(p.id);
    room(p.kind);
    room(p.age);
}

/// Markers per cell for the cells inside @a box of @a topology's leaves, counted in parallel
/// into a tree of those leaves (a cell of no leaf reads 0; a local reseed's small box costs
/// its leaves, not the whole band). @a counts(i) says whether particle
/// i counts. Markers whose cell lies in no leaf are appended to @a unplaced if it is given.
template<typename Counts>
Int32Tree::Ptr markerCounts(const FloatTree& topology, const ParticleSet& p,
                            const math::Transform& xform, const CoordBBox& box,
                            const Counts& counts, std::vector<size_t>* unplaced = nullptr)
{
    auto grid = std::make_shared<Int32Tree>(0);
    for (auto leaf = topology.cbeginLeaf(); leaf; ++leaf)
        if (box.hasOverlap(leaf->getNodeBoundingBox())) grid->touchLeaf(leaf->origin());
    std::mutex unplacedMutex;
    const WorldToIndex toIndex(xform);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 4096), [&](const auto& r) {
        tree::ValueAccessor<Int32Tree> acc(*grid);
        std::vector<size_t> lost;
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (!counts(i)) continue;
            const Coord c = toIndex.cell(p.position[i]);
            if (!box.isInside(c)) continue;
            if (auto* leaf = acc.probeLeaf(c)) {
                // Integer sums: the same counts whatever the thread schedule.
                Int32* count = &leaf->buffer().data()[Int32Tree::LeafNodeType::coordToOffset(c)];
                __atomic_fetch_add(count, 1, __ATOMIC_RELAXED);
            } else if (unplaced) {
                lost.push_back(i);
            }
        }
        if (!lost.empty()) {
            std::lock_guard<std::mutex> lock(unplacedMutex);
            unplaced->insert(unplaced->end(), lost.begin(), lost.end());
        }
    });
    return grid;
}

} // namespace

void seedMarkers(const FloatGrid& phi, const CoordBBox& cells, ParticleSet& particles,
                 const PlsSettings& s, uint64_t seed, const FloatGrid* solid)
{
    const math::Transform& xform = phi.transform();
    const WorldToIndex toIndex(xform);
    const double dx = xform.voxelSize()[0];
    const float band = float(s.bandCells * dx), rMin = float(s.radiusMin * dx),
                rMax = float(s.radiusMax * dx);
    const Int32Tree::Ptr counts = markerCounts(
        phi.tree(), particles, xform, cells, [&](size_t i) { return isMarker(particles.kind[i]); });

    tree::LeafManager<const FloatTree> leaves(phi.tree());
    std::vector<ParticleSet> perLeaf(leaves.leafCount());
    leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
        if (!cells.hasOverlap(leaf.getNodeBoundingBox())) return; // a local reseed
        PhiSampler phiAt(phi.tree()); // loads the leaf's block at its first seed
        std::optional<Accessor> solidAcc;
        if (solid) solidAcc.emplace(solid->tree());
        ParticleSet& out = perLeaf[n];
        const Int32Tree::LeafNodeType* countLeaf = counts->probeConstLeaf(leaf.origin());
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            if (std::abs(*it) > band + 0.5f * float(dx) * 1.733f) continue; // cell misses band
            const Coord c = it.getCoord();
            if (!cells.isInside(c)) continue;  // ghost cells beyond the domain get none
            if (solidAcc && solidAcc->getValue(c) < 0) continue; // nor do collider cells
            const int have = countLeaf ? countLeaf->getValue(it.pos()) : 0;
            if (have >= s.particlesPerCell) continue;
            std::mt19937_64 rng(hashCell(c, seed));
            std::uniform_real_distribution<float> unit(-0.5f, 0.5f), goal01(0.0f, 1.0f);
            int added = 0;
            for (int attempt = 0; attempt < 3 * s.particlesPerCell &&
                                  have + added < s.particlesPerCell; ++attempt) {
                Vec3f x(xform.indexToWorld(c.asVec3d() +
                                           Vec3d(unit(rng), unit(rng), unit(rng))));
                float d = sampleWorld(phiAt, toIndex, x);
                const float side = d < 0 ? -1.0f : 1.0f;
                const float target = side * (rMin + goal01(rng) * (band - rMin));
                // Attraction: step along the normal towards the target distance.
                float lambda = 1.0f;
                for (int k = 0; k < 15 && std::abs(d - target) > 0.01f * float(dx); ++k) {
                    const Vec3f next = x + lambda * (target - d) * normalAt(phiAt, toIndex, x);
                    const float dn = sampleWorld(phiAt, toIndex, next);
                    if (side * dn < 0 || side * dn > band) {
                        lambda *= 0.5f;
                        continue;
                    }
                    x = next;
                    d = dn;
                }
                if (side * d < rMin * 0.5f || side * d > band) continue;
                if (xform.worldToIndexCellCentered(x) != c) continue; // left its cell
                out.add(x, Vec3f(0.0f), std::clamp(side * d, rMin, rMax),
                        side < 0 ? ParticleKind::Negative : ParticleKind::Positive);
                ++added;
            }
        }
    });
    // Ids in leaf order: the same seeding whatever the thread schedule. Room for all first,
    // and each leaf's seeds freed once moved: a reseed that doubled the markers held the old
    // arrays, their doubled copies and every seed at once (peer64's peak).
    size_t seeds = particles.size();
    for (const ParticleSet& leafSet : perLeaf) seeds += leafSet.size();
    reserveAll(particles, seeds);
    for (ParticleSet& leafSet : perLeaf) {
        if (leafSet.size() == 0) continue;
        for (int64_t& id : leafSet.id) id = particles.nextId++;
        particles.append(leafSet);
        leafSet = ParticleSet();
    }
}

size_t correctWithEscapedMarkers(FloatGrid& phi, const ParticleSet& p, const FloatGrid* solid,
                                 MarkerPhi* read)
{
    std::optional<Accessor> solidAcc;
    if (solid) solidAcc.emplace(solid->tree());
    const math::Transform& xform = phi.transform();
    const WorldToIndex toIndex(xform);
    // phi+ and phi- per touched cell, starting from phi.
    // Finding the escaped markers is the costly part (one phi sample per marker): in parallel.
    // The few escaped ones then merge their spheres serially, in particle order.
    std::vector<uint8_t> isEscaped(p.size(), 0);
    if (read) {
        read->phi.resize(p.size());
        read->stale = std::make_shared<BoolTree>(false);
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 4096), [&](const auto& r) {
        PhiSampler phiAt(phi.tree()); // the markers are sorted by leaf
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (!isMarker(p.kind[i])) continue;
            const float d = phiAt(toIndex(Vec3d(p.position[i])));
            if (read) read->phi[i] = d;
            isEscaped[i] = -sideOf(p.kind[i]) * d > p.radius[i];
        }
    });
    std::unordered_map<Coord, std::pair<float, float>> touched;
    Accessor acc(phi.tree());
    size_t escaped = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        if (!isEscaped[i]) continue;
        const float side = sideOf(p.kind[i]);
        const Vec3f& x = p.position[i];
        ++escaped;
        const Vec3d ijk = xform.worldToIndex(Vec3d(x));
        const Coord base(int(std::floor(ijk[0])), int(std::floor(ijk[1])), int(std::floor(ijk[2])));
        for (int dxi = 0; dxi < 2; ++dxi)
            for (int dyi = 0; dyi < 2; ++dyi)
                for (int dzi = 0; dzi < 2; ++dzi) {
                    const Coord c = base.offsetBy(dxi, dyi, dzi);
                    if (!acc.isValueOn(c)) continue;
                    if (solidAcc && solidAcc->getValue(c) < 0) continue;
                    auto [slot, inserted] = touched.try_emplace(c, acc.getValue(c), acc.getValue(c));
                    const float dist = float((xform.indexToWorld(c) - Vec3d(x)).length());
                    if (side > 0) slot->second.first = std::max(slot->second.first, p.radius[i] - dist);
                    else slot->second.second = std::min(slot->second.second, dist - p.radius[i]);
                }
    }
    auto write = phi.getAccessor();
    std::optional<tree::ValueAccessor<BoolTree>> stale;
    if (read) stale.emplace(*read->stale);
    for (const auto& [c, pm] : touched) {
        write.setValueOnly(c, std::abs(pm.first) <= std::abs(pm.second) ? pm.first : pm.second);
        // The stencils (floor(x) to floor(x) + 1) that hold c.
        if (stale)
            for (int d = 0; d < 8; ++d)
                stale->setValueOn(c.offsetBy(-(d & 1), -((d >> 1) & 1), -((d >> 2) & 1)));
    }
    return escaped;
}

void reinitialize(FloatGrid& phi, const CoordBBox* domain, const FloatTree* solid)
{
    reinitializeLevelSet(phi, domain, solid);
}

namespace {

/// Which of the per-particle rules `settle` applies, in this order.
struct SettleRules {
    bool radii = false;       ///< adjustRadii
    bool localMaxima = false; ///< deleteAtLocalMaxima
    bool removal = false;     ///< removeAndReincorporate
    bool far = false;         ///< deleteFarAndSurplus's band rule
    const BBoxd* domain = nullptr; ///< deleteOutside, with @a solid
    const FloatGrid* solid = nullptr;
};

/// True if phi at cell @a c is a local maximum: no face neighbour above it by more than
/// @a tolerance. @a value(c) reads phi.
template<typename Value>
bool isLocalMaximum(Value&& value, const Coord& c, float tolerance)
{
    const float v = value(c);
    for (int a = 0; a < 3; ++a)
        for (int s = -1; s <= 1; s += 2) {
            Coord n = c;
            n[a] += s;
            if (value(n) > v + tolerance) return false;
        }
    return true;
}

/// isLocalMaximum for every voxel of phi's leaves, computed once per settle pass: each positive
/// marker tested seven values for each cell centre it covered, the same cells again and again
/// (32 markers a cell), and that was half of settle's time. Cells of no leaf are left to
/// isLocalMaximum itself.
class LocalMaxima {
public:
    LocalMaxima(const FloatTree& phi, float tolerance) : mTolerance(tolerance)
    {
        tree::LeafManager<const FloatTree> leaves(phi);
        std::vector<BoolTree::LeafNodeType*> out(leaves.leafCount(), nullptr);
        leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
            tree::ValueAccessor<const FloatTree> acc(phi);
            const CoordBBox box = leaf.getNodeBoundingBox();
            const auto value = [&](const Coord& c) {
                return box.isInside(c) ? leaf.getValue(c) : acc.getValue(c);
            };
            auto maxima = std::make_unique<BoolTree::LeafNodeType>(leaf.origin(), false);
            for (Index i = 0; i < FloatTree::LeafNodeType::SIZE; ++i)
                if (isLocalMaximum(value, leaf.offsetToGlobalCoord(i), tolerance))
                    maxima->setValueOn(i);
            out[n] = maxima.release();
        });
        for (BoolTree::LeafNodeType* leaf : out) mMaxima.addLeaf(leaf);
    }
    /// isLocalMaximum(phi, c): one thread's reader.
    class Reader {
    public:
        Reader(const LocalMaxima& m, PhiSampler& phiAt)
            : mAcc(m.mMaxima), mPhiAt(phiAt), mTolerance(m.mTolerance)
        {
        }
        bool operator()(const Coord& c)
        {
            if (const auto* leaf = mAcc.probeConstLeaf(c)) return leaf->isValueOn(c);
            return isLocalMaximum([&](const Coord& n) { return mPhiAt.value(n); }, c,
                                  mTolerance);
        }

    private:
        tree::ValueAccessor<const BoolTree> mAcc;
        PhiSampler& mPhiAt;
        float mTolerance;
    };

private:
    BoolTree mMaxima{false};
    float mTolerance;
};

/// True if a positive marker's sphere covers the centre of a cell where phi is a local maximum.
bool coversLocalMaximum(LocalMaxima::Reader& isLocalMax, const Vec3d& ijk, float radius,
                        double dx)
{
    // The cell centres the sphere may cover are the corners of the particle's block.
    const Coord base(int(std::floor(ijk[0])), int(std::floor(ijk[1])), int(std::floor(ijk[2])));
    const double r2 = std::pow(double(radius) / dx, 2);
    for (int d = 0; d < 8; ++d) {
        const Coord c = base.offsetBy(d & 1, (d >> 1) & 1, (d >> 2) & 1);
        if ((c.asVec3d() - ijk).lengthSqr() <= r2 && isLocalMax(c)) return true;
    }
    return false;
}

/// Tolerance of the local-maximum test: phi's own rounding on a flat top.
float localMaximumTolerance(double dx) { return float(1e-3 * dx); }

bool isOutside(std::optional<Accessor>& solidAcc, const FloatGrid* solid, const BBoxd& domain,
               const Vec3f& x)
{
    if (!domain.isInside(Vec3d(x))) return true;
    return solidAcc && sampleWorld(*solidAcc, solid->transform(), x) < 0;
}

struct SettleCounts {
    size_t removed = 0, rejoined = 0, deleted = 0;
};

/// The rules that follow the last correction, applied particle by particle with one phi sample
/// each and one compaction. phi does not change between them, so this is exactly the result of
/// running each rule as its own pass over all particles, in the order of SettleRules.
SettleCounts settle(const FloatGrid& phi, ParticleSet& p, const PlsSettings& s,
                    const SettleRules& rules,
                    const std::function<Vec3f(const Vec3f&)>* sampleVelocity, RemovalLog* log,
                    const MarkerPhi* known = nullptr)
{
    if (known && known->phi.size() != p.size()) known = nullptr; // taken of another set
    const math::Transform& xform = phi.transform();
    const WorldToIndex toIndex(xform);
    const double dx = xform.voxelSize()[0];
    const float rMin = float(s.radiusMin * dx), rMax = float(s.radiusMax * dx);
    const float far = float((s.bandCells + 1) * dx);
    const bool deletes = rules.localMaxima || rules.far || rules.domain;
    std::vector<uint8_t> keep(deletes ? p.size() : 0, 1);
    std::atomic<size_t> removed{0}, rejoined{0};
    std::mutex logMutex;
    auto record = [&](std::vector<RemovalLog::Event>& list, size_t i) {
        std::lock_guard<std::mutex> lock(logMutex);
        list.push_back({p.id[i], p.position[i], p.velocity[i]});
    };
    std::optional<LocalMaxima> maxima;
    if (rules.localMaxima) maxima.emplace(phi.tree(), localMaximumTolerance(dx));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        PhiSampler phiAt(phi.tree()); // the particles are sorted by leaf
        std::optional<LocalMaxima::Reader> isLocalMax;
        if (maxima) isLocalMax.emplace(*maxima, phiAt);
        std::optional<Accessor> solidAcc;
        if (rules.solid) solidAcc.emplace(rules.solid->tree());
        std::optional<tree::ValueAccessor<const BoolTree>> stale;
        if (known) stale.emplace(*known->stale);
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d ijk = toIndex(Vec3d(p.position[i]));
            const float d = known && isMarker(p.kind[i]) && !stale->isValueOn(floorCoord(ijk))
                                ? known->phi[i]
                                : phiAt(ijk);
            const float side = sideOf(p.kind[i]);
            if (rules.radii && isMarker(p.kind[i])) p.radius[i] = std::clamp(side * d, rMin, rMax);
            if (rules.localMaxima && p.kind[i] == ParticleKind::Positive &&
                coversLocalMaximum(*isLocalMax, ijk, p.radius[i], dx)) {
                keep[i] = 0;
                continue; // deleted before removal sees it
            }
            if (rules.removal) {
                const float wrong = -side * d;
                if (isMarker(p.kind[i])) {
                    if (s.removal && wrong > 1.5f * p.radius[i]) {
                        p.kind[i] = side < 0 ? ParticleKind::Spray : ParticleKind::Bubble;
                        p.velocity[i] = (*sampleVelocity)(p.position[i]);
                        if (log && side < 0) record(log->removedNegative, i);
                        ++removed;
                    }
                } else if (p.kind[i] == ParticleKind::Spray && log && !log->rejoinSpray) {
                    // spray stays spray
                } else if (wrong < p.radius[i]) {
                    if (log) record(side < 0 ? log->rejoinedSpray : log->surfacedBubbles, i);
                    p.kind[i] = side < 0 ? ParticleKind::Negative : ParticleKind::Positive;
                    p.velocity[i] = Vec3f(0.0f);
                    p.radius[i] = std::clamp(p.radius[i], rMin, rMax);
                    ++rejoined;
                }
            }
            // Escaped markers are kept: they are the correction's evidence.
            if (rules.far && isMarker(p.kind[i]) && side * d > far) keep[i] = 0;
            if (rules.domain && keep[i] && isOutside(solidAcc, rules.solid, *rules.domain,
                                                     p.position[i]))
                keep[i] = 0;
        }
    });
    if (log) {
        auto byId = [](const RemovalLog::Event& a, const RemovalLog::Event& b) { return a.id < b.id; };
        std::sort(log->removedNegative.begin(), log->removedNegative.end(), byId);
        std::sort(log->rejoinedSpray.begin(), log->rejoinedSpray.end(), byId);
        std::sort(log->surfacedBubbles.begin(), log->surfacedBubbles.end(), byId);
    }
    SettleCounts counts{removed.load(), rejoined.load(), 0};
    if (deletes) {
        const size_t before = p.size();
        p.compact(keep);
        counts.deleted = before - p.size();
    }
    return counts;
}

} // namespace

void adjustRadii(const FloatGrid& phi, ParticleSet& p, const PlsSettings& s)
{
    SettleRules rules;
    rules.radii = true;
    settle(phi, p, s, rules, nullptr, nullptr);
}

std::pair<size_t, size_t> removeAndReincorporate(
    const FloatGrid& phi, ParticleSet& p, const PlsSettings& s,
    const std::function<Vec3f(const Vec3f&)>& sampleVelocity, RemovalLog* log)
{
    SettleRules rules;
    rules.removal = true;
    const SettleCounts n = settle(phi, p, s, rules, &sampleVelocity, log);
    return {n.removed, n.rejoined};
}

std::pair<size_t, size_t> settleMarkers(
    const FloatGrid& phi, ParticleSet& p, const PlsSettings& s,
    const std::function<Vec3f(const Vec3f&)>& sampleVelocity, RemovalLog* log,
    const BBoxd& domain, const FloatGrid* solid, const MarkerPhi* known)
{
    SettleRules rules;
    rules.radii = rules.localMaxima = rules.removal = rules.far = true;
    rules.domain = &domain;
    rules.solid = solid;
    const SettleCounts n = settle(phi, p, s, rules, &sampleVelocity, log, known);
    return {n.removed, n.rejoined};
}

void deleteFarAndSurplus(const FloatGrid& phi, ParticleSet& p, const PlsSettings& s,
                         bool surplus)
{
    if (!surplus) {
        SettleRules rules;
        rules.far = true;
        settle(phi, p, s, rules, nullptr, nullptr);
        return;
    }
    const math::Transform& xform = phi.transform();
    const WorldToIndex toIndex(xform);
    const double dx = xform.voxelSize()[0];
    const float far = float((s.bandCells + 1) * dx);
    std::vector<uint8_t> keep(p.size(), 1);
    std::vector<float> depth(p.size(), 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        PhiSampler phiAt(phi.tree()); // the markers are sorted by leaf
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (!isMarker(p.kind[i])) continue;
            depth[i] = sideOf(p.kind[i]) * sampleWorld(phiAt, toIndex, p.position[i]);
            // Escaped markers are kept: they are the correction's evidence.
            if (depth[i] > far) keep[i] = 0;
        }
    });
    // Over-full cells lose their deepest markers (largest s phi - r) first; ties (s phi = r is
    // common: radii are set from phi) go by id, so the choice never depends on the markers'
    // storage order. Counted in parallel; only the markers of over-full cells (and the rare
    // ones in no leaf of phi) are grouped by cell.
    auto eligible = [&](size_t i) { return keep[i] && isMarker(p.kind[i]) && depth[i] >= 0; };
    std::vector<size_t> unplaced;
    const CoordBBox everywhere(Coord(std::numeric_limits<Int32>::min()),
                               Coord(std::numeric_limits<Int32>::max()));
    const Int32Tree::Ptr counts =
        markerCounts(phi.tree(), p, xform, everywhere, eligible, &unplaced);
    std::vector<std::vector<size_t>> crowdedPerChunk;
    std::mutex chunkMutex;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 4096), [&](const auto& r) {
        tree::ValueAccessor<const Int32Tree> acc(*counts);
        std::vector<size_t> crowded;
        for (size_t i = r.begin(); i != r.end(); ++i)
            if (eligible(i) &&
                acc.getValue(toIndex.cell(p.position[i])) > s.particlesPerCell)
                crowded.push_back(i);
        if (crowded.empty()) return;
        std::lock_guard<std::mutex> lock(chunkMutex);
        crowdedPerChunk.push_back(std::move(crowded));
    });
    std::unordered_map<Coord, std::vector<size_t>> cells;
    for (const auto& chunk : crowdedPerChunk)
        for (size_t i : chunk) cells[xform.worldToIndexCellCentered(p.position[i])].push_back(i);
    for (size_t i : unplaced) cells[xform.worldToIndexCellCentered(p.position[i])].push_back(i);
    for (auto& [c, list] : cells) {
        if (int(list.size()) <= s.particlesPerCell) continue;
        std::sort(list.begin(), list.end(), [&](size_t a, size_t b) {
            const float ka = depth[a] - p.radius[a], kb = depth[b] - p.radius[b];
            return ka > kb || (ka == kb && p.id[a] < p.id[b]);
        });
        for (size_t k = 0; k < list.size() - size_t(s.particlesPerCell); ++k) keep[list[k]] = 0;
    }
    p.compact(keep);
}

size_t deleteAtLocalMaxima(const FloatGrid& phi, ParticleSet& p)
{
    SettleRules rules;
    rules.localMaxima = true;
    return settle(phi, p, PlsSettings(), rules, nullptr, nullptr).deleted;
}

void deleteOutside(ParticleSet& p, const BBoxd& domain, const FloatGrid* solid)
{
    std::vector<uint8_t> keep(p.size(), 1);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        std::optional<Accessor> acc;
        if (solid) acc.emplace(solid->tree());
        for (size_t i = r.begin(); i != r.end(); ++i)
            if (isOutside(acc, solid, domain, p.position[i])) keep[i] = 0;
    });
    p.compact(keep);
}

} // namespace spindrift
