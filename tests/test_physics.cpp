// SPDX-License-Identifier: Apache-2.0
/// Validation of the grid solver against analytic solutions and published experiments.
#include "PhysicsUtil.h"
#include "TestUtil.h"

#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/io/File.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace spindrift;
using namespace spindrift::test;

namespace {

constexpr double kG = 9.81;

/// Largest |u| over the faces of liquid cells (air-band values are extrapolated copies).
double maxLiquidVelocity(const SimState& s)
{
    auto phi = s.surface->getConstAccessor();
    double m = 0;
    for (auto it = s.velocity->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        if (!s.inDomain(c) || phi.getValue(c) >= 0) continue;
        for (int a = 0; a < 3; ++a) m = std::max(m, double(std::abs((*it)[a])));
    }
    return m;
}

} // namespace

TEST(Hydrostatic, StillWaterStaysStillAndFloorPressureIsRhoGH)
{
    // 16 x 16 x 4 cells of 2.5 cm, water 0.2 m deep, for 2 s.
    const Scene scene = parseScene(R"({ "name": "tank",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025 },
        "time": { "fps": 24, "frames": 48 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.2,0.1] } ] } })",
                                   "/");
    Simulation sim(scene);
    for (int f = 0; f < 48; ++f) sim.advanceFrame();
    EXPECT_LT(maxLiquidVelocity(sim.state()), 1e-3);

    // Bottom cell centres sit dx/2 above the floor: add rho g dx/2 to reach the floor.
    const double h = 0.2, dx = 0.025, exact = 1000 * kG * h;
    auto p = sim.state().pressure->getConstAccessor();
    for (int i = 0; i < 16; i += 5) {
        const double floor = p.getValue(openvdb::Coord(i, 0, 1)) + 1000 * kG * dx / 2;
        EXPECT_NEAR(floor, exact, 0.02 * exact) << "column " << i;
    }
}

TEST(Hydrostatic, SeparateBodiesEachGetTheirOwnDepth)
{
    // Two pools of 0.1 m and 0.25 m depth split by a wall collider: two bodies in one solve, both
    // surfaces on cell faces and both touching the collider. At CFL 1 and 2 (a 3- and a 4-cell
    // extrapolation band) every frame stays still: the volume measure the controller reads was
    // a staircase and made such pools swing at 1.3 and 4.7 mm/s; now 0.6 mm/s in frame 1 (the
    // first projection), 0.15 after.
    for (const char* cfl : {"1", "2"}) {
        const Scene scene = parseScene(std::string(R"({ "name": "pools",
            "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025 },
            "time": { "fps": 24, "frames": 24, "cfl": )") + cfl + R"( },
            "colliders": [ { "type": "box", "min": [0.175,-1,-1], "max": [0.225,1,1] } ],
            "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.175,0.1,0.1] },
                                     { "type": "box", "min": [0.225,0,0], "max": [0.4,0.25,0.1] } ] } })",
                                       "/");
        Simulation sim(scene);
        double worst = 0;
        for (int f = 0; f < 24; ++f) {
            sim.advanceFrame();
            worst = std::max(worst, maxLiquidVelocity(sim.state()));
        }
        EXPECT_LT(worst, 1e-3) << "cfl " << cfl;
        auto p = sim.state().pressure->getConstAccessor();
        const double half = 1000 * kG * 0.0125;  // from the bottom cell centre to the floor
        EXPECT_NEAR(p.getValue(openvdb::Coord(2, 0, 1)) + half, 1000 * kG * 0.1, 0.02 * 981);
        EXPECT_NEAR(p.getValue(openvdb::Coord(13, 0, 1)) + half, 1000 * kG * 0.25, 0.02 * 2452.5);
    }
}

TEST(Hydrostatic, ClosedFullTankIsSolvedDespiteSingularSystem)
{
    // No free surface and walls everywhere: the pressure is defined up to a constant only.
    const Scene scene = parseScene(R"({ "name": "full",
        "domain": { "min": [0,0,0], "max": [0.2,0.2,0.2], "voxel_size": 0.025,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 24, "frames": 12 },
        "liquid": { "initial": [ { "type": "box", "min": [-1,-1,-1], "max": [1,1,1] } ] } })",
                                   "/");
    Simulation sim(scene);
    FrameStats stats;
    for (int f = 0; f < 12; ++f) stats = sim.advanceFrame();
    EXPECT_EQ(stats.pressureFailures, 0);
    EXPECT_LT(maxLiquidVelocity(sim.state()), 1e-3);
    // The pressure difference top to bottom is still rho g (H - dx).
    auto p = sim.state().pressure->getConstAccessor();
    const double dp = p.getValue(openvdb::Coord(3, 0, 3)) - p.getValue(openvdb::Coord(3, 7, 3));
    EXPECT_NEAR(dp, 1000 * kG * 0.175, 0.02 * 1000 * kG * 0.175);
}

TEST(DamBreak, SurgeFrontFollowsMartinMoyce)
{
    // Column a = 0.1 m wide, 2a tall (n^2 = 2), at a/10 = 1 cm in a 4-cell slab, against
    // Martin & Moyce (1952) a = 2.25 in (PySPH digitisation): Z = z/a vs T = t sqrt(2g/a).
    const double a = 0.1;
    const Scene scene = parseScene(R"({ "name": "mm",
        "domain": { "min": [0,0,0], "max": [0.6,0.25,0.04], "voxel_size": 0.01 },
        "time": { "fps": 240, "frames": 60 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.1,0.2,0.04] } ] } })",
                                   "/");
    const auto mm = readCsv("martin_moyce_surge_n2_2_a2.25in_pysph.csv");
    Simulation sim(scene);
    double worst = 0;
    int compared = 0;
    for (int f = 0; f < 60; ++f) {
        sim.advanceFrame();
        const double T = sim.state().time * std::sqrt(2 * kG / a);
        if (T < 1 || T > 3) continue;
        const double Z = frontPosition(sim.state()) / a;
        const double Zexp = interpolate(mm, 0, 1, T);
        worst = std::max(worst, std::abs(Z - Zexp) / Zexp);
        ++compared;
    }
    EXPECT_GT(compared, 10);
    RecordProperty("worst_relative_error", std::to_string(worst));
    std::printf("dam break: worst |Z - Z_MM| / Z_MM over T in [1,3] = %.3f at dx = a/10\n", worst);
    EXPECT_LT(worst, 0.10);
}

TEST(StandingWave, PeriodMatchesLinearDispersion)
{
    // Mode 1 in a closed tank L = 1 m, h = 0.5 m: omega^2 = g k tanh(k h), k = pi / L.
    const double L = 1.0, h = 0.5, amp = 0.01, k = M_PI / L;
    const double period = 2 * M_PI / std::sqrt(kG * k * std::tanh(k * h));
    const auto modes = readCsv("standing_wave_linear_modes.csv");
    ASSERT_NEAR(modes[0][5], period, 1e-4);  // the tabulated period agrees with the formula
    const Scene scene = parseScene(R"({ "name": "slosh",
        "domain": { "min": [0,0,0], "max": [1,0.8,0.1], "voxel_size": 0.025,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 100, "frames": 300 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [1,0.5,0.1] } ] } })",
                                   "/");
    SimState state = makeInitialState(scene);
    setSurfaceFromHeight(state, [&](double x) { return h + amp * std::cos(k * x); });
    Simulation sim(scene, std::move(state));
    // Zero up-crossings of eta(0, t) - h give the period.
    std::vector<double> crossings;
    double prev = amp;
    for (int f = 0; f < 300 && crossings.size() < 4; ++f) {
        sim.advanceFrame();
        const double eta = surfaceHeight(sim.state(), 1, 1) - h;  // 1.5 dx from the wall
        if ((prev < 0) != (eta < 0) && f > 0) {
            const double t0 = sim.state().time - 0.01;
            crossings.push_back(t0 + 0.01 * prev / (prev - eta));
        }
        prev = eta;
    }
    ASSERT_GE(crossings.size(), 3u);
    const double measured = crossings[2] - crossings[0];
    std::printf("standing wave: period %.4f s, linear theory %.4f s\n", measured, period);
    EXPECT_NEAR(measured, period, 0.03 * period);
}

namespace {

/// A slab 0.1 m thick whose top face slopes down towards +x at @a degrees, as a mesh turned into
/// a level set at 7 mm (not the simulation's voxel size), written as grid "slope".
std::string writeSlopeAsset(const TempDir& dir, double degrees)
{
    const double c = std::cos(degrees * M_PI / 180), s = std::sin(degrees * M_PI / 180);
    // Top face passes through (0.5, 0.25); local frame: u along the slope, n its normal.
    const openvdb::Vec3d origin(0.5, 0.25, 0), u(c, -s, 0), n(s, c, 0), w(0, 0, 1);
    std::vector<openvdb::Vec3s> pts;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i)
                pts.emplace_back(origin + u * (i ? 0.8 : -0.8) + n * (j ? 0.0 : -0.1) +
                                 w * (k ? 0.3 : -0.2));
    // Quads of the box, outward winding.
    const std::vector<openvdb::Vec4I> quads{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                            {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    auto xform = openvdb::math::Transform::createLinearTransform(0.007);
    auto ls = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, pts, {}, quads, 3.0f);
    ls->setName("slope");
    const std::string path = (dir.path / "slope.vdb").string();
    openvdb::io::File(path).write({ls});
    return path;
}

/// Liquid cells (phi < 0 outside the collider) on the far side of the slab of writeSlopeAsset.
int cellsBelowSlab(const SimState& s, double degrees)
{
    const double sn = std::sin(degrees * M_PI / 180), cs = std::cos(degrees * M_PI / 180);
    auto phi = s.surface->getConstAccessor();
    auto solid = s.collider->getConstAccessor();
    int n = 0;
    for (int i = 0; i < s.cells.x(); ++i)
        for (int j = 0; j < s.cells.y(); ++j)
            for (int k = 0; k < s.cells.z(); ++k) {
                const openvdb::Coord c(i, j, k);
                if (phi.getValue(c) >= 0 || solid.getValue(c) < 0) continue;
                const openvdb::Vec3d x = s.xform->indexToWorld(c) - openvdb::Vec3d(0.5, 0.25, 0);
                if (x.x() * sn + x.y() * cs < -0.1) ++n;  // below the slab's underside
            }
    return n;
}

openvdb::Vec3d liquidCentroid(const SimState& s)
{
    auto phi = s.surface->getConstAccessor();
    auto solid = s.collider->getConstAccessor();
    openvdb::Vec3d sum(0);
    double n = 0;
    for (int i = 0; i < s.cells.x(); ++i)
        for (int j = 0; j < s.cells.y(); ++j)
            for (int k = 0; k < s.cells.z(); ++k)
                if (phi.getValue(openvdb::Coord(i, j, k)) < 0 &&
                    solid.getValue(openvdb::Coord(i, j, k)) >= 0) {
                    sum += s.xform->indexToWorld(openvdb::Coord(i, j, k));
                    n += 1;
                }
    return n > 0 ? sum / n : sum;
}

} // namespace

TEST(Collider, DropSlidesOffVdbSlopeWithoutEnteringIt)
{
    TempDir dir("slope");
    writeSlopeAsset(dir, 30);
    // Drop 6 cm in radius (6 cells), its centre 8 cm above the slope surface at x = 0.3.
    const double s30 = 0.5, c30 = std::sqrt(3.0) / 2;
    const openvdb::Vec3d surfacePoint(0.3, 0.25 + 0.2 * std::tan(M_PI / 6), 0.04);
    const openvdb::Vec3d centre = surfacePoint + openvdb::Vec3d(s30, c30, 0) * 0.08;
    char liquid[256];
    std::snprintf(liquid, sizeof(liquid),
                  R"({"type": "sphere", "center": [%.4f, %.4f, %.4f], "radius": 0.06})",
                  centre.x(), centre.y(), centre.z());
    const Scene scene = loadScene(dir.write("slope.json", std::string(R"({ "name": "slope",
        "domain": { "min": [0,0,0], "max": [1,0.6,0.08], "voxel_size": 0.01 },
        "time": { "fps": 48, "frames": 24 },
        "colliders": [ { "type": "vdb", "file": "slope.vdb", "grid": "slope" } ],
        "liquid": { "initial": [ )") + liquid + "] } }"));
    Simulation sim(scene);
    ASSERT_TRUE(sim.state().collider);
    const openvdb::Vec3d start = liquidCentroid(sim.state());
    const double volume = liquidVolume(sim.state());
    for (int f = 0; f < 24; ++f) {
        sim.advanceFrame();
        ASSERT_EQ(cellsBelowSlab(sim.state(), 30), 0) << "liquid went through, frame " << f + 1;
    }
    const openvdb::Vec3d end = liquidCentroid(sim.state());
    std::printf("slope: centroid moved (%.3f, %.3f) m in 0.5 s, volume %.4g -> %.4g m^3\n",
                end.x() - start.x(), end.y() - start.y(), volume, liquidVolume(sim.state()));
    // The drop spreads into a film one or two cells thick, which a 1 cm grid cannot hold: about
    // a quarter of its volume is lost (measured 27 %) -- approximate, bounded at 35 %.
    EXPECT_GT(liquidVolume(sim.state()), 0.65 * volume);
    // It slides downhill: frictionless sliding for ~0.4 s at g sin 30 moves it ~0.3 m along the
    // slope; require a third of that along x and a descent.
    EXPECT_GT(end.x() - start.x(), 0.1);
    EXPECT_LT(end.y() - start.y(), -0.05);
}

TEST(Collider, SheetThinnerThanACellHoldsLiquidBack)
{
    // A 6 mm sheet (0.3 cells) across the whole tank at x = 0.305, water behind it.
    const Scene scene = parseScene(R"({ "name": "sheet",
        "domain": { "min": [0,0,0], "max": [0.8,0.4,0.08], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 24 },
        "colliders": [ { "type": "box", "min": [0.302,-0.1,-0.1], "max": [0.308,0.5,0.2] } ],
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.3,0.3,0.08] } ] } })",
                                   "/");
    Simulation sim(scene);
    const double before = liquidVolume(sim.state());
    for (int f = 0; f < 24; ++f) {
        sim.advanceFrame();
        auto phi = sim.state().surface->getConstAccessor();
        for (int i = 16; i < 40; ++i)  // cell 16 starts at x = 0.32, beyond the sheet
            for (int j = 0; j < 20; ++j)
                for (int k = 0; k < 4; ++k)
                    ASSERT_GE(phi.getValue(openvdb::Coord(i, j, k)), 0.0f)
                        << "liquid leaked to cell " << i << "," << j << "," << k << " at frame "
                        << f + 1;
    }
    // Held back, the water stays put: volume within 2 %.
    EXPECT_NEAR(liquidVolume(sim.state()), before, 0.02 * before);
}

namespace {

/// Kinetic energy per unit density (sum of face u^2 dx^3 / 2) over the domain's faces.
double kineticEnergy(const SimState& s)
{
    const double dx = s.voxelSize();
    double e = 0;
    for (auto it = s.velocity->cbeginValueOn(); it; ++it)
        if (s.inDomain(it.getCoord())) e += 0.5 * (*it).lengthSqr() * dx * dx * dx;
    return e;
}

/// A closed, full, weightless tank spun up as a rigid vortex about z, run for @a frames.
double vortexEnergyAfter(double strength, int frames, std::vector<std::string>* stages = nullptr)
{
    char text[600];
    std::snprintf(text, sizeof(text), R"({ "name": "vortex",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.0125,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 24, "frames": %d },
        "physics": { "gravity": [0,0,0], "vorticity": %g },
        "liquid": { "initial": [ { "type": "box", "min": [-1,-1,-1], "max": [1,1,1] } ] } })",
                  std::max(frames, 1), strength);
    const Scene scene = parseScene(text, "/");
    SimState state = makeInitialState(scene);
    for (auto it = state.velocity->beginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        const double dx = 0.0125;
        // u = (-(y - 0.2), x - 0.2, 0) * 2 rad/s, sampled at each face centre.
        const double x = (c.x() + 0.5) * dx, y = (c.y() + 0.5) * dx;
        it.setValue(openvdb::Vec3f(float(-2 * (y - 0.2)), float(2 * (x - 0.2)), 0.0f));
    }
    Simulation sim(scene, std::move(state));
    if (stages) *stages = sim.stageNames();
    for (int f = 0; f < frames; ++f) sim.advanceFrame();
    return kineticEnergy(sim.state());
}

} // namespace

TEST(Vorticity, ConfinementKeepsMoreSwirlingEnergy)
{
    std::vector<std::string> plain, confined;
    const double e0 = vortexEnergyAfter(0.0, 0);
    const double without = vortexEnergyAfter(0.0, 12, &plain);
    const double with = vortexEnergyAfter(2.0, 12, &confined);
    std::printf("vortex kinetic energy: initial %.4g, after 0.5 s %.4g (eps 0) vs %.4g (eps 2)\n",
                e0, without, with);
    // Numerical dissipation takes energy; confinement gives some of it back, and never more
    // than a bounded amount (the run stays stable).
    EXPECT_LT(without, e0);
    EXPECT_GT(with, without);
    EXPECT_LT(with, 2 * e0);
    // Zero strength and zero gravity build no force stage at all.
    EXPECT_EQ(std::count(plain.begin(), plain.end(), "applyForces"), 0);
    EXPECT_EQ(std::count(confined.begin(), confined.end(), "applyForces"), 1);
}

TEST(InitialState, LiquidKeepsItsExactVolumeWhateverTheDomainsSize)
{
    // The domain clip once emptied liquid lying farther than the band from every unclipped face
    // of a tall domain. The volumes here are exact: a 0.4 m cube in a corner (walls extend it),
    // a sphere afloat in the middle, and a box larger than the domain (the domain's volume).
    for (const char* height : {"0.8", "0.9", "1.2", "3.2"}) {
        const Scene scene = parseScene(std::string(R"({ "name": "corner",
            "domain": { "min": [0,0,0], "max": [1.6,)") + height + R"(,0.8], "voxel_size": 0.025 },
            "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.4] } ] } })",
                                       "/");
        EXPECT_NEAR(liquidVolume(makeInitialState(scene)), 0.064, 0.01 * 0.064) << height;
    }
    const Scene sphere = parseScene(R"({ "name": "drop",
        "domain": { "min": [-2,-2,-2], "max": [2,2,2], "voxel_size": 0.025 },
        "liquid": { "initial": [ { "type": "sphere", "center": [0,0,0], "radius": 0.2 } ] } })",
                                    "/");
    const double ball = 4.0 / 3.0 * M_PI * 0.008;
    EXPECT_NEAR(liquidVolume(makeInitialState(sphere)), ball, 0.01 * ball);
    const Scene full = parseScene(R"({ "name": "full",
        "domain": { "min": [0,0,0], "max": [0.5,0.5,0.5], "voxel_size": 0.025 },
        "liquid": { "initial": [ { "type": "box", "min": [-1,-1,-1], "max": [1,1,1] } ] } })",
                                  "/");
    EXPECT_NEAR(liquidVolume(makeInitialState(full)), 0.125, 0.01 * 0.125);
}
