// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Particles.h>

#include "core/WorldToIndex.h"

#include <tbb/parallel_for.h>
#include <tbb/blocked_range.h>

#include <algorithm>
#include <numeric>
#include <cstdint>

namespace spindrift {

using namespace openvdb;

size_t ParticleSet::count(ParticleKind k) const
{
    return size_t(std::count(kind.begin(), kind.end(), k));
}

size_t ParticleSet::memoryBytes() const
{
    return position.capacity() * sizeof(Vec3f) + velocity.capacity() * sizeof(Vec3f) +
           radius.capacity() * sizeof(float) + id.capacity() * sizeof(int64_t) +
           kind.capacity() * sizeof(ParticleKind) + age.capacity() * sizeof(float) + buckets.capacity() * sizeof(Bucket);
}

void ParticleSet::add(const Vec3f& p, const Vec3f& v, float r, ParticleKind k)
{
    position.push_back(p);
    velocity.push_back(v);
    radius.push_back(r);
    id.push_back(nextId++);
    kind.push_back(k);
    age.push_back(0.0f);
}

namespace {
/// Particle @a i's attributes into slot @a out (out <= i: a compaction in place).
void keepAt(ParticleSet& p, size_t out, size_t i)
{
    p.position[out] = p.position[i];
    p.velocity[out] = p.velocity[i];
    p.radius[out] = p.radius[i];
    p.id[out] = p.id[i];
    p.kind[out] = p.kind[i];
    p.age[out] = p.age[i];
}
void resizeAll(ParticleSet& p, size_t n)
{
    p.position.resize(n);
    p.velocity.resize(n);
    p.radius.resize(n);
    p.id.resize(n);
    p.kind.resize(n);
    p.age.resize(n);
}

/// The @a n particles from slot @a from into slots from @a to on (to < from: a run closing up).
void moveRun(ParticleSet& p, size_t to, size_t from, size_t n)
{
    const auto run = [&](auto& v) {
        std::copy(v.begin() + std::ptrdiff_t(from), v.begin() + std::ptrdiff_t(from + n),
                  v.begin() + std::ptrdiff_t(to));
    };
    run(p.position);
    run(p.velocity);
    run(p.radius);
    run(p.id);
    run(p.kind);
    run(p.age);
}
} // namespace

void ParticleSet::compact(const std::vector<uint8_t>& keep)
{
    // Particles before the first deleted one stay where they are.
    const size_t n = size();
    size_t first = 0;
    while (first < n && keep[first]) ++first;
    if (first < n) {
        // In parallel, each chunk after the first gap closes up towards its own start; then the
        // chunks' runs close up, left to right (each run moves before the next one lands on
        // it). The particles keep their order, as in one serial pass.
        constexpr size_t kChunk = size_t(1) << 16;
        const size_t chunks = (n - first + kChunk - 1) / kChunk;
        std::vector<size_t> kept(chunks);
        tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
            const size_t begin = first + c * kChunk, end = std::min(n, begin + kChunk);
            size_t out = begin;
            for (size_t i = begin; i < end; ++i)
                if (keep[i]) {
                    if (out != i) keepAt(*this, out, i);
                    ++out;
                }
            kept[c] = out - begin;
        });
        size_t out = first;
        for (size_t c = 0; c < chunks; ++c) {
            const size_t begin = first + c * kChunk;
            if (out != begin && kept[c] > 0) moveRun(*this, out, begin, kept[c]);
            out += kept[c];
        }
        resizeAll(*this, out);
    }
    buckets.clear();
}

void ParticleSet::append(const ParticleSet& o)
{
    position.insert(position.end(), o.position.begin(), o.position.end());
    velocity.insert(velocity.end(), o.velocity.begin(), o.velocity.end());
    radius.insert(radius.end(), o.radius.begin(), o.radius.end());
    id.insert(id.end(), o.id.begin(), o.id.end());
    kind.insert(kind.end(), o.kind.begin(), o.kind.end());
    age.insert(age.end(), o.age.begin(), o.age.end());
    nextId = std::max(nextId, o.nextId);
    buckets.clear();
}

size_t ParticleSet::moveKindTo(ParticleKind k, ParticleSet& to)
{
    size_t out = 0;
    for (size_t i = 0; i < size(); ++i) {
        if (kind[i] != k) {
            if (out != i) keepAt(*this, out, i);
            ++out;
            continue;
        }
        to.position.push_back(position[i]);
        to.velocity.push_back(velocity[i]);
        to.radius.push_back(radius[i]);
        to.id.push_back(id[i]);
        to.kind.push_back(kind[i]);
        to.age.push_back(age[i]);
    }
    const size_t moved = size() - out;
    if (moved == 0) return 0;
    resizeAll(*this, out);
    buckets.clear();
    to.nextId = std::max(to.nextId, nextId);
    to.buckets.clear();
    return moved;
}

namespace {
/// @a v in @a order. The old array goes when this returns: a sort runs once a frame, and spare
/// arrays kept between sorts held 49 bytes a marker for nothing (a sixth of peer64's peak).
template<typename T>
void permute(std::vector<T>& v, const std::vector<size_t>& order)
{
    std::vector<T> out(v.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, order.size(), 4096), [&](const auto& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) out[i] = v[order[i]];
    });
    v.swap(out);
}

/// The particles at @a position in leaf order, stable: the distinct leaves of @a xform they lie
/// in, sorted (@a heads), each leaf's range in the order (@a start), and the order itself.
/// Counted in @a chunks parallel chunks. Its per-particle arrays go when it returns, before
/// the attributes are permuted.
void leafOrder(const std::vector<Vec3f>& position, const math::Transform& xform, size_t chunks,
               std::vector<Coord>& heads, std::vector<size_t>& start, std::vector<size_t>& order)
{
    const size_t n = position.size();
    const size_t kChunk = (n + chunks - 1) / chunks;
    const Int32 mask = ~Int32(FloatTree::LeafNodeType::DIM - 1);
    std::vector<Coord> leaf(n);
    const WorldToIndex toIndex(xform);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const auto& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const Coord c = toIndex.cell(position[i]);
            leaf[i] = Coord(c.x() & mask, c.y() & mask, c.z() & mask);
        }
    });
    // The distinct leaves, in (x, y, z) order, from the heads of runs of equal leaves.
    std::vector<std::vector<Coord>> chunkHeads(chunks);
    tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
        for (size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e; ++i)
            if (i == 0 || leaf[i] != leaf[i - 1]) chunkHeads[c].push_back(leaf[i]);
        std::sort(chunkHeads[c].begin(), chunkHeads[c].end());
        chunkHeads[c].erase(std::unique(chunkHeads[c].begin(), chunkHeads[c].end()),
                            chunkHeads[c].end());
    });
    for (const auto& h : chunkHeads) heads.insert(heads.end(), h.begin(), h.end());
    std::sort(heads.begin(), heads.end());
    heads.erase(std::unique(heads.begin(), heads.end()), heads.end());
    std::vector<uint32_t> slot(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const auto& r) {
        size_t k = 0;
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (i == r.begin() || leaf[i] != leaf[i - 1])
                k = size_t(std::lower_bound(heads.begin(), heads.end(), leaf[i]) - heads.begin());
            slot[i] = uint32_t(k);
        }
    });
    // A stable counting sort by slot: per chunk histograms, then each chunk's place in each
    // leaf's range follows the chunks' order, so the result is the serial one.
    const size_t leaves = heads.size();
    std::vector<size_t> place(chunks * leaves, 0);
    tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
        size_t* count = &place[c * leaves];
        for (size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e; ++i) ++count[slot[i]];
    });
    start.assign(leaves + 1, 0);
    for (size_t b = 0, sum = 0; b < leaves; ++b) {
        start[b] = sum;
        for (size_t c = 0; c < chunks; ++c) {
            const size_t count = place[c * leaves + b];
            place[c * leaves + b] = sum;
            sum += count;
        }
        start[b + 1] = sum;
    }
    order.resize(n);
    tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
        size_t* next = &place[c * leaves];
        for (size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e; ++i)
            order[next[slot[i]]++] = i;
    });
}

} // namespace

void ParticleSet::sortByLeaf(const math::Transform& xform)
{
    // A counting sort by leaf, then by id inside each leaf: the particles were sorted a frame
    // ago and have moved a few cells at most, so most leaves' runs arrive whole and in id order,
    // and the result is exactly the (leaf, id) order a comparison sort gives.
    const size_t n = size();
    buckets.clear();
    if (n == 0) return;
    // At most 16 chunks of at least 64k particles: the per-chunk histograms cost
    // chunks x leaves.
    const size_t chunks = std::clamp<size_t>(n >> 16, 1, 16);
    std::vector<Coord> heads;
    std::vector<size_t> start, order;
    leafOrder(position, xform, chunks, heads, start, order);
    // A leaf's particles arrive as a few runs already in id order (those that stayed, and
    // those from each neighbour it gained): merge the runs, rather than sort them afresh.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, heads.size(), 16), [&](const auto& r) {
        auto byId = [&](size_t a, size_t b) { return id[a] < id[b]; };
        std::vector<size_t> runs;
        for (size_t b = r.begin(); b != r.end(); ++b) {
            const auto first = order.begin() + std::ptrdiff_t(start[b]);
            const auto last = order.begin() + std::ptrdiff_t(start[b + 1]);
            runs.assign(1, 0);
            for (auto it = first + 1; it < last; ++it)
                if (byId(*it, *(it - 1))) runs.push_back(size_t(it - first));
            runs.push_back(size_t(last - first));
            while (runs.size() > 2) {
                size_t kept = 0;
                for (size_t k = 0; k + 2 < runs.size(); k += 2) {
                    std::inplace_merge(first + std::ptrdiff_t(runs[k]),
                                       first + std::ptrdiff_t(runs[k + 1]),
                                       first + std::ptrdiff_t(runs[k + 2]), byId);
                    runs[kept++] = runs[k];
                }
                if (runs.size() % 2 == 0) runs[kept++] = runs[runs.size() - 2];
                runs[kept++] = runs.back();
                runs.resize(kept);
            }
        }
    });
    bool identity = true;
    for (size_t i = 0; i < n && identity; ++i) identity = order[i] == i;
    if (!identity) {
        permute(position, order);
        permute(velocity, order);
        permute(radius, order);
        permute(id, order);
        permute(kind, order);
        permute(age, order);
    }
    buckets.reserve(heads.size());
    for (size_t b = 0; b < heads.size(); ++b) buckets.push_back({heads[b], start[b], start[b + 1]});
}

} // namespace spindrift
