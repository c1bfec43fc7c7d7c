// SPDX-License-Identifier: Apache-2.0
/// Still water beside colliders stays still: a box and a sphere piercing the surface of a still
/// tank, with its level on a row of cell centres, on a row of faces or at an odd fraction, volume
/// control on (the default) and off, for 10 s. Nothing moves in these scenes, so any velocity is
/// the solver's own: before the extension into colliders continued the liquid's plane and the
/// extrapolation went upwind along phi, the sphere's tank reached 0.04-0.2 m/s and a tank pierced
/// by a box and a sphere grew by 3-10x a second; now both stay at round-off or a few um/s.
#include "PhysicsUtil.h"

#include <spindrift/Simulation.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

using namespace spindrift;
using spindrift::test::maxFaceSpeed;

namespace {

constexpr double kStill = 1e-4;   // m/s over 10 s
constexpr double kDx = 0.02;      // the tank's cells
constexpr int kFrames = 240;      // 10 s at 24 fps

struct Case {
    const char* collider; // box or sphere
    double level;         // the water's height (m)
    bool volumeControl;
};

std::string caseName(const Case& c);
void PrintTo(const Case& c, std::ostream* os) { *os << caseName(c); }

std::string caseName(const Case& c)
{
    char text[128];
    std::snprintf(text, sizeof text, "%s_level%04d_%s", c.collider, int(std::lround(c.level * 1e4)),
                  c.volumeControl ? "volumeControl" : "noVolumeControl");
    return text;
}

/// A 0.36 x 0.4 x 0.16 m tank, walls and an open top, water to @a level, one collider piercing
/// the surface; its faces lie at odd fractions of a cell.
std::string tankScene(const Case& c)
{
    const std::string collider =
        std::string(c.collider) == "box"
            ? R"({ "type": "box", "min": [0.133, 0, 0.041], "max": [0.207, 0.33, 0.119] })"
            : R"({ "type": "sphere", "center": [0.19, 0.213, 0.08], "radius": 0.047 })";
    char text[2048];
    std::snprintf(text, sizeof text, R"({ "name": "still",
        "domain": { "min": [0,0,0], "max": [0.36,0.4,0.16], "voxel_size": %g,
                    "boundary": { "y+": "open" } },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.36,%.17g,0.16] } ],
                    "volume_control": { "enabled": %s } },
        "spray": { "coupling": "off" },
        "colliders": [ %s ] })",
                  kDx, kFrames, c.level, c.volumeControl ? "true" : "false", collider.c_str());
    return text;
}

class StillWaterBesideACollider : public ::testing::TestWithParam<Case> {};

} // namespace

TEST_P(StillWaterBesideACollider, StaysBelowATenthOfAMillimetreASecondForTenSeconds)
{
    const Case c = GetParam();
    Simulation sim(parseScene(tankScene(c), "/"));
    ASSERT_TRUE(sim.state().collider);
    double worst = 0, at = 0;
    for (int f = 0; f < kFrames; ++f)
        sim.advanceFrame({}, [&](int) {
            const double u = maxFaceSpeed(sim.state());
            if (u > worst) {
                worst = u;
                at = sim.state().time;
            }
        });
    std::printf("%s: max |u| %.2e m/s (at %.2f s)\n", caseName(c).c_str(), worst, at);
    EXPECT_LT(worst, kStill) << caseName(c) << " at " << at << " s";
}

// Levels: 0.21 m is a row of cell centres (phi = 0 there), 0.20 m a row of faces, 0.2037 m an
// odd fraction (0.185 of a cell above the faces).
INSTANTIATE_TEST_SUITE_P(
    PiercedAtAwkwardLevels, StillWaterBesideACollider,
    ::testing::Values(Case{"box", 0.21, true}, Case{"box", 0.21, false},
                      Case{"sphere", 0.21, true}, Case{"sphere", 0.20, true},
                      Case{"sphere", 0.2037, true}, Case{"sphere", 0.21, false}),
    [](const ::testing::TestParamInfo<Case>& info) { return caseName(info.param); });

TEST(StillWater, ATankPiercedByABoxAndASphereStaysStillForTenSeconds)
{
    // 0.6 x 0.5 x 0.2 m at 2 cm, water to a row of cell centres, defaults (particle level set,
    // volume control): before the fixes 1.1e-6 m/s after a frame, 7.3e-3 after 4 s.
    const Scene scene = parseScene(R"({ "name": "pierced",
        "domain": { "min": [0,0,0], "max": [0.6,0.5,0.2], "voxel_size": 0.02,
                    "boundary": { "y+": "open" } },
        "time": { "fps": 24, "frames": 240 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.6,0.25,0.2] } ] },
        "colliders": [ { "type": "box", "min": [0.253,0,0.061], "max": [0.347,0.42,0.139] },
                       { "type": "sphere", "center": [0.47,0.25,0.1], "radius": 0.047 } ],
        "spray": { "coupling": "off" } })",
                                   "/");
    Simulation sim(scene);
    double worst = 0;
    for (int f = 0; f < kFrames; ++f)
        sim.advanceFrame({}, [&](int) { worst = std::max(worst, maxFaceSpeed(sim.state())); });
    std::printf("box and sphere through a still surface: max |u| %.2e m/s over 10 s\n", worst);
    EXPECT_LT(worst, kStill);
}
