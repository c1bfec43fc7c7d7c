// SPDX-License-Identifier: Apache-2.0
#include "io/PointsIO.h"

#include <openvdb/points/PointAttribute.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/tools/PointIndexGrid.h>

#include <algorithm>
#include <memory>

namespace spindrift {

using namespace openvdb;

namespace {

/// One attribute of the particles a filter took, read in place through PointAttributeVector's
/// interface, so nothing is copied: @a picked lists the particles, or is null for all of them.
template<typename T, typename Source>
class PickedAttribute {
public:
    using PosType = T;
    using value_type = T;
    PickedAttribute(const std::vector<Source>& data, const std::vector<size_t>* picked)
        : mData(data), mPicked(picked)
    {
    }
    size_t size() const { return mPicked ? mPicked->size() : mData.size(); }
    void getPos(size_t n, T& xyz) const { xyz = at(n); }
    void get(T& value, size_t n) const { value = at(n); }
    void get(T& value, size_t n, Index) const { value = at(n); }

private:
    T at(size_t n) const { return static_cast<T>(mData[mPicked ? (*mPicked)[n] : n]); }
    const std::vector<Source>& mData;
    const std::vector<size_t>* mPicked;
};

} // namespace

points::PointDataGrid::Ptr toPointsGrid(const ParticleSet& p, const math::Transform& xform,
                                        const std::string& name,
                                        const std::function<bool(ParticleKind)>& filter,
                                        bool withKind, bool withAge)
{
    std::vector<size_t> pickedList;
    const std::vector<size_t>* picked = nullptr; // all of them
    if (!std::all_of(p.kind.begin(), p.kind.end(), filter)) {
        for (size_t i = 0; i < p.size(); ++i)
            if (filter(p.kind[i])) pickedList.push_back(i);
        picked = &pickedList;
    }
    const PickedAttribute<Vec3R, Vec3f> positions(p.position, picked);
    const PickedAttribute<Vec3f, Vec3f> vel(p.velocity, picked);
    const PickedAttribute<float, float> pscale(p.radius, picked), age(p.age, picked);
    const PickedAttribute<int64_t, int64_t> id(p.id, picked);
    const PickedAttribute<int32_t, ParticleKind> kind(p.kind, picked);
    auto index = tools::createPointIndexGrid<tools::PointIndexGrid>(positions, xform);
    // Checkpoints keep positions exact; caches store them as 16-bit fixed point within the
    // voxel (a step of dx / 65536, well under a micrometre at film resolutions).
    auto grid = withKind
                    ? points::createPointDataGrid<points::NullCodec, points::PointDataGrid>(
                          *index, positions, xform)
                    : points::createPointDataGrid<points::FixedPointCodec<false>,
                                                  points::PointDataGrid>(*index, positions, xform);
    grid->setName(name);
    auto& tree = grid->tree();
    points::appendAttribute<Vec3f>(tree, "v");
    points::populateAttribute(tree, index->tree(), "v", vel);
    points::appendAttribute<float>(tree, "pscale");
    points::populateAttribute(tree, index->tree(), "pscale", pscale);
    points::appendAttribute<int64_t>(tree, "id");
    points::populateAttribute(tree, index->tree(), "id", id);
    if (withAge || withKind) {
        points::appendAttribute<float>(tree, "age");
        points::populateAttribute(tree, index->tree(), "age", age);
    }
    if (withKind) {
        points::appendAttribute<int32_t>(tree, "kind");
        points::populateAttribute(tree, index->tree(), "kind", kind);
        grid->insertMeta("next_id", Int64Metadata(p.nextId));
        // A checkpoint's leaves of markers alone hold v = 0 and age = 0 throughout: one value
        // a leaf, not one a marker (16 bytes a marker less in the copy the writer holds).
        points::compactAttributes(tree);
    }
    return grid;
}

ParticleSet fromPointsGrid(const points::PointDataGrid& grid)
{
    ParticleSet p;
    const math::Transform& xform = grid.transform();
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        points::AttributeHandle<Vec3f> P(leaf->constAttributeArray("P"));
        points::AttributeHandle<Vec3f> v(leaf->constAttributeArray("v"));
        points::AttributeHandle<float> r(leaf->constAttributeArray("pscale"));
        points::AttributeHandle<int64_t> id(leaf->constAttributeArray("id"));
        // Cache points grids carry no kind: they hold one kind each (spray, say).
        std::unique_ptr<points::AttributeHandle<int32_t>> kind;
        if (leaf->hasAttribute("kind"))
            kind = std::make_unique<points::AttributeHandle<int32_t>>(leaf->constAttributeArray("kind"));
        std::unique_ptr<points::AttributeHandle<float>> age;
        if (leaf->hasAttribute("age"))
            age = std::make_unique<points::AttributeHandle<float>>(leaf->constAttributeArray("age"));
        for (auto it = leaf->beginIndexOn(); it; ++it) {
            const Vec3d world = xform.indexToWorld(Vec3d(P.get(*it)) + it.getCoord().asVec3d());
            p.position.emplace_back(world);
            p.velocity.push_back(v.get(*it));
            p.radius.push_back(r.get(*it));
            p.id.push_back(id.get(*it));
            p.kind.push_back(kind ? ParticleKind(kind->get(*it)) : ParticleKind::Spray);
            p.age.push_back(age ? age->get(*it) : 0.0f);
        }
    }
    if (auto m = grid.getMetadata<Int64Metadata>("next_id")) p.nextId = m->value();
    return p;
}

} // namespace spindrift
