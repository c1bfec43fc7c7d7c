// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Verify.h>

#include <spindrift/SimState.h>
#include <spindrift/Shapes.h>

#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "levelset/ParticleLevelSet.h"

#include <openvdb/io/File.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>

namespace spindrift {

using namespace openvdb;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A prescribed case: domain size, initial (= exact final) shape, velocity, duration.
struct Case {
    double size;                                        ///< domain [0, size]^3
    std::function<double(const Vec3d&)> sdf;            ///< initial shape
    BBoxd bounds;                                       ///< of the initial shape
    std::function<Vec3d(const Vec3d&, double)> velocity;
    double duration, maxSpeed;
};

Case makeCase(const std::string& name)
{
    if (name == "zalesak") {
        // Enright et al. 2002: sphere r = 15 at (50, 75, 50) in [0, 100]^3, slot 5 wide
        // (x in [47.5, 52.5]) cut through z up to y = 85; one rigid revolution about the z axis
        // through (50, 50) in t = 628.
        const Vec3d c(50, 75, 50);
        const BBoxd slot(Vec3d(47.5, 0, 0), Vec3d(52.5, 85, 100));
        return {100.0,
                [=](const Vec3d& p) {
                    return std::max((p - c).length() - 15.0, -boxSignedDistance(p, slot));
                },
                BBoxd(c - Vec3d(15), c + Vec3d(15)),
                [](const Vec3d& p, double) {
                    return Vec3d(kPi / 314 * (50 - p.y()), kPi / 314 * (p.x() - 50), 0);
                },
                628.0, kPi / 314 * 50 * std::sqrt(2.0)};
    }
    if (name == "deformation") {
        // LeVeque's field with period T = 3: the sphere r = 0.15 at (0.35, 0.35, 0.35) returns.
        const Vec3d c(0.35);
        return {1.0, [=](const Vec3d& p) { return (p - c).length() - 0.15; },
                BBoxd(c - Vec3d(0.15), c + Vec3d(0.15)),
                [](const Vec3d& p, double t) {
                    const double x = kPi * p.x(), y = kPi * p.y(), z = kPi * p.z();
                    const double s = std::cos(kPi * t / 3);
                    return Vec3d(2 * std::sin(x) * std::sin(x) * std::sin(2 * y) * std::sin(2 * z),
                                 -std::sin(2 * x) * std::sin(y) * std::sin(y) * std::sin(2 * z),
                                 -std::sin(2 * x) * std::sin(2 * y) * std::sin(z) * std::sin(z)) *
                           s;
                },
                3.0, 2.0};
    }
    throw InputError("verify: unknown case \"" + name + "\" (expected zalesak or deformation)");
}

/// Volume of the symmetric difference of the two liquids (the L1 norm of the difference of
/// their Heavisides), from sub-samples of each cell the interfaces may cross. Only the two bands
/// are visited: elsewhere both grids hold +-background and agree or are both far from a surface.
double heavisideDifference(const FloatGrid& a, const FloatGrid& b, const CoordBBox& cells)
{
    const double dx = a.voxelSize()[0];
    MaskTree bands(a.tree(), false, TopologyCopy());
    bands.topologyUnion(b.tree());
    auto fa = a.getConstAccessor();
    auto fb = b.getConstAccessor();
    double sum = 0;
    for (auto it = bands.cbeginValueOn(); it; ++it) {
        const Coord ijk = it.getCoord();
        if (!cells.isInside(ijk)) continue;
        const float pa = fa.getValue(ijk), pb = fb.getValue(ijk);
        if ((pa >= dx && pb >= dx) || (pa <= -dx && pb <= -dx)) continue; // both dry or both wet
        int differ = 0;
        forEachSubSample(ijk, [&](const Vec3d& x) {
            differ += (tools::BoxSampler::sample(fa, x) < 0) != (tools::BoxSampler::sample(fb, x) < 0);
        });
        sum += double(differ) / kSubSamples;
    }
    return sum * dx * dx * dx;
}

void writeSurface(const FloatGrid& g, const std::string& path)
{
    FloatGrid::Ptr copy = g.deepCopy();
    copy->setName("surface");
    copy->setGridClass(GRID_LEVEL_SET);
    io::File(path).write({copy});
}

} // namespace

VerifyResult runVerify(const VerifyOptions& o)
{
    openvdb::initialize();
    if (o.resolution < 8) throw InputError("--resolution: must be >= 8, got " +
                                           std::to_string(o.resolution));
    const Case c = makeCase(o.caseName);
    VerifyResult r;
    r.outDir = o.outDir.empty() ? "out/verify/" + o.caseName : o.outDir;
    const std::string& dir = r.outDir;
    std::filesystem::create_directories(dir);

    SimState s;
    const double dx = c.size / o.resolution;
    DomainSpec domain;
    domain.min = {0, 0, 0};
    domain.max = {c.size, c.size, c.size};
    domain.voxelSize = dx;
    s.xform = makeSimTransform(domain);
    s.cells = Coord(o.resolution);
    s.surface = levelSetFromSdf(c.sdf, c.bounds, *s.xform, kLevelSetHalfWidth);
    const FloatGrid::Ptr exact = s.surface->deepCopy();
    writeSurface(*exact, dir + "/initial.vdb");

    PlsSettings pls;
    pls.particlesPerCell = o.particlesPerCell;
    // Kinematic tests keep escaped markers as correctors (Enright et al. 2002): no spray here.
    pls.removal = false;
    const CoordBBox cells(Coord(0), s.cells - Coord(1));
    if (o.particleLevelSet) seedMarkers(*s.surface, cells, s.particles, pls, 0);

    r.initialVolume = liquidVolume(s);
    const auto start = std::chrono::steady_clock::now();
    const int steps = int(std::ceil(c.duration / (dx / c.maxSpeed)));
    const double dt = c.duration / steps;
    const Vec3f noGravity(0.0f);
    for (int n = 0; n < steps; ++n) {
        const double tMid = (n + 0.5) * dt;
        auto velocityAt = [&](const Vec3d& x) { return c.velocity(x, tMid); };
        if (o.particleLevelSet)
            advectParticles(s.particles, dt, noGravity, nullptr, [&] {
                return [&](const Vec3f& x) { return Vec3f(velocityAt(Vec3d(x))); };
            });
        // Semi-Lagrangian level set with an RK2 back-trace through the analytic field.
        const FloatTree& phi0 = s.surface->tree();
        resampleLevelSet(*s.surface, 2, CoordBBox(Coord(-6), s.cells + Coord(5)), [&] {
            return [&, acc = tree::ValueAccessor<const FloatTree>(phi0)](const Coord& ijk) mutable {
                const Vec3d x = s.xform->indexToWorld(ijk);
                const Vec3d mid = x - 0.5 * dt * velocityAt(x);
                const Vec3d back = x - dt * velocityAt(mid);
                return sampleLevelSet(acc, s.xform->worldToIndex(back));
            };
        }, /*normalize=*/!o.particleLevelSet);
        if (o.particleLevelSet) {
            correctWithEscapedMarkers(*s.surface, s.particles);
            reinitialize(*s.surface);
            correctWithEscapedMarkers(*s.surface, s.particles);
            adjustRadii(*s.surface, s.particles, pls);
            removeAndReincorporate(*s.surface, s.particles, pls,
                                   [&](const Vec3f& x) { return Vec3f(velocityAt(Vec3d(x))); });
            if (o.reseedSteps > 0 && (n + 1) % o.reseedSteps == 0) {
                deleteFarAndSurplus(*s.surface, s.particles, pls, true);
                seedMarkers(*s.surface, cells, s.particles, pls, uint64_t(n + 1));
            }
            s.particles.sortByLeaf(*s.xform);
        }
        if (o.progress)
            o.progress(n + 1, steps,
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                           .count());
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.steps = steps;
    r.finalVolume = liquidVolume(s);
    r.volumeChange = (r.finalVolume - r.initialVolume) / r.initialVolume;
    r.shapeError = heavisideDifference(*s.surface, *exact, cells);
    r.shapeErrorRelative = r.shapeError / r.initialVolume;
    r.particles = s.particles.count(ParticleKind::Negative) +
                  s.particles.count(ParticleKind::Positive);
    writeSurface(*s.surface, dir + "/final.vdb");
    return r;
}

} // namespace spindrift
