// SPDX-License-Identifier: Apache-2.0
#include "io/FarField.h"

#include "core/Ocean.h"
#include "core/RelaxationZone.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace spindrift {

using namespace openvdb;

namespace {

constexpr int kHalfWidth = 3; // voxels each side of the surface, OpenVDB's level-set default

math::Transform::Ptr farTransform(const Window& w, double vs)
{
    math::Transform::Ptr x = math::Transform::createLinearTransform(vs);
    x->postTranslate(Vec3d(w.min[0], w.min[1], w.min[2]) + Vec3d(0.5 * vs));
    return x;
}

/// Index range [lo, hi) of the cells whose centres lie in world [a, b] along an axis whose
/// cell 0 is centred at origin + vs / 2.
std::pair<int, int> cellsIn(double a, double b, double origin, double vs)
{
    return {int(std::ceil((a - origin) / vs - 0.5 - 1e-9)),
            int(std::floor((b - origin) / vs - 0.5 + 1e-9)) + 1};
}

/// A tree built in slabs of whole leaf columns along x, in parallel, each slab in a tree of its
/// own and the trees merged: @a fill(acc, i0, i1) sets the voxels of the columns i0 <= i < i1.
/// A leaf is never written by two slabs.
template<typename Fill>
FloatTree::Ptr buildBySlabs(float background, int i0, int i1, const Fill& fill)
{
    struct Body {
        float background;
        int i0, i1;
        const Fill* fill;
        FloatTree::Ptr tree;
        Body(float bg, int a, int b, const Fill* f)
            : background(bg), i0(a), i1(b), fill(f), tree(new FloatTree(bg)) {}
        Body(Body& o, tbb::split) : Body(o.background, o.i0, o.i1, o.fill) {}
        void operator()(const tbb::blocked_range<int>& r)
        {
            constexpr int kLeaf = int(FloatTree::LeafNodeType::DIM);
            tree::ValueAccessor<FloatTree> acc(*tree);
            (*fill)(acc, std::max(i0, r.begin() * kLeaf), std::min(i1, r.end() * kLeaf));
        }
        void join(Body& o) { tree->merge(*o.tree, MERGE_NODES); } // disjoint leaves: moved
    };
    constexpr int kLeaf = int(FloatTree::LeafNodeType::DIM);
    const int a = int(std::floor(double(i0) / kLeaf)), b = int(std::ceil(double(i1) / kLeaf));
    Body body(background, i0, i1, &fill);
    if (a < b) tbb::parallel_reduce(tbb::blocked_range<int>(a, b), body);
    return body.tree;
}

} // namespace

FloatGrid::Ptr farFieldOcean(const Scene& scene, const Window& window, double t)
{
    const OceanSpec& spec = firstOcean(scene.liquid);
    const OceanField sea(spec);
    const FarFieldSpec& ff = scene.output.farField;
    const double vs = ff.voxelSize, bg = kHalfWidth * vs;
    const Vec3& lo = window.min;
    const Vec3& hi = window.max;
    // Whole leaves, every voxel of each set from the sea, so nothing is left to a flood fill (an
    // open sheet defeats it: it signs tiles from the scan's neighbours). The extent is met or
    // exceeded by up to 7 voxels.
    constexpr int kLeaf = int(FloatTree::LeafNodeType::DIM);
    auto outward = [](std::pair<int, int> r) {
        return std::pair<int, int>(int(std::floor(double(r.first) / kLeaf)) * kLeaf,
                                   int(std::ceil(double(r.second) / kLeaf)) * kLeaf);
    };
    const auto [i0, i1] = outward(cellsIn(lo[0] - ff.extent, hi[0] + ff.extent, lo[0], vs));
    const auto [k0, k1] = outward(cellsIn(lo[2] - ff.extent, hi[2] + ff.extent, lo[2], vs));
    const int blocksZ = (k1 - k0) / kLeaf;
    // Per block of 8 x 8 columns, the lowest leaf row its band reaches.
    std::vector<int> bandBottom(size_t((i1 - i0) / kLeaf) * blocksZ);
    auto fill = [&](tree::ValueAccessor<FloatTree>& acc, int ib, int ie) {
        double ys[kLeaf][kLeaf], norm[kLeaf][kLeaf];
        for (int bi = ib; bi < ie; bi += kLeaf)
            for (int bk = k0; bk < k1; bk += kLeaf) {
                // The block's surface (eta and slope once per column), then every voxel of the
                // leaves its band reaches.
                double yMin = 1e300, yMax = -1e300;
                for (int di = 0; di < kLeaf; ++di)
                    for (int dk = 0; dk < kLeaf; ++dk) {
                        const double x = lo[0] + (bi + di + 0.5) * vs;
                        const double z = lo[2] + (bk + dk + 0.5) * vs;
                        const auto g = sea.slope(x, z, t);
                        ys[di][dk] = spec.level + sea.elevation(x, z, t);
                        norm[di][dk] = std::sqrt(1 + g[0] * g[0] + g[1] * g[1]);
                        yMin = std::min(yMin, ys[di][dk] - bg * norm[di][dk]);
                        yMax = std::max(yMax, ys[di][dk] + bg * norm[di][dk]);
                    }
                const int j0 = int(std::floor(std::floor((yMin - lo[1]) / vs - 0.5) / kLeaf)) * kLeaf;
                const int j1 = int(std::ceil((std::ceil((yMax - lo[1]) / vs - 0.5) + 1) / kLeaf)) * kLeaf;
                bandBottom[size_t((bi - i0) / kLeaf) * blocksZ + (bk - k0) / kLeaf] = j0;
                for (int di = 0; di < kLeaf; ++di)
                    for (int dk = 0; dk < kLeaf; ++dk)
                        for (int j = j0; j < j1; ++j) {
                            // (y - level - eta) / sqrt(1 + |grad eta|^2), as
                            // OceanField::surfaceDistance.
                            const double y = lo[1] + (j + 0.5) * vs;
                            const double phi = (y - ys[di][dk]) / norm[di][dk];
                            const Coord c(bi + di, j, bk + dk);
                            if (std::abs(phi) < bg) acc.setValueOn(c, float(phi));
                            else acc.setValueOff(c, float(phi < 0 ? -bg : bg));
                        }
            }
    };
    FloatTree::Ptr tree = buildBySlabs(float(bg), i0, i1, fill);
    // The water under the band, down to the sea floor, as inside tiles of leaf size (pruned into
    // larger ones below); the floor and the extent's edges close it.
    const int floorRow = int(std::ceil((spec.floor - lo[1]) / vs / kLeaf)) * kLeaf;
    for (int bi = i0; bi < i1; bi += kLeaf)
        for (int bk = k0; bk < k1; bk += kLeaf) {
            const int top = bandBottom[size_t((bi - i0) / kLeaf) * blocksZ + (bk - k0) / kLeaf];
            for (int j = floorRow; j < top; j += kLeaf)
                tree->addTile(1, Coord(bi, j, bk), float(-bg), false);
        }
    tree->prune();
    FloatGrid::Ptr grid = FloatGrid::create(tree);
    grid->setTransform(farTransform(window, vs));
    grid->setGridClass(GRID_LEVEL_SET);
    grid->setName("ocean");
    return grid;
}

bool inWorkingZone(const Scene& scene, const Window& window, double x, double z)
{
    const Vec3& lo = window.min;
    const Vec3& hi = window.max;
    return x >= lo[0] && x <= hi[0] && z >= lo[2] && z <= hi[2] &&
           relaxationWeight(scene.liquid.boundaryLayer, lo, hi, x, z) == 0;
}

FloatGrid::Ptr windowMask(const Scene& scene, const Window& window)
{
    const double vs = scene.output.farField.voxelSize;
    const BoundaryLayerSpec& layers = scene.liquid.boundaryLayer;
    const Vec3& lo = window.min;
    const Vec3& hi = window.max;
    const auto [i0, i1] = cellsIn(lo[0], hi[0], lo[0], vs);
    const auto [j0, j1] = cellsIn(lo[1], hi[1], lo[1], vs);
    const auto [k0, k1] = cellsIn(lo[2], hi[2], lo[2], vs);
    // The working zone as tiles where it can be; voxels only across the layers.
    const double w = layers.enabled() ? layers.width : 0;
    const auto inset = [&](int side) { return layers.enabled() && layers.sides[side] ? w : 0.0; };
    // Strictly inside the layers' inner edges (a column on an edge has weight 0 too: either way).
    const auto [wi0, wi1] = cellsIn(lo[0] + inset(0), hi[0] - inset(1), lo[0], vs);
    const auto [wk0, wk1] = cellsIn(lo[2] + inset(2), hi[2] - inset(3), lo[2], vs);
    auto fill = [&](tree::ValueAccessor<FloatTree>& acc, int ib, int ie) {
        for (int i = ib; i < ie; ++i) {
            const double x = lo[0] + (i + 0.5) * vs;
            for (int k = k0; k < k1; ++k) {
                if (i >= wi0 && i < wi1 && k >= wk0 && k < wk1) continue; // the tiles' part
                const double z = lo[2] + (k + 0.5) * vs;
                const float m = float(1.0 - relaxationWeight(layers, lo, hi, x, z));
                for (int j = j0; j < j1; ++j) acc.setValueOn(Coord(i, j, k), m);
            }
        }
    };
    FloatTree::Ptr tree = buildBySlabs(0.0f, i0, i1, fill);
    if (wi0 < wi1 && wk0 < wk1 && j0 < j1) {
        FloatTree zone(0.0f);
        zone.sparseFill(CoordBBox(Coord(wi0, j0, wk0), Coord(wi1 - 1, j1 - 1, wk1 - 1)), 1.0f, true);
        tree->merge(zone, MERGE_ACTIVE_STATES);
    }
    FloatGrid::Ptr grid = FloatGrid::create(tree);
    grid->setTransform(farTransform(window, vs));
    grid->setGridClass(GRID_FOG_VOLUME);
    grid->setName("window_mask");
    return grid;
}

} // namespace spindrift
