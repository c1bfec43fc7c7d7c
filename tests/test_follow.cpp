// SPDX-License-Identifier: Apache-2.0
/// domain.follow: the simulated window moves in whole cells with a target. Index-space grids
/// keep their world place when shifted; a window following a target at 2 m/s over a still sea
/// stays still and holds the same voxels per m^2; a wave enters the moving window as the sea;
/// a collider pulls the window and static colliders stay where they are; a resume keeps the
/// window's place; and the scene key's errors.
#include "TestUtil.h"

#include "core/Measures.h"
#include "core/Ocean.h"
#include "core/Window.h"

#include <spindrift/Cache.h>
#include <spindrift/Simulation.h>

#include <openvdb/tools/Interpolation.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

using namespace spindrift;
using namespace spindrift::test;
using openvdb::Coord;
using openvdb::Vec3d;

TEST(Follow, ShiftedGridsKeepTheirValuesTilesAndWorldPlace)
{
    openvdb::initialize();
    auto xf = openvdb::math::Transform::createLinearTransform(0.1);
    openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(2.0f);
    g->setTransform(xf->copy());
    g->tree().sparseFill(openvdb::CoordBBox(Coord(-64), Coord(63)), -2.0f, false); // tiles
    for (int i = 0; i < 40; ++i) g->tree().setValueOn(Coord(i * 3 - 50, i - 20, 7 * i % 50), float(i));
    const openvdb::FloatGrid::Ptr before = g->deepCopy();
    const Coord delta(13, 0, -6);
    auto moved = xf->copy();
    moved->postTranslate(delta.asVec3d() * 0.1);
    shiftIndexSpace(*g, delta, *moved);
    EXPECT_EQ(g->activeVoxelCount(), before->activeVoxelCount());
    EXPECT_GT(g->tree().activeTileCount() + g->tree().leafCount(), 0u);
    auto a = before->getConstAccessor(), b = g->getConstAccessor();
    for (int x = -80; x < 80; x += 7)
        for (int y = -70; y < 70; y += 5)
            for (int z = -75; z < 75; z += 3) {
                const Coord c(x, y, z);
                ASSERT_EQ(b.getValue(c - delta), a.getValue(c)) << c;
                ASSERT_EQ(b.isValueOn(c - delta), a.isValueOn(c)) << c;
                // The same world place.
                const Vec3d w = before->indexToWorld(c);
                ASSERT_NEAR((g->indexToWorld(c - delta) - w).length(), 0, 1e-12);
            }
}

namespace {

/// A still sea 0.6137 m deep (an odd fraction of the 4 cm cells) in a 1.2 x 1 x 0.88 m window
/// with layers on all four sides and an active depth, following @a follow.
std::string followedSea(const std::string& follow, const std::string& waves = "",
                        const std::string& extra = "")
{
    return R"({ "name": "follow",
      "domain": { "min": [0,0,0], "max": [1.2,1.0,0.88], "voxel_size": 0.04,
                  "boundary": { "y+": "open" }, "follow": )" + follow + R"( },
      "time": { "fps": 24, "frames": 48 },
      "liquid": { "initial": [ { "type": "ocean", "level": 0.6137, "waves": [)" + waves +
           R"(] } ], "active_depth": 0.3,
        "boundary_layer": { "width": 0.2, "sides": ["x-", "x+", "z-", "z+"] } })" + extra + " }";
}

} // namespace

namespace {

struct SeaRun {
    double fastest = 0, worstLevel = 0, voxels = 0, volumeChange = 0, rms = 0, worst = 0;
    Coord shift;
    Window window;
};

/// followedSea(@a follow, @a waves) over 48 frames (2 s): the fastest liquid face, then at the
/// end the level's worst error and the level set's voxels in the window; with waves, the working zone's
/// surface against the sea's every 8 frames (rms and worst).
SeaRun runSea(const std::string& follow, const std::string& waves = "")
{
    const Scene scene = parseScene(followedSea(follow, waves), "/");
    Simulation sim(scene);
    const SimState& s = sim.state();
    const OceanField sea(firstOcean(scene.liquid));
    const double level = 0.6137, volume0 = liquidVolume(s);
    SeaRun r;
    double sum = 0;
    int n = 0;
    for (int f = 1; f <= 48; ++f) {
        sim.advanceFrame();
        auto phi = s.surface->getConstAccessor();
        for (auto it = s.velocity->cbeginValueOn(); it; ++it)
            if (s.inDomain(it.getCoord()) && phi.getValue(it.getCoord()) < 0)
                for (int a = 0; a < 3; ++a)
                    r.fastest = std::max(r.fastest, double(std::abs((*it)[a])));
        if (waves.empty() || f % 8) continue;
        for (int i = 5; i < s.cells.x() - 5; ++i) // inside the 0.2 m layers
            for (int k = 5; k < s.cells.z() - 5; k += 4) {
                const Vec3d c = s.xform->indexToWorld(Vec3d(i, 0, k));
                const double err = surfaceHeight(s, i, k) - (level + sea.elevation(c[0], c[2], s.time));
                r.worst = std::max(r.worst, std::abs(err));
                sum += err * err;
                ++n;
            }
    }
    if (n) r.rms = std::sqrt(sum / n);
    for (int i = 0; i < s.cells.x(); ++i)
        for (int k = 0; k < s.cells.z(); k += 3)
            r.worstLevel = std::max(r.worstLevel, std::abs(surfaceHeight(s, i, k) - level));
    for (auto it = s.surface->cbeginValueOn(); it; ++it) r.voxels += s.inDomain(it.getCoord());
    r.volumeChange = liquidVolume(s) / volume0 - 1;
    r.shift = s.shift;
    r.window = windowOf(s);
    return r;
}

constexpr const char* kStill = R"({ "translate": [[0, 0, 0, 0]] })"; // a target that stays

} // namespace

TEST(Follow, WindowFollowingATargetAt2MetresASecondOverAStillSeaStaysStill)
{
    // 2 m/s along (0.8, 0, 0.6): 80 cells on x and 60 on z in 2 s.
    const SeaRun moving = runSea(R"({ "translate": [[0, 0, 0, 0], [2, 3.2, 0, 2.4]] })");
    const SeaRun still = runSea(kStill);
    const double dx = 0.04;
    std::printf("window following at 2 m/s over a still sea: moved (%d, %d) cells to x %.2f, z "
                "%.2f; max |u| %.2e m/s (a window that stays: %.2e); level error %.4f cells; "
                "level-set voxels %.0f (a window that stays: %.0f); volume %+.4f %%\n",
                moving.shift.x(), moving.shift.z(), moving.window.min[0], moving.window.min[2],
                moving.fastest, still.fastest, moving.worstLevel / dx, moving.voxels, still.voxels,
                100 * moving.volumeChange);
    EXPECT_EQ(moving.shift, Coord(80, 0, 60));
    EXPECT_NEAR(moving.window.min[0], 3.2, 1e-9);
    EXPECT_NEAR(moving.window.min[2], 2.4, 1e-9);
    EXPECT_EQ(still.shift, Coord(0));
    EXPECT_LT(moving.fastest, 1e-3);
    EXPECT_LT(moving.worstLevel, 0.05 * dx);
    // The same window over the same sea holds the same voxels: a sparse window costs its
    // liquid wherever it is.
    EXPECT_NEAR(moving.voxels / still.voxels, 1.0, 0.01);
    EXPECT_LT(std::abs(moving.volumeChange), 0.002);
}

TEST(Follow, WaveEntersTheMovingWindowAsTheAnalyticSea)
{
    // A linear wave (L 0.9 m, H 2 cm, kh 4.3) running along x while the window moves 1 m/s in
    // +x: the working zone's surface is as close to the sea's as in a window that stays.
    const std::string wave = R"({ "type": "linear", "height": 0.02, "wavelength": 0.9 })";
    const SeaRun moving = runSea(R"({ "translate": [[0, 0, 0, 0], [2, 2, 0, 0]] })", wave);
    const SeaRun still = runSea(kStill, wave);
    std::printf("a wave through a window moving 1 m/s, the working zone's surface against the "
                "sea's: rms %.4f m (%.1f %% of H), worst %.4f m; a window that stays: rms %.4f m "
                "(%.1f %%), worst %.4f m; moved %d cells\n",
                moving.rms, 100 * moving.rms / 0.02, moving.worst, still.rms,
                100 * still.rms / 0.02, still.worst, moving.shift.x());
    EXPECT_EQ(moving.shift.x(), 50);
    EXPECT_LT(moving.rms, 1.25 * still.rms);
    EXPECT_LT(moving.worst, 1.5 * still.worst);
}

TEST(Follow, ACollidersMotionMovesTheWindowAndStaticCollidersStayInTheWorld)
{
    // A hull box moving 1.5 m/s in +x through the sea, the window following it; a static pillar
    // at x = 1.6 that the window reaches.
    const std::string colliders = R"(, "colliders": [
        { "type": "box", "name": "hull", "min": [0.5, 0.5, 0.35], "max": [0.7, 0.8, 0.55],
          "velocity": [1.5, 0, 0] },
        { "type": "box", "min": [1.55, 0.3, 0.1], "max": [1.65, 1.0, 0.2] } ])";
    const Scene scene = parseScene(followedSea(R"({ "collider": "hull" })", "", colliders), "/");
    Simulation sim(scene);
    const SimState& s = sim.state();
    for (int f = 1; f <= 24; ++f) sim.advanceFrame();
    EXPECT_EQ(s.shift, Coord(int(std::lround(1.5 * s.time / 0.04)), 0, 0));
    ASSERT_TRUE(s.collider);
    auto solid = s.collider->getConstAccessor();
    auto at = [&](double x, double y, double z) {
        return openvdb::tools::BoxSampler::sample(solid, s.xform->worldToIndex(Vec3d(x, y, z)));
    };
    const double hullX = 0.6 + 1.5 * s.time;
    EXPECT_LT(at(hullX, 0.65, 0.45), 0) << "the hull at its world place";
    EXPECT_GT(at(hullX - 0.25, 0.65, 0.45), 0);
    EXPECT_LT(at(1.6, 0.65, 0.15), 0) << "the pillar where the scene put it";
    EXPECT_GT(at(1.6, 0.65, 0.3), 0);
    // A checkpoint keeps the window's place.
    TempDir dir("follow");
    writeCheckpoint(scene, s, dir.path.string());
    const SimState back = readCheckpoint(scene, dir.path.string());
    EXPECT_EQ(back.shift, s.shift);
    EXPECT_NEAR(windowOf(back).min[0], windowOf(s).min[0], 1e-9);
}

TEST(FollowScene, BadFollowIsRefusedNamingTheField)
{
    const std::string head = R"({ "domain": { "min": [0,0,0], "max": [1,1,1], "voxel_size": 0.1,
        "follow": )";
    const std::string tail = R"( }, "colliders": [
        { "type": "box", "name": "hull", "min": [0.2,0.2,0.2], "max": [0.4,0.4,0.4],
          "velocity": [1, 0, 0] },
        { "type": "box", "name": "rock", "min": [0.6,0.2,0.2], "max": [0.8,0.4,0.4] } ] })";
    auto has = [&](const std::string& follow, const std::string& what) {
        const std::string e = sceneErrorOf(head + follow + tail);
        EXPECT_NE(e.find(what), std::string::npos) << e;
    };
    has("{}", "domain.follow");
    has(R"({ "translate": [[0, 0, 0, 0]], "collider": "hull" })", "domain.follow");
    has(R"({ "collider": "boat" })", "domain.follow.collider");
    has(R"({ "collider": "rock" })", "domain.follow.collider");
    has(R"({ "collider": "" })", "domain.follow.collider");
    has(R"({ "translate": [[0, 0, 0]] })", "domain.follow.translate[0]");
    has(R"({ "translate": [[1, 0, 0, 0], [0, 1, 0, 0]] })", "domain.follow.translate[1]");
    has(R"({ "translate": [[0, 0, 0, 0]], "speed": 2 })", "speed");
    EXPECT_EQ(sceneErrorOf(head + R"({ "collider": "hull" })" + tail), "accepted");
    EXPECT_EQ(sceneErrorOf(head + R"({ "translate": [[0, 0, 0, 0], [1, 2, 0, 0]] })" + tail),
              "accepted");
    const std::string dup = R"({ "domain": { "min": [0,0,0], "max": [1,1,1], "voxel_size": 0.1 },
        "colliders": [ { "type": "box", "name": "a", "min": [0,0,0], "max": [0.2,0.2,0.2] },
                       { "type": "box", "name": "a", "min": [0.5,0,0], "max": [0.7,0.2,0.2] } ] })";
    EXPECT_NE(sceneErrorOf(dup).find("colliders[1].name"), std::string::npos) << sceneErrorOf(dup);
}
