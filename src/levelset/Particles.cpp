// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Particles.h>

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <numeric>
#include <tuple>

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

void ParticleSet::compact(const std::vector<uint8_t>& keep)
{
    size_t out = 0;
    for (size_t i = 0; i < size(); ++i) {
        if (!keep[i]) continue;
        position[out] = position[i];
        velocity[out] = velocity[i];
        radius[out] = radius[i];
        id[out] = id[i];
        kind[out] = kind[i];
        age[out] = age[i];
        ++out;
    }
    position.resize(out);
    velocity.resize(out);
    radius.resize(out);
    id.resize(out);
    kind.resize(out);
    age.resize(out);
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

namespace {
template<typename T>
void permute(std::vector<T>& v, const std::vector<size_t>& order)
{
    std::vector<T> out(v.size());
    tbb::parallel_for(size_t(0), order.size(), [&](size_t i) { out[i] = v[order[i]]; });
    v.swap(out);
}
} // namespace

void ParticleSet::sortByLeaf(const math::Transform& xform)
{
    const size_t n = size();
    std::vector<Coord> leaf(n);
    const Int32 mask = ~Int32(FloatTree::LeafNodeType::DIM - 1);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        const Coord c = xform.worldToIndexCellCentered(position[i]);
        leaf[i] = Coord(c.x() & mask, c.y() & mask, c.z() & mask);
    });
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t(0));
    tbb::parallel_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return std::make_tuple(leaf[a].x(), leaf[a].y(), leaf[a].z(), id[a]) <
               std::make_tuple(leaf[b].x(), leaf[b].y(), leaf[b].z(), id[b]);
    });
    permute(position, order);
    permute(velocity, order);
    permute(radius, order);
    permute(id, order);
    permute(kind, order);
    permute(age, order);
    permute(leaf, order);
    buckets.clear();
    for (size_t i = 0; i < n;) {
        size_t j = i;
        while (j < n && leaf[j] == leaf[i]) ++j;
        buckets.push_back({leaf[i], i, j});
        i = j;
    }
}

} // namespace spindrift
