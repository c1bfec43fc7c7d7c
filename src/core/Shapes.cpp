// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Shapes.h>

#include <spindrift/Assets.h>

#include "core/Ocean.h"
#include "core/SparseClip.h"

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

namespace spindrift {

using namespace openvdb;

double boxSignedDistance(const Vec3d& p, const BBoxd& box)
{
    Vec3d q;
    for (int i = 0; i < 3; ++i) q[i] = std::max(box.min()[i] - p[i], p[i] - box.max()[i]);
    const Vec3d outside(std::max(q[0], 0.0), std::max(q[1], 0.0), std::max(q[2], 0.0));
    return outside.length() + std::min(std::max(q[0], std::max(q[1], q[2])), 0.0);
}

namespace {

using LeafT = FloatTree::LeafNodeType;

/// Rasterise an analytic signed distance into a narrow band, one leaf-sized block at a time.
/// Blocks whose centre is farther from the surface than their half-diagonal plus the band are
/// skipped, so far-inside blocks cost one evaluation and become interior tiles on flood fill.
template<typename SdfT>
FloatGrid::Ptr rasterizeSdf(const SdfT& sdf, const BBoxd& worldBounds,
                            const math::Transform& xform, float halfWidth)
{
    const double dx = xform.voxelSize()[0];
    const float background = float(halfWidth * dx);
    FloatGrid::Ptr grid = FloatGrid::create(background);
    grid->setTransform(xform.copy());
    grid->setGridClass(GRID_LEVEL_SET);

    const double pad = (halfWidth + 1) * dx;
    const Coord lo = xform.worldToIndexCellCentered(worldBounds.min() - Vec3d(pad));
    const Coord hi = xform.worldToIndexCellCentered(worldBounds.max() + Vec3d(pad));
    const int dim = int(LeafT::DIM);
    auto blockStart = [dim](int v) { return v & ~(dim - 1); };

    const double halfDiagonal = std::sqrt(3.0) * 0.5 * dim * dx;
    std::vector<Coord> origins;
    for (int x = blockStart(lo.x()); x <= hi.x(); x += dim)
        for (int y = blockStart(lo.y()); y <= hi.y(); y += dim)
            for (int z = blockStart(lo.z()); z <= hi.z(); z += dim) {
                const Vec3d c = xform.indexToWorld(Vec3d(x, y, z) + Vec3d(0.5 * (dim - 1)));
                if (std::abs(sdf(c)) <= halfDiagonal + background) origins.emplace_back(x, y, z);
            }

    std::vector<LeafT*> leaves(origins.size(), nullptr);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, origins.size()), [&](const auto& r) {
        for (size_t n = r.begin(); n != r.end(); ++n) {
            auto leaf = std::make_unique<LeafT>(origins[n], background);
            bool any = false;
            for (Index i = 0; i < LeafT::SIZE; ++i) {
                const Coord ijk = leaf->offsetToGlobalCoord(i);
                const float d = float(sdf(xform.indexToWorld(ijk)));
                if (std::abs(d) < background) {
                    leaf->setValueOn(i, d);
                    any = true;
                } else {
                    leaf->setValueOff(i, d < 0 ? -background : background);
                }
            }
            if (any) leaves[n] = leaf.release();
        }
    });
    auto& tree = grid->tree();
    for (LeafT* leaf : leaves)
        if (leaf) tree.addLeaf(leaf);
    tools::signedFloodFill(tree);
    return grid;
}

} // namespace

FloatGrid::Ptr levelSetFromSdf(const std::function<double(const Vec3d&)>& sdf,
                               const BBoxd& bounds, const math::Transform& xform, float halfWidth)
{
    return rasterizeSdf(sdf, bounds, xform, halfWidth);
}

namespace {

/// The analytic shapes' signed distance (m), with the bounds their surface lies in; empty for
/// the shapes read from assets.
std::function<double(const Vec3d&)> analyticDistance(const ShapeSpec& shape, BBoxd* bounds)
{
    switch (shape.type) {
    case ShapeSpec::Type::Box: {
        const BBoxd box(Vec3d(shape.min[0], shape.min[1], shape.min[2]),
                        Vec3d(shape.max[0], shape.max[1], shape.max[2]));
        if (bounds) *bounds = box;
        return [box](const Vec3d& p) { return boxSignedDistance(p, box); };
    }
    case ShapeSpec::Type::Sphere: {
        const Vec3d c(shape.center[0], shape.center[1], shape.center[2]);
        const double r = shape.radius;
        if (bounds) *bounds = BBoxd(c - Vec3d(r), c + Vec3d(r));
        return [c, r](const Vec3d& p) { return (p - c).length() - r; };
    }
    case ShapeSpec::Type::Ocean: {
        // The sea surface, cut by the box the parser gave it (domain, extended through walls);
        // the box's top lies far above the waves so only the surface bounds the sea from above.
        auto sea = std::make_shared<const OceanField>(shape.ocean);
        const double top = shape.ocean.level + sea->maxElevation();
        const BBoxd box(Vec3d(shape.min[0], shape.min[1], shape.min[2]),
                        Vec3d(shape.max[0], top + 1.0, shape.max[2]));
        if (bounds) *bounds = BBoxd(box.min(), Vec3d(box.max()[0], top, box.max()[2]));
        return [sea, box](const Vec3d& p) {
            return std::max(sea->surfaceDistance({p[0], p[1], p[2]}), boxSignedDistance(p, box));
        };
    }
    case ShapeSpec::Type::Vdb:
    case ShapeSpec::Type::Mesh: break;
    }
    return {};
}

} // namespace

FloatGrid::Ptr shapeToLevelSet(const ShapeSpec& shape, const math::Transform& xform,
                               float halfWidth)
{
    BBoxd bounds;
    if (const auto sdf = analyticDistance(shape, &bounds))
        return rasterizeSdf(sdf, bounds, xform, halfWidth);
    if (shape.type == ShapeSpec::Type::Mesh) return loadMeshLevelSet(shape, xform, halfWidth);
    if (!shape.isSequence()) return loadLevelSetAsset(shape, xform, halfWidth);
    ShapeSpec first = shape; // a sequence's shape at t = 0
    first.file = shape.sequenceFile(shape.startFrame);
    return loadLevelSetAsset(first, xform, halfWidth);
}

std::function<double(const Vec3d&)> unionDistance(const std::vector<ShapeSpec>& shapes,
                                                  const math::Transform& xform, float halfWidth,
                                                  const BBoxd* clip)
{
    std::vector<std::function<double(const Vec3d&)>> parts;
    for (const ShapeSpec& shape : shapes) {
        if (auto sdf = analyticDistance(shape, nullptr)) {
            parts.push_back(std::move(sdf));
            continue;
        }
        FloatGrid::ConstPtr grid = shapeToLevelSet(shape, xform, halfWidth);
        parts.push_back([grid](const Vec3d& p) {
            return double(tools::BoxSampler::sample(grid->tree(), grid->worldToIndex(p)));
        });
    }
    const std::optional<BBoxd> box = clip ? std::optional<BBoxd>(*clip) : std::nullopt;
    return [parts, box](const Vec3d& p) {
        double d = std::numeric_limits<double>::max();
        for (const auto& part : parts) d = std::min(d, part(p));
        return box ? std::max(d, boxSignedDistance(p, *box)) : d;
    };
}

FloatGrid::Ptr unionOfShapes(const std::vector<ShapeSpec>& shapes, const math::Transform& xform,
                             float halfWidth, const BBoxd* clip)
{
    const double dx = xform.voxelSize()[0];
    FloatGrid::Ptr result = FloatGrid::create(float(halfWidth * dx));
    result->setTransform(xform.copy());
    result->setGridClass(GRID_LEVEL_SET);
    for (const ShapeSpec& shape : shapes) {
        FloatGrid::Ptr g = shapeToLevelSet(shape, xform, halfWidth);
        tools::csgUnion(*result, *g);
    }
    if (clip && !result->tree().empty()) {
        // Keep the liquid inside the domain box: phi = max(phi, d_box), evaluated analytically on
        // the liquid's band and on the box's own band where it crosses the liquid (rasterised
        // only over the liquid's bounds, so a huge domain costs nothing). A CSG intersection with
        // that partial box level set would not do: its band is an open surface there, and flood
        // filling it can call the whole liquid outside.
        const BBoxd box = *clip;
        auto sdf = [&](const Vec3d& p) { return boxSignedDistance(p, box); };
        const BBoxd active = xform.indexToWorld(result->evalActiveVoxelBoundingBox());
        FloatGrid::Ptr faces = rasterizeSdf(sdf, active, xform, halfWidth);
        FloatTree& tree = result->tree();
        tree.topologyUnion(faces->tree());
        const int pad = int(std::ceil(halfWidth));
        clipSparse(tree, CoordBBox(xform.worldToIndexCellCentered(box.min()) - Coord(pad),
                                   xform.worldToIndexCellCentered(box.max()) + Coord(pad)));
        tree.voxelizeActiveTiles();  // the union may leave active tiles; they need max() too
        const float background = tree.background();
        tree::LeafManager<FloatTree> leaves(tree);
        leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const float v = std::max(*it, float(sdf(xform.indexToWorld(it.getCoord()))));
                if (v >= background) leaf.setValueOff(it.pos(), background);
                else if (v <= -background) leaf.setValueOff(it.pos(), -background);
                else it.setValue(v);
            }
        });
        tools::pruneLevelSet(tree);
        tools::signedFloodFill(tree);
    }
    return result;
}

} // namespace spindrift
