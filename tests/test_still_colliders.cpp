// SPDX-License-Identifier: Apache-2.0
/// Still water beside colliders stays still: a box, a sphere, a mesh with faces at 50 degrees
/// and a tilted box read from a .vdb asset piercing the surface of a still tank, with its level
/// on a row of cell centres, on a row of faces or at an odd fraction, volume control on (the
/// default) and off; and two pools, at one level and at two odd-fraction levels, across
/// collider walls 0.87 to three cells thick with faces on centres, on faces and at odd
/// fractions, with 3 to 6 cells of extrapolation; 10 s each. Nothing moves in these
/// scenes, so any velocity is the solver's own. Before the liquid's field was continued into
/// colliders from its neighbours (core/SolidExtension.cpp), the slanted faces and the box at
/// faces grew 1.6-3x a second to 1e-3..1e-2 m/s, and pools beside a wall ending on a row of cell
/// centres fell into a column of air at 0.8-1.6 m/s; now they stay at round-off or a few um/s.
#include "PhysicsUtil.h"
#include "TestUtil.h"

#include <spindrift/Simulation.h>

#include <openvdb/io/File.h>
#include <openvdb/tools/MeshToVolume.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

using namespace spindrift;
using spindrift::test::maxFaceSpeed;
using spindrift::test::TempDir;

namespace {

constexpr double kStill = 1e-4;   // m/s over 10 s
constexpr double kDx = 0.02;      // the tank's cells
constexpr int kFrames = 240;      // 10 s at 24 fps

struct Case {
    const char* collider; // box, sphere, mesh (faces at 50 degrees) or vdb (a tilted box)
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

/// A prism whose rhombic section has faces at 50 degrees to the surface (centre (0.187,
/// 0.2133), half-diagonals 0.095 and 0.113 m, z 0.041-0.119), as an OBJ mesh.
std::string rhombusObj()
{
    const double cx = 0.187, cy = 0.2133, ax = 0.095, ay = 0.095 * std::tan(50 * M_PI / 180);
    const double xy[4][2] = {{cx - ax, cy}, {cx, cy - ay}, {cx + ax, cy}, {cx, cy + ay}};
    std::string obj;
    char line[96];
    for (double z : {0.041, 0.119})
        for (const auto& p : xy) {
            std::snprintf(line, sizeof line, "v %.6f %.6f %.6f\n", p[0], p[1], z);
            obj += line;
        }
    obj += "f 4 3 2 1\nf 5 6 7 8\n";
    for (int i = 0; i < 4; ++i) {
        const int j = (i + 1) % 4;
        std::snprintf(line, sizeof line, "f %d %d %d %d\n", i + 1, j + 1, j + 5, i + 5);
        obj += line;
    }
    return obj;
}

/// A box 0.08 x 0.24 x 0.07 m centred at (0.19, 0.2, 0.08), turned 30 degrees about z and then
/// 20 about x, as a level set at 7 mm (an asset's own resolution, not the tank's) in grid
/// "tilted" of a .vdb file.
void writeTiltedBox(const std::string& path)
{
    const double a = 30 * M_PI / 180, b = 20 * M_PI / 180;
    const auto turn = [&](double x, double y, double z) {
        const double x1 = x * std::cos(a) - y * std::sin(a), y1 = x * std::sin(a) + y * std::cos(a);
        return openvdb::Vec3s(float(x1 + 0.19), float(y1 * std::cos(b) - z * std::sin(b) + 0.2),
                              float(y1 * std::sin(b) + z * std::cos(b) + 0.08));
    };
    std::vector<openvdb::Vec3s> points;
    for (int sx : {-1, 1})
        for (int sy : {-1, 1})
            for (int sz : {-1, 1}) points.push_back(turn(sx * 0.04, sy * 0.12, sz * 0.035));
    const std::vector<openvdb::Vec4I> quads{{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                                            {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    auto xform = openvdb::math::Transform::createLinearTransform(0.007);
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, {}, quads, 3.0f);
    grid->setName("tilted");
    openvdb::io::File(path).write({grid});
}

/// A 0.36 x 0.4 x 0.16 m tank, walls and an open top, water to @a level, one collider piercing
/// the surface; its faces lie at odd fractions of a cell. Mesh and .vdb assets go to @a dir.
std::string tankScene(const Case& c, const TempDir& dir)
{
    const std::string kind = c.collider;
    std::string collider;
    if (kind == "box") {
        collider = R"({ "type": "box", "min": [0.133, 0, 0.041], "max": [0.207, 0.33, 0.119] })";
    } else if (kind == "sphere") {
        collider = R"({ "type": "sphere", "center": [0.19, 0.213, 0.08], "radius": 0.047 })";
    } else if (kind == "mesh") {
        collider = R"({ "type": "mesh", "file": ")" + dir.write("rhombus.obj", rhombusObj()) +
                   R"(" })";
    } else {
        const std::string path = (dir.path / "tilted.vdb").string();
        writeTiltedBox(path);
        collider = R"({ "type": "vdb", "file": ")" + path + R"(", "grid": "tilted" })";
    }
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

/// The worst face speed over @a frames, and when.
std::pair<double, double> worstSpeed(Simulation& sim, int frames)
{
    double worst = 0, at = 0;
    for (int f = 0; f < frames; ++f)
        sim.advanceFrame({}, [&](int) {
            const double u = maxFaceSpeed(sim.state());
            if (u > worst) {
                worst = u;
                at = sim.state().time;
            }
        });
    return {worst, at};
}

class StillWaterBesideACollider : public ::testing::TestWithParam<Case> {};

} // namespace

TEST_P(StillWaterBesideACollider, StaysBelowATenthOfAMillimetreASecondForTenSeconds)
{
    const Case c = GetParam();
    const TempDir dir("still");
    Simulation sim(parseScene(tankScene(c, dir), "/"));
    ASSERT_TRUE(sim.state().collider);
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("%s: max |u| %.2e m/s (at %.2f s)\n", caseName(c).c_str(), worst, at);
    EXPECT_LT(worst, kStill) << caseName(c) << " at " << at << " s";
}

// Levels: 0.21 m is a row of cell centres (phi = 0 there), 0.20 m a row of faces, 0.2037 m an
// odd fraction (0.185 of a cell above the faces).
INSTANTIATE_TEST_SUITE_P(
    PiercedAtAwkwardLevels, StillWaterBesideACollider,
    ::testing::Values(Case{"box", 0.21, true}, Case{"box", 0.21, false}, Case{"box", 0.20, true},
                      Case{"box", 0.2037, false}, Case{"sphere", 0.21, true},
                      Case{"sphere", 0.20, true}, Case{"sphere", 0.2037, true},
                      Case{"sphere", 0.21, false}, Case{"mesh", 0.21, true},
                      Case{"mesh", 0.20, true}, Case{"mesh", 0.2037, false},
                      Case{"vdb", 0.21, true}, Case{"vdb", 0.20, true}, Case{"vdb", 0.2037, true},
                      Case{"vdb", 0.20, false}),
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
    const double worst = worstSpeed(sim, kFrames).first;
    std::printf("box and sphere through a still surface: max |u| %.2e m/s over 10 s\n", worst);
    EXPECT_LT(worst, kStill);
}

namespace {

struct Wall {
    double min, max;  // the wall's x extent (m), through the whole tank
    int extrapolation; // solver.extrapolation_cells
};

std::string wallName(const Wall& w)
{
    char text[96];
    std::snprintf(text, sizeof text, "wall%04d_%04d_extrapolation%d", int(std::lround(w.min * 1e4)),
                  int(std::lround(w.max * 1e4)), w.extrapolation);
    return text;
}

/// Two pools to levels @a left and @a right in a 0.6 x 0.5 x 0.2 m tank at 2 cm (walls, an open
/// top), each filling its side up to a collider wall at x @a wallMin-@a wallMax through the
/// tank's full height; defaults otherwise (volume control on).
Scene poolsAcrossAWall(double wallMin, double wallMax, double left, double right,
                       int extrapolation)
{
    char text[2048];
    std::snprintf(text, sizeof text, R"({ "name": "pools",
        "domain": { "min": [0,0,0], "max": [0.6,0.5,0.2], "voxel_size": 0.02,
                    "boundary": { "y+": "open" } },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [%.17g,%.17g,0.2] },
                                 { "type": "box", "min": [%.17g,0,0], "max": [0.6,%.17g,0.2] } ] },
        "colliders": [ { "type": "box", "min": [%.17g,-1,-1], "max": [%.17g,1,1] } ],
        "solver": { "extrapolation_cells": %d },
        "spray": { "coupling": "off" } })",
                  kFrames, wallMin, left, wallMax, right, wallMin, wallMax, extrapolation);
    return parseScene(text, "/");
}

class TwoStillPoolsAcrossAWall : public ::testing::TestWithParam<Wall> {};

} // namespace

TEST_P(TwoStillPoolsAcrossAWall, StayBelowATenthOfAMillimetreASecondForTenSeconds)
{
    // Both pools to 0.25 m (a row of cell centres).
    const Wall w = GetParam();
    Simulation sim(poolsAcrossAWall(w.min, w.max, 0.25, 0.25, w.extrapolation));
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("%s: max |u| %.2e m/s (at %.2f s)\n", wallName(w).c_str(), worst, at);
    EXPECT_LT(worst, kStill) << wallName(w) << " at " << at << " s";
}

// Walls one cell thick (0.285-0.305 m: faces at cell centres' quarter points), 0.87 cells, two
// cells on cell faces, 1.87 cells, and three cells with both faces on rows of cell centres (the
// pools' own boxes end on those centres).
INSTANTIATE_TEST_SUITE_P(
    OneToThreeCellsThick, TwoStillPoolsAcrossAWall,
    ::testing::Values(Wall{0.285, 0.305, 3}, Wall{0.2863, 0.3037, 6}, Wall{0.28, 0.32, 6},
                      Wall{0.2763, 0.3137, 3}, Wall{0.27, 0.33, 3}, Wall{0.27, 0.33, 6}),
    [](const ::testing::TestParamInfo<Wall>& info) { return wallName(info.param); });

namespace {

/// A 0.4 x 0.4 x 0.1 m tank at 2.5 cm with a collider wall two cells thick across it
/// (x 0.175-0.225 m: both faces on cell faces) and a pool each side to the given levels.
Scene poolsBesideAWall(double left, double right, bool volumeControl)
{
    char text[1024];
    std::snprintf(text, sizeof text, R"({ "name": "pools",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025 },
        "time": { "fps": 24, "frames": %d },
        "colliders": [ { "type": "box", "min": [0.175,-1,-1], "max": [0.225,1,1] } ],
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,%.17g,0.1] },
                                 { "type": "box", "min": [0.2,0,0], "max": [0.4,%.17g,0.1] } ],
                    "volume_control": { "enabled": %s } },
        "spray": { "coupling": "off" } })",
                  kFrames, left, right, volumeControl ? "true" : "false");
    return parseScene(text, "/");
}

} // namespace

// Reinitialisation moved the surface with its band's outer rows every substep (levelset/
// Normalize.h): beside a wall, where the shapes' own distance is off, that seeded a slosh it
// then fed. Pools at 0.25 m (a row of faces) grew to 1.6e-3 m/s in 10 s, and pools at 0.1 and
// 0.25 m across the wall to 1.0e-3 m/s; both now stay at round-off (7e-15 m/s).
TEST(StillPoolsBesideAWall, OnARowOfFacesStayBelowATenthOfAMillimetreASecond)
{
    Simulation sim(poolsBesideAWall(0.25, 0.25, false));
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("pools at 0.25 m beside a wall on cell faces: max |u| %.2e m/s (at %.2f s)\n", worst, at);
    EXPECT_LT(worst, kStill) << "at " << at << " s";
}

TEST(StillPoolsBesideAWall, AtDifferentLevelsStayBelowATenthOfAMillimetreASecond)
{
    Simulation sim(poolsBesideAWall(0.1, 0.25, true));
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("pools at 0.1 and 0.25 m across a two-cell wall: max |u| %.2e m/s (at %.2f s)\n", worst, at);
    EXPECT_LT(worst, kStill) << "at " << at << " s";
}

namespace {

/// Kinetic energy of the liquid's faces plus the potential energy of its columns' heights
/// about their mean, per unit density (J / (kg/m^3)).
double sloshEnergy(const SimState& s)
{
    const double dx = s.voxelSize();
    auto phi = s.surface->getConstAccessor();
    double kinetic = 0;
    for (auto it = s.velocity->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        for (int a = 0; a < 3; ++a) {
            openvdb::Coord lo = c;
            lo[a] -= 1;
            if (!s.cellBox().isInside(c) && !s.cellBox().isInside(lo)) continue;
            if (phi.getValue(c) + phi.getValue(lo) < 0) kinetic += 0.5 * (*it)[a] * (*it)[a] * dx * dx * dx;
        }
    }
    std::vector<double> heights;
    double mean = 0;
    for (int i = 0; i < s.cells.x(); ++i)
        for (int k = 0; k < s.cells.z(); ++k) {
            double y = 0;
            for (int j = 0; j + 1 < s.cells.y(); ++j) {
                const float a = phi.getValue(openvdb::Coord(i, j, k)), b = phi.getValue(openvdb::Coord(i, j + 1, k));
                if (a < 0 && b >= 0) {
                    y = (j + 0.5 + a / (a - b)) * dx;
                    break;
                }
            }
            heights.push_back(y);
            mean += y;
        }
    mean /= double(heights.size());
    double potential = 0;
    for (double y : heights) potential += 0.5 * 9.81 * (y - mean) * (y - mean) * dx * dx;
    return kinetic + potential;
}

} // namespace

// Inviscid, a slosh keeps its energy (it swings between kinetic and potential, and the sum
// measured on the grid by +-20 % about its mean). A 0.5 mm step between two halves of a
// closed tank's water sets it going; before reinitialisation left distance voxels alone, the
// mean over the last 3 s was 2.1x that of the first 3 s, now 0.93x.
TEST(StillPoolsBesideAWall, AClosedTanksSloshKeepsItsEnergy)
{
    char text[1024];
    std::snprintf(text, sizeof text, R"({ "name": "slosh",
        "domain": { "min": [0,0,0], "max": [0.4,0.4,0.1], "voxel_size": 0.025 },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.2505,0.1] },
                                 { "type": "box", "min": [0.2,0,0], "max": [0.4,0.25,0.1] } ],
                    "volume_control": { "enabled": false } },
        "spray": { "coupling": "off" } })", kFrames);
    Simulation sim(parseScene(text, "/"));
    double first = 0, last = 0;
    int n = 0;
    for (int f = 1; f <= kFrames; ++f) {
        sim.advanceFrame();
        if (f % 4) continue;
        const double e = sloshEnergy(sim.state());
        if (f <= 72) first += e, ++n;
        if (f > kFrames - 72) last += e;
    }
    std::printf("slosh energy, mean of the last 3 s over the first 3 s: %.2f\n", last / first);
    EXPECT_GT(last / first, 0.7);
    EXPECT_LT(last / first, 1.3);
}

// A wall 1.5 cells thick standing on the floor between pools at 0.25 and 0.21 m (rows of cell
// centres), volume control on. The wall ended at the floor with a face along it, and the
// liquid's field in its bottom cells read the ghost row under the floor (the shapes' air at
// the start, a copy of the last cell after the first advection): the measure changed by
// 0.04 % in the first step and volume control answered at 1.9e-3 m/s. With that mended, the
// normalisation's stencils still read the other pool's field through the wall, and the pools
// grew to 2.2e-2 m/s in 10 s; read from this side only, 3e-6 m/s.
// At odd fractions (0.2437 and 0.2137 m) the box faces against the wall measured the cells
// beside it, and settling them dragged the surface cell beside the wall by 0.09 dx: 3.6e-2 m/s
// in the first frame. Now 5e-7 m/s.
class PoolsAcrossAWallOnTheFloor : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(PoolsAcrossAWallOnTheFloor, AtTwoLevelsStayBelowATenthOfAMillimetreASecond)
{
    const auto [left, right] = GetParam();
    char text[1024];
    std::snprintf(text, sizeof text, R"({ "name": "pools",
        "domain": { "min": [0,0,0], "max": [0.6,0.5,0.2], "voxel_size": 0.02,
                    "boundary": { "y+": "open" } },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.287,%.17g,0.2] },
                                 { "type": "box", "min": [0.317,0,0], "max": [0.6,%.17g,0.2] } ] },
        "colliders": [ { "type": "box", "min": [0.287,0,-0.1], "max": [0.317,0.42,0.3] } ],
        "spray": { "coupling": "off" } })", kFrames, left, right);
    Simulation sim(parseScene(text, "/"));
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("pools at %.4f and %.4f m across a 1.5-cell wall on the floor: max |u| %.2e m/s (at %.2f s)\n",
                left, right, worst, at);
    EXPECT_LT(worst, kStill) << "at " << at << " s";
}

INSTANTIATE_TEST_SUITE_P(OnCentresAndAtOddFractions, PoolsAcrossAWallOnTheFloor,
                         ::testing::Values(std::make_pair(0.25, 0.21), std::make_pair(0.2437, 0.2137)));

// Pools at odd fractions across walls through the domain's full height, 0.87 to 3 cells thick
// and with faces at odd fractions, with 3 to 6 cells of extrapolation: the band's width changes
// nothing. Before the free surface's crossings beside the walls were placed from the shapes
// themselves (core/Colliders.cpp), walls under three cells thick sloshed at 0.01-0.4 m/s; now
// they stay below 1e-6 m/s.
namespace {

struct OddPools {
    double wallMin, wallMax; // the wall's x extent (m)
    double left, right;      // the pools' levels (m)
    int extrapolation;
};

std::string oddPoolsName(const OddPools& p)
{
    char text[128];
    std::snprintf(text, sizeof text, "wall%04d_%04d_levels%04d_%04d_extrapolation%d",
                  int(std::lround(p.wallMin * 1e4)), int(std::lround(p.wallMax * 1e4)),
                  int(std::lround(p.left * 1e4)), int(std::lround(p.right * 1e4)),
                  p.extrapolation);
    return text;
}

class PoolsAtOddLevelsAcrossAWall : public ::testing::TestWithParam<OddPools> {};

} // namespace

TEST_P(PoolsAtOddLevelsAcrossAWall, StayBelowATenthOfAMillimetreASecondForTenSeconds)
{
    const OddPools p = GetParam();
    Simulation sim(poolsAcrossAWall(p.wallMin, p.wallMax, p.left, p.right, p.extrapolation));
    const auto [worst, at] = worstSpeed(sim, kFrames);
    std::printf("%s: max |u| %.2e m/s (at %.2f s)\n", oddPoolsName(p).c_str(), worst, at);
    EXPECT_LT(worst, kStill) << oddPoolsName(p) << " at " << at << " s";
}

// Walls 0.87 cells (faces at odd fractions), one cell (faces at quarter points), 1.87 cells,
// two cells (faces on cell faces) and three (faces on rows of cell centres); levels 0.2437 and
// 0.2137 m (odd fractions), and one pair at one odd level.
INSTANTIATE_TEST_SUITE_P(
    ThinToThreeCells, PoolsAtOddLevelsAcrossAWall,
    ::testing::Values(OddPools{0.2863, 0.3037, 0.2437, 0.2137, 6},
                      OddPools{0.285, 0.305, 0.2437, 0.2137, 3},
                      OddPools{0.285, 0.305, 0.2437, 0.2437, 6},
                      OddPools{0.2763, 0.3137, 0.2437, 0.2137, 3},
                      OddPools{0.28, 0.32, 0.2437, 0.2137, 6},
                      OddPools{0.27, 0.33, 0.2437, 0.2137, 3},
                      OddPools{0.27, 0.33, 0.2437, 0.2137, 6}),
    [](const ::testing::TestParamInfo<OddPools>& info) { return oddPoolsName(info.param); });
