// SPDX-License-Identifier: Apache-2.0
/// @file SolidExtension.cpp
/// @brief The liquid's phi inside a collider: the liquid's field beside it, continued linearly.
///
/// A collider's face is no liquid surface: phi in solid cells continues the liquid beside
/// them, so the interpolation that advection, reinitialisation, the volume measure and meshing
/// do across the face sees liquid against the wall, not air.
///
/// The continuation is linear extrapolation along the collider's outward normal n (after Aslam,
/// JCP 193, 2004): the liquid's gradient g is carried into the solid unchanged (n . grad g = 0,
/// the whole vector rather than its part along n, which turns with n at edges and corners),
/// and phi is continued with it (n . grad phi = n . g). Both are solved with first-order upwind
/// differences, each solid voxel from its neighbours towards the outside, in one pass from the
/// collider's face inwards. A plane surface continues as the same plane at any angle of the
/// face, and every value comes from the neighbours at one cell.
///
/// Copying the value found along a slanted normal (the first form) read phi at another height:
/// a flat surface bent down inside a sphere, and reinitialisation pulled the still water beside
/// it along. Sampling a point two cells beyond the face and continuing its slope (the second)
/// read, on slanted faces, points up to four cells above or below the voxel, where the narrow
/// band ends and phi is clamped: the continued plane bent there by up to 0.35 dx, and still water
/// at a box's faces grew 3x a second. The neighbours at one cell lie at the voxel's own height
/// wherever the face is steep.
#include "core/SolidExtension.h"

#include <openvdb/math/Operators.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <vector>

namespace spindrift {

using namespace openvdb;

namespace {

struct SolidVoxel {
    float depth; ///< the collider's signed distance there (negative inside)
    Coord ijk;
};

} // namespace

void extendIntoSolid(FloatTree& phiTree, const FloatTree& solidTree, double dx, double onFace,
                     BoolTree* continued)
{
    const float inside = float(onFace * dx);
    // The solid voxels of the band, shallowest first: each one's upwind neighbours (a cell
    // outwards along every axis n points along) lie nearer the face, so one pass in this order
    // finds them already continued.
    std::vector<SolidVoxel> voxels;
    {
        std::mutex lock;
        tree::LeafManager<const FloatTree> leaves(phiTree);
        leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t) {
            tree::ValueAccessor<const FloatTree> solid(solidTree);
            std::vector<SolidVoxel> mine;
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                const float d = solid.getValue(it.getCoord());
                if (d < inside) mine.push_back({d, it.getCoord()});
            }
            if (mine.empty()) return;
            std::lock_guard<std::mutex> guard(lock);
            voxels.insert(voxels.end(), mine.begin(), mine.end());
        });
    }
    if (voxels.empty()) return;
    tbb::parallel_sort(voxels.begin(), voxels.end(), [](const SolidVoxel& a, const SolidVoxel& b) {
        return a.depth > b.depth || (a.depth == b.depth && a.ijk < b.ijk);
    });

    tree::ValueAccessor<FloatTree> phi(phiTree);
    tree::ValueAccessor<const FloatTree> solid(solidTree);
    std::optional<tree::ValueAccessor<BoolTree>> done;
    if (continued) done.emplace(*continued);
    // grad phi at the solid voxels done so far, NaN in a component no neighbour knew.
    constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();
    Vec3fTree gradientTree{Vec3f(kUnknown)};
    tree::ValueAccessor<Vec3fTree> gradients(gradientTree);
    const auto isSolid = [&](const Coord& c) { return solid.getValue(c) < inside; };
    // A sample: inside the band and a cell from its edge, where reinitialisation reads the
    // clamped values beyond the band (its outermost voxels are off by up to 0.06 dx; carried
    // along a slanted normal they reach the surface).
    const float trusted = phiTree.background() - float(dx);
    const auto isSample = [&](const Coord& c) {
        return phi.isValueOn(c) && std::abs(phi.getValue(c)) < trusted;
    };
    // The liquid's gradient at a voxel outside the solid, from its neighbours outside the
    // solid (one-sided beside it), per cell.
    const auto outsideGradient = [&](const Coord& c) {
        Vec3f g;
        for (int a = 0; a < 3; ++a) {
            Coord lo = c, hi = c;
            lo[a] -= 1;
            hi[a] += 1;
            // Beyond the band phi is clamped: a neighbour there is no sample either.
            const bool l = !isSolid(lo) && isSample(lo), h = !isSolid(hi) && isSample(hi);
            if (l && h) g[a] = 0.5f * (phi.getValue(hi) - phi.getValue(lo));
            else if (h) g[a] = phi.getValue(hi) - phi.getValue(c);
            else if (l) g[a] = phi.getValue(c) - phi.getValue(lo);
            else g[a] = kUnknown; // no sample on this axis
        }
        return g;
    };

    for (const SolidVoxel& v : voxels) {
        const Coord& c = v.ijk;
        Vec3d n = math::ISGradient<math::CD_2ND>::result(solid, c);
        const double len = n.length();
        if (len < 1e-12) continue; // the middle of a one-cell wall: no side to continue
        n /= len;
        // Each upwind neighbour inside the band predicts phi here from its value and gradient
        // (a voxel beyond the band holds a clamped value and no gradient): their mean, weighted
        // by how far n points along each axis, is the upwind n . grad phi = n . g.
        struct Upwind {
            double weight;
            int axis, step;
            float value;
        };
        Upwind upwind[3];
        int count = 0;
        double weight = 0;
        Vec3d gradientSum(0.0), gradientWeight(0.0);
        for (int a = 0; a < 3; ++a) {
            const double w = std::abs(n[a]);
            Coord nb = c;
            const int step = n[a] > 0 ? 1 : -1;
            nb[a] += step;
            if (w < 1e-6 || !isSample(nb)) continue;
            upwind[count++] = {w, a, step, phi.getValue(nb)};
            weight += w;
            const Vec3f g = isSolid(nb) ? gradients.getValue(nb) : outsideGradient(nb);
            for (int b = 0; b < 3; ++b)
                if (!std::isnan(g[b])) {
                    gradientSum[b] += w * g[b];
                    gradientWeight[b] += w;
                }
        }
        if (weight == 0) continue;
        Vec3d gradient;
        for (int b = 0; b < 3; ++b)
            gradient[b] = gradientWeight[b] > 0 ? gradientSum[b] / gradientWeight[b] : kUnknown;
        // The gradient is carried in whole (n . grad g = 0), not its part along n: the normal
        // turns at a collider's edges and corners, a plane's gradient does not.
        gradients.setValue(c, Vec3f(gradient));
        for (int b = 0; b < 3; ++b)
            if (std::isnan(gradient[b])) gradient[b] = 0; // no neighbour knew it
        // phi changing along n as fast as a distance does (|slope| dx per cell) means the level
        // sets lie along the face: the face itself is, or was, the nearest surface. Continued,
        // liquid drawn against a wall (phi falling away from it) would meet air inside the wall
        // (Hydrostatic.SeparateBodies read 0.46 m/s), and a face the liquid has left (phi rising
        // away from it) would stay wet inside (a sheet sliding over a block grew by 10 % of its
        // volume). There the value is carried unchanged along n, blended over the last quarter.
        const double slope = gradient.dot(n); // d phi / d n, per cell
        const double linearShare = std::clamp((1.0 - std::abs(slope) / dx) / 0.25, 0.0, 1.0);
        double value = 0;
        for (int i = 0; i < count; ++i) {
            const Upwind& u = upwind[i];
            value += u.weight * (u.value - linearShare * u.step * gradient[u.axis]);
        }
        value /= weight;
        const float background = phiTree.background();
        phi.setValueOnly(c, std::clamp(float(value), -background, background));
        if (done) done->setValueOn(c);
    }
}

} // namespace spindrift
