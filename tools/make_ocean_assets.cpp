// SPDX-License-Identifier: Apache-2.0
/// @file make_ocean_assets.cpp
/// @brief Writes the collider assets of scenes/ocean_lighthouse.json (the paper's Fig. 6) as
/// narrow-band level sets (grid "surface", GRID_LEVEL_SET, world-space transform, half-width 3
/// voxels) from analytic signed distances, evaluated only on the leaves near each surface:
///   beach.vdb       a sloped beach for the 6 x 1.2 x 2 m domain (y up): a 1:4 plane rising
///                   along +x from y = 0 at x = 3 m, curving up into a steeper back bank from
///                   x = 5 m (the still shoreline of a sea at y = 0.5) so it stands above the
///                   domain's top (1.2 m) at the far wall; a few centimetres of fixed relief (a
///                   sum of sines); solid below, across all of z, a few cells past the walls in x
///                   and z, closed at least 0.1 m under the floor;
///   lighthouse.vdb  a lighthouse on a rock in the water at x = 4, z = 1: a lumpy ellipsoid rock
///                   (radius about 0.35 m), a tapered round tower (radius 0.18 m to 0.12 m, top
///                   at y = 1.15 m) and a gallery ring with a railing near its top, the union
///                   (min) of their signed distances.
/// The beach's distance is exact (the closest point on the height field by Gauss-Newton); the
/// tower and gallery are solids of revolution (exact 2D distances to their profiles); the rock's
/// distance is its lumpy implicit function divided by its gradient's length.
///
/// Usage: make_ocean_assets OUT_DIR [--voxel M]   (voxel size in metres, default 0.02)
#include <openvdb/openvdb.h>
#include <openvdb/tools/Prune.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::Vec3d;
using LeafT = openvdb::FloatTree::LeafNodeType;
using Sdf = std::function<double(const Vec3d&)>;

constexpr int kHalfWidth = 3; // narrow-band half-width (voxels)
constexpr int kLeafDim = int(LeafT::DIM);

// ---------------------------------------------------------------------------------------------
// The beach: y = h(x, z), solid below, clipped to a box a margin past the domain's walls.

constexpr double kDomainX = 6.0, kDomainZ = 2.0;
constexpr double kToeX = 3.0;      // the plane meets the floor (y = 0) here
constexpr double kSlope = 0.25;    // 1:4
constexpr double kBankX = 5.0;     // the back bank starts curving up here (y = 0.5)
constexpr double kBankCurve = 0.5; // 1/m: y += kBankCurve (x - kBankX)^2 beyond it
constexpr double kReliefMax = 0.022; // m: the largest |relief|

/// Low-amplitude, fixed relief: a few crossing sines (ripples and shallow hollows).
double relief(double x, double z)
{
    const double tau = 2.0 * M_PI;
    return 0.012 * std::sin(tau * x / 0.9 + 0.3) * std::sin(tau * z / 1.3 + 1.1) +
           0.006 * std::sin(tau * (x + 0.6 * z) / 0.55 + 2.0) +
           0.004 * std::sin(tau * (0.4 * x - z) / 0.35 + 0.5);
}

double beachHeight(double x, double z)
{
    const double bank = std::max(0.0, x - kBankX);
    return kSlope * (x - kToeX) + kBankCurve * bank * bank + relief(x, z);
}

/// Unsigned distance from @a p to the surface y = h(x, z), from the closest point found by
/// Gauss-Newton on |(u, h(u, w), w) - p|^2, started below (or above) p; never more than the
/// vertical distance, which also bounds it.
double heightFieldDistance(const Vec3d& p)
{
    const double eps = 1e-6;
    const double vertical = std::abs(p[1] - beachHeight(p[0], p[2]));
    double u = p[0], w = p[2], best = vertical;
    for (int it = 0; it < 12; ++it) {
        const double h = beachHeight(u, w);
        const double hu = (beachHeight(u + eps, w) - beachHeight(u - eps, w)) / (2 * eps);
        const double hw = (beachHeight(u, w + eps) - beachHeight(u, w - eps)) / (2 * eps);
        const double r0 = u - p[0], r1 = h - p[1], r2 = w - p[2];
        best = std::min(best, std::sqrt(r0 * r0 + r1 * r1 + r2 * r2));
        // Normal equations (J^T J) d = -J^T r with J = [[1, 0], [hu, hw], [0, 1]].
        const double a = 1 + hu * hu, b = hu * hw, c = 1 + hw * hw;
        const double g0 = r0 + hu * r1, g1 = r2 + hw * r1;
        const double det = a * c - b * b;
        const double du = -(c * g0 - b * g1) / det, dw = -(a * g1 - b * g0) / det;
        u += du;
        w += dw;
        if (du * du + dw * dw < 1e-16) break;
    }
    const double r0 = u - p[0], r1 = beachHeight(u, w) - p[1], r2 = w - p[2];
    return std::min(best, std::sqrt(r0 * r0 + r1 * r1 + r2 * r2));
}

struct BeachBox {
    double xMax, yMin, zMin, zMax; // the clip box (open toward -x and +y)
};

BeachBox beachBox(double voxel)
{
    const double m = std::max(4 * voxel, 0.1); // past the walls (m)
    return {kDomainX + m, -m, -m, kDomainZ + m};
}

double beachSdf(const Vec3d& p, const BeachBox& box)
{
    const double below = p[1] - beachHeight(p[0], p[2]);
    const double surface = std::copysign(heightFieldDistance(p), below);
    // Intersection with the clip box: the largest of the signed distances.
    return std::max({surface, box.yMin - p[1], box.zMin - p[2], p[2] - box.zMax, p[0] - box.xMax});
}

/// The leaves of the beach's band: per column of leaves, the heights its footprint (widened by
/// the band) spans, plus the clip box's faces; the cost follows the surface.
std::vector<Coord> beachLeaves(double voxel, const BeachBox& box)
{
    const double band = kHalfWidth * voxel;
    // Where the plane sinks below the clip box's floor the solid ends.
    const double xMin = kToeX + (box.yMin - kReliefMax) / kSlope - band;
    auto leafIndex = [&](double world) { // origin of the leaf holding the voxel at @a world
        const int i = int(std::floor(world / voxel));
        return i & ~(kLeafDim - 1);
    };
    std::vector<Coord> leaves;
    for (int ox = leafIndex(xMin); ox <= leafIndex(box.xMax + band); ox += kLeafDim) {
        for (int oz = leafIndex(box.zMin - band); oz <= leafIndex(box.zMax + band); oz += kLeafDim) {
            // The footprint of the leaf's voxels, widened by the band.
            const double x0 = ox * voxel - band, x1 = (ox + kLeafDim) * voxel + band;
            const double z0 = oz * voxel - band, z1 = (oz + kLeafDim) * voxel + band;
            double hMin = 1e30, hMax = -1e30;
            const int n = 2 * (kLeafDim + 2 * kHalfWidth); // samples at half-voxel spacing
            for (int i = 0; i <= n; ++i)
                for (int k = 0; k <= n; ++k) {
                    const double h = beachHeight(x0 + (x1 - x0) * i / n, z0 + (z1 - z0) * k / n);
                    hMin = std::min(hMin, h);
                    hMax = std::max(hMax, h);
                }
            hMin -= voxel; // what half-voxel sampling may miss of the relief's peaks
            hMax += voxel;
            if (hMax < box.yMin - band) continue; // no solid above the clip floor here
            std::vector<std::pair<double, double>> spans; // world y ranges of band voxels
            spans.emplace_back(std::max(hMin, box.yMin) - band, hMax + band); // the surface
            spans.emplace_back(box.yMin - band, box.yMin + band);             // the floor face
            const bool side = z0 <= box.zMin || z1 >= box.zMax || x1 >= box.xMax;
            if (side) spans.emplace_back(box.yMin - band, hMax + band); // a vertical face
            std::set<int> ys;
            for (const auto& [y0, y1] : spans)
                for (int oy = leafIndex(y0); oy <= leafIndex(y1); oy += kLeafDim) ys.insert(oy);
            for (int oy : ys) leaves.emplace_back(ox, oy, oz);
        }
    }
    return leaves;
}

// ---------------------------------------------------------------------------------------------
// The lighthouse.

const Vec3d kRockCentre(4.0, 0.30, 1.0);
const Vec3d kRockRadii(0.36, 0.30, 0.34);
constexpr double kTowerBase = 0.50, kTowerTop = 1.15; // y (m); the base is inside the rock
constexpr double kTowerR0 = 0.18, kTowerR1 = 0.12;    // radius at the base and the top (m)

using Vec2 = std::array<double, 2>; // (r, y) in a profile of revolution

/// Signed distance to a simple polygon in the (r, y) plane, mirrored about r = 0 (so a solid of
/// revolution's distance is exact): the nearest edge, negative inside (even-odd rule).
double polygonSdf(const std::vector<Vec2>& poly, const Vec2& q)
{
    double d2 = 1e30;
    bool inside = false;
    for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
        const Vec2& a = poly[j];
        const Vec2& b = poly[i];
        const double ex = b[0] - a[0], ey = b[1] - a[1];
        const double t = std::clamp(((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) /
                                        (ex * ex + ey * ey), 0.0, 1.0);
        const double dx = a[0] + t * ex - q[0], dy = a[1] + t * ey - q[1];
        d2 = std::min(d2, dx * dx + dy * dy);
        if ((a[1] > q[1]) != (b[1] > q[1]) &&
            q[0] < a[0] + (q[1] - a[1]) / (b[1] - a[1]) * ex)
            inside = !inside;
    }
    return inside ? -std::sqrt(d2) : std::sqrt(d2);
}

/// An annulus (or, with r0 = 0, a disc) of revolution: r in [r0, r1], y in [y0, y1].
std::vector<Vec2> ring(double r0, double r1, double y0, double y1)
{
    if (r0 <= 0) return {{-r1, y0}, {r1, y0}, {r1, y1}, {-r1, y1}};
    return {{r0, y0}, {r1, y0}, {r1, y1}, {r0, y1}};
}

/// The rock's implicit function: an ellipsoid's distance estimate (|q| (|q| - 1) / |q / R|,
/// q = (p - c) / R) less a fixed sum of sines, so it reads as a weathered boulder.
double rockImplicit(const Vec3d& p)
{
    const Vec3d d = p - kRockCentre;
    const Vec3d q(d[0] / kRockRadii[0], d[1] / kRockRadii[1], d[2] / kRockRadii[2]);
    const Vec3d q2(q[0] / kRockRadii[0], q[1] / kRockRadii[1], q[2] / kRockRadii[2]);
    const double k0 = q.length(), k1 = q2.length();
    const double ellipsoid = k1 > 1e-9 ? k0 * (k0 - 1) / k1 : -kRockRadii[1];
    const double lumps = 0.025 * std::sin(7.1 * p[0] + 1.3) * std::sin(5.3 * p[1] + 0.4) *
                             std::sin(6.2 * p[2] + 2.2) +
                         0.015 * std::sin(13.0 * p[0] + 11.0 * p[2] + 0.7) +
                         0.010 * std::sin(17.0 * p[1] - 9.0 * p[0] + 2.9);
    return ellipsoid - lumps;
}

double lighthouseSdf(const Vec3d& p)
{
    // The rock: its implicit function over its gradient's length, a distance to first order.
    const double h = 1e-4;
    const Vec3d grad(rockImplicit(p + Vec3d(h, 0, 0)) - rockImplicit(p - Vec3d(h, 0, 0)),
                     rockImplicit(p + Vec3d(0, h, 0)) - rockImplicit(p - Vec3d(0, h, 0)),
                     rockImplicit(p + Vec3d(0, 0, h)) - rockImplicit(p - Vec3d(0, 0, h)));
    const double g = grad.length() / (2 * h);
    const double rock = rockImplicit(p) / std::max(g, 0.1);

    static const std::vector<Vec2> tower = {{-kTowerR0, kTowerBase}, {kTowerR0, kTowerBase},
                                            {kTowerR1, kTowerTop}, {-kTowerR1, kTowerTop}};
    static const std::vector<Vec2> gallery = ring(0, 0.22, 0.98, 1.04); // the walkway
    static const std::vector<Vec2> railing = ring(0.18, 0.22, 1.04, 1.10);
    const double dx = p[0] - kRockCentre[0], dz = p[2] - kRockCentre[2];
    const Vec2 q{std::sqrt(dx * dx + dz * dz), p[1]};
    return std::min({rock, polygonSdf(tower, q), polygonSdf(gallery, q), polygonSdf(railing, q)});
}

/// The leaves of the lighthouse's band: those in its bounding box whose centre lies within
/// their half-diagonal (with a 1.5 safety factor for the rock's approximate distance) plus the
/// band of the surface.
std::vector<Coord> lighthouseLeaves(double voxel)
{
    const double band = kHalfWidth * voxel;
    const double reach = 1.2 * std::max(kRockRadii[0], kRockRadii[2]) + band;
    const Vec3d lo(kRockCentre[0] - reach, kRockCentre[1] - 1.2 * kRockRadii[1] - band,
                   kRockCentre[2] - reach);
    const Vec3d hi(kRockCentre[0] + reach, kTowerTop + band, kRockCentre[2] + reach);
    const double halfDiagonal = 0.5 * (kLeafDim - 1) * std::sqrt(3.0) * voxel;
    auto leafIndex = [&](double world) { return int(std::floor(world / voxel)) & ~(kLeafDim - 1); };
    std::vector<Coord> leaves;
    for (int ox = leafIndex(lo[0]); ox <= leafIndex(hi[0]); ox += kLeafDim)
        for (int oy = leafIndex(lo[1]); oy <= leafIndex(hi[1]); oy += kLeafDim)
            for (int oz = leafIndex(lo[2]); oz <= leafIndex(hi[2]); oz += kLeafDim) {
                const Vec3d centre = (Vec3d(ox, oy, oz) + 0.5 * kLeafDim) * voxel;
                if (std::abs(lighthouseSdf(centre)) <= 1.5 * halfDiagonal + band)
                    leaves.emplace_back(ox, oy, oz);
            }
    return leaves;
}

// ---------------------------------------------------------------------------------------------
// A narrow band from a signed distance.

/// A level set of voxel size @a voxel (voxel ijk centred at ((i, j, k) + 1/2) voxel, as the
/// solver's cells are on a domain at the origin): @a sdf at every voxel of @a leaves, active
/// within the band, and every other value (leaf voxels and the tiles around them) the
/// background with the sign of @a sdf there.
FloatGrid::Ptr levelSet(double voxel, const std::vector<Coord>& leaves, const Sdf& sdf)
{
    const float background = float(kHalfWidth * voxel);
    FloatGrid::Ptr grid = FloatGrid::create(background);
    auto xform = openvdb::math::Transform::createLinearTransform(voxel);
    xform->postTranslate(Vec3d(0.5 * voxel));
    grid->setTransform(xform);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName("surface");

    std::vector<LeafT*> nodes;
    nodes.reserve(leaves.size());
    for (const Coord& origin : leaves) nodes.push_back(grid->tree().touchLeaf(origin));
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nodes.size()), [&](const auto& range) {
        for (std::size_t n = range.begin(); n != range.end(); ++n) {
            LeafT& leaf = *nodes[n];
            for (openvdb::Index i = 0; i < LeafT::SIZE; ++i) {
                const Coord ijk = leaf.offsetToGlobalCoord(i);
                const double d = sdf(xform->indexToWorld(ijk));
                if (std::abs(d) < background) leaf.setValueOn(i, float(d));
                else leaf.setValueOff(i, d < 0 ? -background : background);
            }
        }
    });
    // The tiles around the leaves: no band crosses them, so one sample gives their sign.
    for (auto it = grid->tree().beginValueOff(); it; ++it) {
        if (it.isVoxelValue()) continue;
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        const Vec3d centre = xform->indexToWorld(box.min().asVec3d() + 0.5 * (box.dim().asVec3d() - Vec3d(1)));
        it.setValue(sdf(centre) < 0 ? -background : background);
    }
    openvdb::tools::pruneLevelSet(grid->tree());
    return grid;
}

bool write(const FloatGrid::Ptr& grid, const std::string& path, const char* description)
{
    grid->insertMeta("description", openvdb::StringMetadata(description));
    try {
        openvdb::io::File(path).write({grid});
    } catch (const std::exception& e) {
        std::fprintf(stderr, "make_ocean_assets: cannot write %s (%s)\n", path.c_str(), e.what());
        return false;
    }
    const openvdb::CoordBBox b = grid->evalActiveVoxelBoundingBox();
    const Vec3d lo = grid->indexToWorld(b.min().asVec3d() - Vec3d(0.5));
    const Vec3d hi = grid->indexToWorld(b.max().asVec3d() + Vec3d(0.5));
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(path, ec);
    std::printf("%s: surface, %llu active voxels at %g m, bbox [%.3f, %.3f, %.3f] - [%.3f, %.3f, "
                "%.3f] m, %.0f KB\n",
                path.c_str(), (unsigned long long)grid->activeVoxelCount(), grid->voxelSize()[0],
                lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], ec ? 0.0 : bytes / 1024.0);
    return true;
}

int usage(const std::string& why)
{
    std::fprintf(stderr, "make_ocean_assets: %s (usage: make_ocean_assets OUT_DIR [--voxel M])\n",
                 why.c_str());
    return 2;
}

} // namespace

int main(int argc, char** argv)
{
    std::string dir;
    double voxel = 0.02; // m: finer than the scene's cells; the solver resamples
    for (int a = 1; a < argc; ++a) {
        const std::string arg = argv[a];
        if (arg == "--voxel") {
            if (a + 1 >= argc) return usage("--voxel needs a value");
            const char* text = argv[++a];
            char* end = nullptr;
            voxel = std::strtod(text, &end);
            if (end == text || *end != '\0' || !(voxel >= 0.002 && voxel <= 0.1))
                return usage(std::string("--voxel: expected a size in [0.002, 0.1] m, got '") +
                             text + "'");
        } else if (arg.size() > 1 && arg[0] == '-') {
            return usage("unknown option '" + arg + "'");
        } else if (dir.empty()) {
            dir = arg;
        } else {
            return usage("one OUT_DIR only, got '" + dir + "' and '" + arg + "'");
        }
    }
    if (dir.empty()) return usage("no OUT_DIR");
    if (!std::filesystem::is_directory(dir)) return usage("OUT_DIR is not a directory: " + dir);
    openvdb::initialize();

    const BeachBox box = beachBox(voxel);
    FloatGrid::Ptr beach = levelSet(voxel, beachLeaves(voxel, box),
                                    [&box](const Vec3d& p) { return beachSdf(p, box); });
    FloatGrid::Ptr lighthouse = levelSet(voxel, lighthouseLeaves(voxel), lighthouseSdf);
    const bool ok =
        write(beach, dir + "/beach.vdb",
              "ocean_lighthouse beach: a 1:4 slope from y = 0 at x = 3 m into a back bank") &&
        write(lighthouse, dir + "/lighthouse.vdb",
              "ocean_lighthouse lighthouse: rock, tapered tower and gallery at x = 4, z = 1");
    return ok ? 0 : 1;
}
