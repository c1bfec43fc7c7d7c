// SPDX-License-Identifier: Apache-2.0
/// Physics at awkward positions: surfaces exactly on cell centres and faces, colliders whose
/// surface passes exactly through cell centres. A value exactly at a threshold decides a branch
/// (liquid or air, solid or fluid); the result must not depend on which way it falls.
#include "TestUtil.h"

#include "PhysicsUtil.h"

#include <spindrift/Simulation.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace spindrift;
using spindrift::test::maxFaceSpeed;

namespace {

/// Run @a scene for @a frames and return the largest face speed seen after any substep.
double largestSpeedOver(const Scene& scene, int frames)
{
    Simulation sim(scene);
    double worst = 0;
    for (int f = 0; f < frames; ++f)
        sim.advanceFrame({}, [&](int) { worst = std::max(worst, maxFaceSpeed(sim.state())); });
    return worst;
}

/// A still tank 8 x 25 x 4 cells of 1 cm: walls, open top, water @a depth metres deep.
std::string stillTank(double depth, bool pls, bool volumeControl, const std::string& extra = "")
{
    char text[1024];
    std::snprintf(text, sizeof text, R"({ "name": "still",
        "domain": { "min": [0,0,0], "max": [0.08,0.25,0.04], "voxel_size": 0.01 },
        "time": { "fps": 24, "frames": 48 },
        "particle_level_set": { "enabled": %s },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.08,%.17g,0.04] } ],
                    "volume_control": { "enabled": %s } } %s })",
                  pls ? "true" : "false", depth, volumeControl ? "true" : "false", extra.c_str());
    return text;
}

constexpr double kStill = 1e-4;  // m/s: the issue's bound; a level 0.2 mm off measured 1e-5

} // namespace

/// Level k/16 of the way from the face at y = 0.20 m to the next (0.21 m); k = 0 is exactly on
/// a row of faces, k = 8 exactly on a row of cell centres (phi = 0 there to round-off).
class StillWaterLevel : public ::testing::TestWithParam<int> {};

TEST_P(StillWaterLevel, StaysStillForTwoSecondsWithTheParticleLevelSet)
{
    const double depth = 0.2 + GetParam() * 0.01 / 16;
    const Scene scene = parseScene(stillTank(depth, true, true), "/");
    EXPECT_LT(largestSpeedOver(scene, 48), kStill) << "depth " << depth;
}

INSTANTIATE_TEST_SUITE_P(SixteenLevelsAcrossACell, StillWaterLevel, ::testing::Range(0, 16));

TEST(StillWater, OnCellCentresStaysStillWithThePlainLevelSetAndNoVolumeControl)
{
    // Before the fix this reached 0.08 m/s within 0.5 s: the surface row's cells, phi = 0 up to
    // round-off, flipped between liquid and air and the clamped ghost-fluid theta drove a flow.
    const Scene scene = parseScene(stillTank(0.205, false, false), "/");
    EXPECT_LT(largestSpeedOver(scene, 48), kStill);
}

TEST(StillWater, OnAColliderFloorWhoseTopPassesThroughCellCentresOrFaces)
{
    // The collider's distance is exactly zero at a row of cell centres (top at 0.055 m) or at a
    // row of faces (0.05 m); the water above it is still either way.
    for (const double top : {0.055, 0.05}) {
        char floor[256];
        std::snprintf(floor, sizeof floor,
                      R"(, "colliders": [ { "type": "box", "min": [-1,-1,-1], "max": [1,%.17g,1] } ])",
                      top);
        const Scene scene = parseScene(stillTank(0.2, true, true, floor), "/");
        EXPECT_LT(largestSpeedOver(scene, 24), kStill) << "collider top " << top;
    }
}
