// SPDX-License-Identifier: Apache-2.0
/// Volume control (Kim et al. 2007): the controller's closed-loop response, outflow through open
/// sides, and its scene keys.
#include "core/Fields.h"
#include "TestUtil.h"

#include <spindrift/Simulation.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace spindrift;

namespace {

/// A still tank, 16 x 16 x 4 cells of 2.5 cm with water 0.2 m deep, plain level set (the
/// particle level set is not what is under test), sampled at @a fps.
Scene stillTank(double fps, int frames)
{
    Scene s = parseScene(R"({ "name": "tank",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025 },
        "particle_level_set": { "enabled": false },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.2,0.1] } ] } })",
                         "/");
    s.time.fps = fps;
    s.time.frames = frames;
    return s;
}

} // namespace

namespace {
/// One column of cells j = 0..11 under the plane phi = (n . x - h) dx, its neighbours set too
/// for the interpolation: the liquid it holds, in cells, by cellLiquidFraction.
double columnUnderPlane(const openvdb::Vec3d& n, double h)
{
    const double dx = 0.1;
    openvdb::FloatGrid::Ptr phi = openvdb::FloatGrid::create(float(3 * dx));
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j < 13; ++j)
            for (int l = -1; l <= 1; ++l)
                phi->tree().setValue(openvdb::Coord(i, j, l),
                                     float((n.dot(openvdb::Vec3d(i, j, l)) - h) * dx));
    auto acc = phi->getConstAccessor();
    double cells = 0;
    for (int j = 0; j < 12; ++j) cells += cellLiquidFraction(acc, openvdb::Coord(0, j, 0), dx);
    return cells;
}
} // namespace

TEST(VolumeMeasure, FlatSurfaceIsMeasuredExactlyAtAnyHeight)
{
    // phi = (y - h) dx: the column holds h + 1/2 cells (cell j spans j +- 1/2). Each sub-sample
    // ramps from liquid to air over 8/64 of a cell and the 64 offsets are evenly spaced 1/64
    // apart, so the sum is exactly linear in h (float phi: 1e-5), surfaces on centres and faces
    // included.
    for (int k = 0; k <= 256; ++k) {
        const double h = 5.0 + k / 256.0;
        EXPECT_NEAR(columnUnderPlane(openvdb::Vec3d(0, 1, 0), h), h + 0.5, 1e-5) << "h = " << h;
    }
}

TEST(VolumeMeasure, RisingTiltedSurfaceChangesTheMeasureWithoutJumps)
{
    // The controller reads this measure every substep: a step in it (a sample flipping in every
    // cell along a flat surface) is a kick the controller chases into a limit cycle. Under a
    // tilted plane the column's exact volume grows at dV/dh = 1/n_y; rising by 1/1024 of a cell,
    // the measure may grow unevenly (the lattice is not aligned with the plane), but never by
    // more than 2x the exact increment (measured 1.6x; a flipped sample alone is 15x) nor shrink.
    // Over a whole cell of rise the lattice's quadrature error (measured within +-0.024 of a
    // cell for this plane) may change by at most 1/20 of a cell.
    const openvdb::Vec3d n = openvdb::Vec3d(0.3, 1.0, 0.2).unit();
    const double dh = 1.0 / 1024, exact = dh / n.y();
    double previous = columnUnderPlane(n, 5.0), worst = 0;
    for (int k = 1; k <= 1024; ++k) {
        const double v = columnUnderPlane(n, 5.0 + k * dh);
        EXPECT_GE(v - previous, -1e-6) << "k = " << k;
        worst = std::max(worst, (v - previous) / exact);
        previous = v;
    }
    EXPECT_LT(worst, 2.0);
    EXPECT_NEAR(previous - columnUnderPlane(n, 5.0), 1.0 / n.y(), 0.05) << "over one cell";
}

TEST(VolumeControl, DeficitDecaysAlongTheControllersAnalyticResponse)
{
    // The projection gives every liquid cell the divergence c, so dV/dt = c V and the relative
    // error x obeys x'' + x'/tau + x/(16 tau^2) = 0 with x(0) = x0, x'(0) = -x0/tau:
    // x/x0 = A e^{s1 t} + B e^{s2 t}, s = (-1 +- sqrt(3/4)) / (2 tau).
    Scene scene = stillTank(200, 100);
    const double tau = scene.liquid.volumeControl.timeConstant;
    ASSERT_TRUE(scene.liquid.volumeControl.enabled);
    Simulation sim(scene);
    const double volume = liquidVolume(sim.state());
    sim.state().volumeTarget = 1.03 * volume;  // as if the tracking had lost 3 %
    const double x0 = volume / sim.state().volumeTarget - 1;
    const double s1 = (-1 + std::sqrt(0.75)) / (2 * tau), s2 = (-1 - std::sqrt(0.75)) / (2 * tau);
    const double a = (-1 / tau - s2) / (s1 - s2), b = 1 - a;
    double worst = 0;
    for (int f = 1; f <= 100; ++f) {
        const FrameStats st = sim.advanceFrame();
        const double x = st.liquidVolume / st.volumeTarget - 1;
        const double expected = x0 * (a * std::exp(s1 * st.time) + b * std::exp(s2 * st.time));
        worst = std::max(worst, std::abs(x - expected));
        if (f == 10) EXPECT_NEAR(x / x0, 0.351, 0.1) << "after one time constant";
    }
    // Approximate: frame sampling, the level set's own volume noise and V_cells != V.
    EXPECT_LT(worst, 0.1 * std::abs(x0));
    const double x = liquidVolume(sim.state()) / sim.state().volumeTarget - 1;
    EXPECT_LT(std::abs(x), 0.003) << "10 time constants later the deficit is returned";
}

TEST(VolumeControl, LiquidDrainingThroughAnOpenSideIsNotReplaced)
{
    // A layer on an open floor falls out of the domain; the target follows the outflow, so the
    // controller never refills the tank.
    Scene scene = parseScene(R"({ "name": "drain",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025,
                    "boundary": { "y-": "open", "y+": "open" } },
        "time": { "fps": 24, "frames": 12 },
        "particle_level_set": { "enabled": false },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.1,0.1] } ] } })",
                             "/");
    Simulation sim(scene);
    const double initial = liquidVolume(sim.state());
    double worstGap = 0;
    FrameStats st;
    for (int f = 0; f < 12; ++f) {
        st = sim.advanceFrame();
        worstGap = std::max(worstGap, std::abs(st.liquidVolume - st.volumeTarget) / initial);
    }
    EXPECT_LT(st.liquidVolume, 0.05 * initial) << "the water has fallen out";
    EXPECT_LT(st.volumeTarget, 0.1 * initial) << "and the target went with it";
    EXPECT_LT(worstGap, 0.05);
}

TEST(VolumeControl, LiquidFallingAwayFromAnOpenTopAddsNothing)
{
    // A column up to the open top collapses: its top row moves down through the open side, which
    // brings no liquid in, so the target stays at the initial volume (nothing flowed out).
    Scene scene = parseScene(R"({ "name": "collapse",
        "domain": { "min": [0,0,0], "max": [0.4,0.3,0.1], "voxel_size": 0.025 },
        "time": { "fps": 24, "frames": 8 },
        "particle_level_set": { "enabled": false },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.15,0.3,0.1] } ] } })",
                             "/");
    Simulation sim(scene);
    const double initial = sim.state().volumeTarget;
    double highest = initial;
    for (int f = 0; f < 8; ++f) highest = std::max(highest, sim.advanceFrame().volumeTarget);
    EXPECT_LE(highest, initial * (1 + 1e-9));
}

TEST(VolumeControl, ClosedTankIsLeftAlone)
{
    // A full closed tank cannot change volume: the compatibility fix removes the divergence.
    Scene scene = parseScene(R"({ "name": "full",
        "domain": { "min": [0,0,0], "max": [0.2,0.2,0.1], "voxel_size": 0.025,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 24, "frames": 6 },
        "particle_level_set": { "enabled": false },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.2,0.1] } ] } })",
                             "/");
    Simulation sim(scene);
    sim.state().volumeTarget *= 1.05;
    double worst = 0;
    for (int f = 0; f < 6; ++f) {
        sim.advanceFrame();
        const SimState& s = sim.state();
        for (auto it = s.velocity->cbeginValueOn(); it; ++it)
            if (s.inDomain(it.getCoord()))
                for (int a = 0; a < 3; ++a) worst = std::max(worst, double(std::abs((*it)[a])));
    }
    EXPECT_LT(worst, 1e-3) << "no flow is driven in a tank with nowhere to go";
}

TEST(SceneParse, VolumeControlKeysAreRead)
{
    const Scene d = parseScene("{}", "/");
    EXPECT_TRUE(d.liquid.volumeControl.enabled);
    EXPECT_DOUBLE_EQ(d.liquid.volumeControl.timeConstant, 0.05);
    EXPECT_DOUBLE_EQ(d.liquid.volumeControl.maxError, 0.5);
    const Scene s = parseScene(
        R"({"liquid": {"volume_control": {"enabled": false, "time_constant": 0.2,
                                          "max_error": 0}}})", "/");
    EXPECT_DOUBLE_EQ(s.liquid.volumeControl.maxError, 0.0);
    EXPECT_FALSE(s.liquid.volumeControl.enabled);
    EXPECT_DOUBLE_EQ(s.liquid.volumeControl.timeConstant, 0.2);
    EXPECT_NE(sceneToJson(s).find("\"time_constant\": 0.2"), std::string::npos);
}

TEST(SceneErrors, VolumeControlValuesAreChecked)
{
    auto errorOf = [](const std::string& text) {
        try {
            parseScene(text, "/");
        } catch (const SceneError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(errorOf(R"({"liquid": {"volume_control": {"time_constant": 0}}})"),
              "liquid.volume_control.time_constant: must be > 0, got 0");
    EXPECT_EQ(errorOf(R"({"liquid": {"volume_control": {"max_error": -0.1}}})"),
              "liquid.volume_control.max_error: must be >= 0, got -0.1");
    EXPECT_EQ(errorOf(R"({"liquid": {"volume_control": {"enabled": "yes"}}})"),
              R"(liquid.volume_control.enabled: expected true or false, got "yes")");
    EXPECT_EQ(errorOf(R"({"liquid": {"volume_control": {"gain": 1}}})"),
              R"(liquid.volume_control: unknown key "gain")");
}
