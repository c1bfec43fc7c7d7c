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

/// Distance of the surge front from the back wall: the largest x of liquid in the floor cells.
double frontPosition(const SimState& s)
{
    auto phi = s.surface->getConstAccessor();
    const double dx = s.voxelSize();
    double front = 0;
    for (int k = 0; k < s.cells.z(); ++k)
        for (int i = 0; i < s.cells.x() - 1; ++i) {
            const float a = phi.getValue(openvdb::Coord(i, 0, k));
            const float b = phi.getValue(openvdb::Coord(i + 1, 0, k));
            if (a < 0 && b >= 0) front = std::max(front, (i + 0.5 + a / (a - b)) * dx);
        }
    return front;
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
        const double eta = surfaceHeight(sim.state(), 0, 1) - h;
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
