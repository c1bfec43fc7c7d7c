// SPDX-License-Identifier: Apache-2.0
/// @file test_stability.cpp
/// @brief Step control at large CFL and strong gravity, and the wall-friction stage: the fixes
/// the stress suite (`spindrift stress`) asked for, each against an independent number.
#include "TestUtil.h"

#include "core/Approach.h"
#include "core/Fields.h"

#include <spindrift/Cache.h>
#include <spindrift/Scene.h>
#include <spindrift/Simulation.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace spindrift;
using spindrift::test::tinyScene;

TEST(StepControl, GravitysGainDuringAStepStaysWithinTheCfl)
{
    // Above CFL 1 the step must satisfy (u + g dt) dt <= cfl dx, the distance a face moves
    // while gravity accelerates it; at CFL <= 1 it is cfl dx / (u + sqrt(g dx)) as before.
    const double dx = 0.01;
    for (double g : {9.81, 981.0})
        for (double u : {0.0, 2.0, 30.0})
            for (double cfl : {0.5, 1.0, 5.0, 10.0}) {
                const double dt = cflStepLength(u, g, dx, cfl);
                EXPECT_LE((u + g * dt) * dt, cfl * dx * (1 + 1e-12)) << g << " " << u << " " << cfl;
                if (cfl <= 1) EXPECT_NEAR(dt, cfl * dx / (u + std::sqrt(g * dx)), 1e-15);
            }
    // 100 g from rest at CFL 5: the old rule, 5 sqrt(dx / g), let the step end at CFL 25.
    const double dt = cflStepLength(0, 981, dx, 5);
    EXPECT_NEAR(981 * dt * dt / dx, 5.0, 1e-9);
}

TEST(StepControl, MaxCflRaisesSubstepsPastMaxSubstepsAndKeepsTheVolume)
{
    // CFL 50 with max_substeps 1 lost 35 % of a dam break in half a second: max_cfl (5)
    // lowers the CFL and raises the substep count instead, with the frame saying so.
    const Scene scene = parseScene(R"({ "name": "cfl50",
        "domain": { "min": [0,0,0], "max": [0.6,0.4,0.04], "voxel_size": 0.01,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 24, "frames": 12, "cfl": 50, "max_substeps": 1 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.3,0.04] } ] } })",
                                   "/");
    EXPECT_DOUBLE_EQ(scene.time.effectiveCfl(), 5.0);
    Simulation sim(scene);
    bool raised = false;
    double worstCfl = 0, worstVolume = 0;
    const double v0 = 0.2 * 0.3 * 0.04;
    for (int f = 0; f < 12; ++f) {
        const FrameStats s = sim.advanceFrame();
        raised = raised || s.substepsRaised;
        worstCfl = std::max(worstCfl, s.maxCfl);
        worstVolume = std::max(worstVolume, std::abs(s.liquidVolume / v0 - 1));
    }
    EXPECT_TRUE(raised);
    EXPECT_LE(worstCfl, 5.0 * 1.05);  // gravity's gain is inside the bound, not in maxCfl
    EXPECT_LT(worstVolume, 0.05);
}

TEST(WallFriction, PartialSlipTakesTheFractionOffTheWallRowEachSubstep)
{
    // A layer 4 cells deep sliding at 0.1 m/s along the floor without gravity: u(y) alone is
    // divergence free, so the projection leaves it; the faces beside the floor lose the fraction
    // f each substep, u0 (1 - f)^n, and the rows above keep u0.
    const double f = 0.1, u0 = 0.1;
    const Scene scene = parseScene(R"({ "name": "slide",
        "domain": { "min": [0,0,0], "max": [1,0.1,0.04], "voxel_size": 0.01 },
        "time": { "fps": 50, "frames": 5 },
        "physics": { "gravity": [0,0,0], "wall_friction": 0.1 },
        "particle_level_set": { "enabled": false },
        "liquid": { "initial": [ { "type": "box", "min": [0.2,0,0], "max": [0.8,0.04,0.04],
                                   "velocity": [0.1,0,0] } ] } })",
                                   "/");
    Simulation sim(scene);
    int substeps = 0;
    for (int i = 0; i < 5; ++i) substeps += sim.advanceFrame().substeps;
    auto u = sim.state().velocity->getConstAccessor();
    // Mid-layer in x and z (k = 1: beside no z wall), the floor row j = 0 and the row j = 2.
    const double wallRow = u.getValue(openvdb::Coord(50, 0, 1))[0];
    const double inner = u.getValue(openvdb::Coord(50, 2, 1))[0];
    EXPECT_NEAR(wallRow, u0 * std::pow(1 - f, substeps), 0.02 * u0) << substeps << " substeps";
    EXPECT_NEAR(inner, u0, 0.02 * u0);
    // No slip: the floor row holds the wall's velocity.
    Scene noSlip = scene;
    noSlip.physics.wallFriction = 1;
    Simulation sim1(noSlip);
    sim1.advanceFrame();
    EXPECT_NEAR(sim1.state().velocity->getConstAccessor().getValue(openvdb::Coord(50, 0, 1))[0],
                0.0, 1e-3 * u0);
}

/// The issue's dam break with volume control off: 0.3 x 0.4 x 0.3 m of water at 2 cm in a
/// 1.2 x 0.6 x 0.3 m tank for 1.5 s, at wall friction @a f.
class DamBreakAtWallFriction : public ::testing::TestWithParam<double> {};

TEST_P(DamBreakAtWallFriction, MakesNoWater)
{
    // A wall condition moves no volume: what the level set holds can only fall below its start
    // (the particle level set's own loss, which volume control would return). Before the fix
    // no slip gained 17 % (friction after gravity left the pressure's push on the wall faces,
    // and faces at the surface pinned the contact line: a film a cell thick up every wetted wall).
    Scene scene = parseScene(R"({ "name": "dam",
        "domain": { "min": [0,0,0], "max": [1.2,0.6,0.3], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 36 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.3,0.4,0.3] } ],
                    "volume_control": { "enabled": false } },
        "spray": { "coupling": "off" } })",
                             "/");
    scene.physics.wallFriction = GetParam();
    Simulation sim(scene);
    const double start = sim.state().volumeTarget;
    double highest = 0;
    for (int f = 0; f < scene.time.frames; ++f)
        highest = std::max(highest, sim.advanceFrame().liquidVolume / start - 1);
    EXPECT_LT(highest, 0.01) << "wall_friction " << GetParam();
}

INSTANTIATE_TEST_SUITE_P(FreePartialAndNoSlip, DamBreakAtWallFriction,
                         ::testing::Values(0.0, 0.5, 1.0));

TEST(WallFriction, FreeSlipBuildsNoStageAndFrictionIsRefusedOutsideZeroToOne)
{
    const Scene scene = parseScene(tinyScene("fr", 1), "/");
    EXPECT_EQ(scene.physics.wallFriction, 0.0);
    for (const std::string& name : Simulation(scene).stageNames()) EXPECT_NE(name, "wallFriction");
    try {
        parseScene(R"({ "physics": { "wall_friction": 1.5 } })", "/");
        FAIL() << "wall_friction 1.5 accepted";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("physics.wall_friction", 0), 0u) << e.what();
    }
}

namespace {

/// A standing sheet one voxel thick, its faces at 0.37 and 0.37 + 1 of a cell (1 cm cells).
Scene sheetScene(double maxError)
{
    Scene scene = parseScene(R"({ "name": "sheet",
        "domain": { "min": [0,0,0], "max": [0.05,0.4,0.04], "voxel_size": 0.01,
                    "boundary": { "y+": "wall" } },
        "time": { "fps": 24, "frames": 8 },
        "liquid": { "initial": [ { "type": "box", "min": [0.0237,0,0],
                                   "max": [0.0337,0.3,0.04] } ] } })",
                             "/");
    scene.liquid.volumeControl.maxError = maxError;
    return scene;
}

} // namespace

TEST(VolumeGuard, TheInitialSurfaceHoldsTheShapesExactVolume)
{
    // Aligned with the cells, a box is held whole as sampled. A sheet one cell thick at 0.37 of
    // a cell: the zero crossing of the sampled distance lies exactly on the left face (the
    // distance is linear across it) but half-way between the two centres straddling the right
    // face, so the samples hold (0.5 + 0.13) / 1 = 63 % of it; the surface is shifted to hold
    // all of it, and volume control holds that.
    Scene box = sheetScene(0.25);
    box.liquid.initial[0].min = {0, 0, 0};
    box.liquid.initial[0].max = {0.03, 0.3, 0.04};
    const double boxVolume = 0.03 * 0.3 * 0.04, sheetVolume = 0.01 * 0.3 * 0.04;
    EXPECT_DOUBLE_EQ(exactInitialVolume(box), boxVolume);
    const SimState b = makeInitialState(box);
    EXPECT_NEAR(b.initialVolumeHeld, 1.0, 2e-3);  // its top edges rounded: left as sampled
    EXPECT_DOUBLE_EQ(liquidVolume(b) / boxVolume, b.initialVolumeHeld);
    const Scene sheet = sheetScene(0.25);
    const SimState s = makeInitialState(sheet);
    EXPECT_NEAR(s.initialVolumeHeld, 0.63, 0.03);
    // The measure moves in steps of 1/64 of a cell per face: 1.6 % of a sheet one cell thick.
    EXPECT_NEAR(liquidVolume(s) / sheetVolume, 1.0, 1.0 / 64);
    EXPECT_DOUBLE_EQ(s.volumeTarget, liquidVolume(s));
    // A sphere apart from the box has an exact volume too; overlapping shapes do not.
    Scene two = box;
    ShapeSpec ball;
    ball.type = ShapeSpec::Type::Sphere;
    ball.center = {0.025, 0.35, 0.02};
    ball.radius = 0.015;
    two.liquid.initial.push_back(ball);
    EXPECT_NEAR(exactInitialVolume(two), boxVolume + 4.0 / 3.0 * M_PI * std::pow(0.015, 3), 1e-12);
    EXPECT_NEAR(liquidVolume(makeInitialState(two)) / exactInitialVolume(two), 1.0, 1e-2);
    two.liquid.initial[1].center = {0.025, 0.29, 0.02};
    EXPECT_EQ(exactInitialVolume(two), -1.0);
}

TEST(VolumeGuard, StopsOnTheFirstFrameWhoseVolumeIsOffTargetByMoreThanMaxError)
{
    // Unguarded, find the first frame whose liquid is off its target by more than 45 % (the
    // under-resolved sheet swells by a third, then loses half as it falls: frame 6); guarded at
    // 45 %, the run must stop at exactly that frame, naming it, and never earlier.
    const double maxError = 0.45;
    Simulation free(sheetScene(0));
    int firstBad = 0;
    for (int f = 1; f <= 8 && firstBad == 0; ++f) {
        const FrameStats s = free.advanceFrame();
        if (std::abs(s.liquidVolume / s.volumeTarget - 1) > maxError) firstBad = f;
    }
    ASSERT_GT(firstBad, 1) << "the sheet should drift more than 45 %, after frame 1";
    Simulation guarded(sheetScene(maxError));
    for (int f = 1; f < firstBad; ++f) EXPECT_NO_THROW(guarded.advanceFrame()) << f;
    try {
        guarded.advanceFrame();
        ADD_FAILURE() << "frame " << firstBad << " should have stopped the run";
    } catch (const SimulationError& e) {
        const std::string what = e.what();
        // Named on the one clock: the state firstBad frames in is frame firstBad + 1.
        EXPECT_EQ(what.rfind("frame " + std::to_string(cacheFrame(firstBad)) +
                                 ": the liquid's volume is", 0),
                  0u) << what;
        EXPECT_NE(what.find("liquid.volume_control.max_error 0.45"), std::string::npos) << what;
    }
}

TEST(VolumeGuard, RaisingMaxErrorResumesTheStoppedRun)
{
    // The guard changes no physics: a checkpoint written under one max_error resumes under
    // another (the stopped run's advice), while any physical key still refuses it.
    const Scene a = sheetScene(0.25), b = sheetScene(0);
    EXPECT_EQ(sceneFingerprint(a), sceneFingerprint(b));
    Scene c = a;
    c.liquid.volumeControl.timeConstant *= 2;
    EXPECT_NE(sceneFingerprint(a), sceneFingerprint(c));
}

namespace {

/// A sheet 3 cells thick (0.4 x 0.06 x 0.4 m at 2 cm) falling 0.28 m onto the floor of a
/// 0.8 x 0.6 x 0.4 m tank, volume control off: it strikes at 2.3 m/s in frame 7.
Scene fallingSheet(double approachCfl)
{
    Scene scene = parseScene(R"({ "name": "sheet",
        "domain": { "min": [0,0,0], "max": [0.8,0.6,0.4], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 8 },
        "liquid": { "initial": [ { "type": "box", "min": [0.2,0.28,0], "max": [0.6,0.34,0.4] } ],
                    "volume_control": { "enabled": false } },
        "spray": { "coupling": "off" } })",
                             "/");
    scene.time.approachCfl = approachCfl;
    return scene;
}

double volumeAfter(const Scene& scene)
{
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    FrameStats s;
    for (int f = 0; f < scene.time.frames; ++f) s = sim.advanceFrame();
    return s.liquidVolume / v0;
}

} // namespace

TEST(StepControl, ASheetStrikingTheFloorIsNotPressedIntoIt)
{
    // Without the approach limit the step (CFL 2.35) carries the sheet its whole way into the
    // floor before the pressure sees the contact: 21 % of it is left a frame after the strike.
    // Closing at most the gap a step (the default), 84 % is (the rest goes as the sheet spreads
    // thinner than a cell).
    const double limited = volumeAfter(fallingSheet(1.0));
    const double unlimited = volumeAfter(fallingSheet(0));
    EXPECT_GT(limited, 0.75);
    EXPECT_LT(unlimited, 0.5) << "the strike no longer loses without the limit: no test";
}

TEST(StepControl, AFrameRaisedByTheApproachLimitSaysSo)
{
    // One substep a frame allowed and the velocity's CFL no limit: only the approach limit
    // (a tenth of the gap a step) can raise the substeps, as the sheet nears the floor, and the
    // warning must name it, not max_cfl. The same sheet without the limit is never raised.
    Scene scene = fallingSheet(0.1);
    scene.time.maxSubsteps = 1;
    scene.time.maxCfl = 12; // the sheet falls at under 3 m/s: a CFL of 6 at one step a frame
    scene.time.cfl = 12;
    const auto raised = [](const Scene& sc) {
        Simulation sim(sc);
        std::string reason;
        for (int f = 0; f < sc.time.frames && reason.empty(); ++f) {
            const FrameStats s = sim.advanceFrame();
            if (s.substepsRaised) reason = substepsRaisedReason(s);
        }
        return reason;
    };
    const std::string reason = raised(scene);
    EXPECT_NE(reason.find("time.approach_cfl"), std::string::npos) << reason;
    EXPECT_EQ(reason.find("time.max_cfl"), std::string::npos) << reason;
    scene.time.approachCfl = 0;
    EXPECT_EQ(raised(scene), "");
}

TEST(StepControl, TheApproachStepClosesTheGivenFractionOfTheGapWithGravitysGain)
{
    // One layer of liquid cells 2 cells (the gap) above the floor, falling at w: the step is
    // the root of (w + g dt) dt = f gap dx.
    Scene scene = fallingSheet(0.5);
    SimState s = makeInitialState(scene);
    const double dx = 0.02, w = 1.5, g = 9.81, f = 0.5, gap = 2;
    s.surface = openvdb::FloatGrid::create(float(3 * dx));
    s.surface->setTransform(s.xform->copy());
    s.velocity->tree().clear();
    auto phi = s.surface->getAccessor();
    auto vel = s.velocity->getAccessor();
    for (int i = 10; i < 20; ++i)
        for (int k = 5; k < 15; ++k) {
            for (int j = 0; j < 6; ++j) phi.setValue(openvdb::Coord(i, j, k), float(dx));
            phi.setValue(openvdb::Coord(i, 2, k), float(-0.5 * dx));
            for (int j = 2; j <= 3; ++j)
                vel.setValue(openvdb::Coord(i, j, k), openvdb::Vec3f(0, float(-w), 0));
        }
    const double expected = 2 * f * gap * dx / (w + std::sqrt(w * w + 4 * g * f * gap * dx));
    EXPECT_NEAR(approachStepLength(s, scene, f, 4), expected, 1e-9);
    EXPECT_TRUE(std::isinf(approachStepLength(s, scene, 0, 4)));
}
