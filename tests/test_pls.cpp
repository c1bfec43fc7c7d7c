// SPDX-License-Identifier: Apache-2.0
/// The particle level set: seeding, escaped-marker correction, removal and reincorporation,
/// particle motion, the cache's points grids, and the kinematic Enright/Zalesak cases.
#include "TestUtil.h"

#include "levelset/LevelSetAdvect.h"
#include "levelset/ParticleLevelSet.h"

#include <spindrift/Cache.h>
#include <spindrift/Shapes.h>
#include <spindrift/SimState.h>
#include <spindrift/Simulation.h>
#include <spindrift/Verify.h>

#include <openvdb/io/File.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/points/PointAttribute.h>
#include <openvdb/points/PointCount.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>

using namespace spindrift;
using namespace spindrift::test;
using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::Vec3f;

namespace {

constexpr double kDx = 0.05;

/// phi = (j - 10) dx: liquid below the plane j = 10 of a cell-aligned index space.
openvdb::FloatGrid::Ptr planeLevelSet()
{
    auto phi = openvdb::FloatGrid::create(float(3 * kDx));
    phi->setTransform(openvdb::math::Transform::createLinearTransform(kDx));
    phi->setGridClass(openvdb::GRID_LEVEL_SET);
    auto acc = phi->getAccessor();
    for (int i = 0; i < 12; ++i)
        for (int j = 7; j <= 13; ++j)
            for (int k = 0; k < 12; ++k) acc.setValue(Coord(i, j, k), float((j - 10) * kDx));
    return phi;
}

Vec3f indexPoint(double i, double j, double k) { return Vec3f(float(i * kDx), float(j * kDx), float(k * kDx)); }

float phiAt(const openvdb::FloatGrid& phi, const Vec3f& x)
{
    auto acc = phi.getConstAccessor();
    return float(openvdb::tools::BoxSampler::sample(acc, phi.transform().worldToIndex(Vec3d(x))));
}

} // namespace

TEST(ParticleLevelSet, SeedingFillsTheBandOnBothSidesWithClampedRadii)
{
    const openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(1.0 / 32);
    const double dx = 1.0 / 32, r = 0.3;
    const Vec3d centre(0.5);
    auto phi = levelSetFromSdf([&](const Vec3d& p) { return (p - centre).length() - r; },
                               openvdb::BBoxd(centre - Vec3d(r), centre + Vec3d(r)), *xform, 3.0);
    PlsSettings settings;
    settings.particlesPerCell = 16;
    ParticleSet p;
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), p, settings, 7);

    std::map<Coord, int> perCell;
    size_t negative = 0, positive = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        const double exact = (Vec3d(p.position[i]) - centre).length() - r;
        const double s = sideOf(p.kind[i]);
        // Within the band 0 <= s phi <= 3 dx of the grid's phi; against the exact distance the
        // outer edge is looser, since phi is clamped to 3 dx beyond its narrow band.
        const double grid = s * phiAt(*phi, p.position[i]);
        ASSERT_GE(grid, 0.0) << i;
        ASSERT_LE(grid, 3 * dx * (1 + 1e-5)) << i;
        ASSERT_GE(s * exact, -0.05 * dx) << i;
        ASSERT_LE(s * exact, 4.0 * dx) << i;
        ASSERT_GE(p.radius[i], 0.1 * dx * (1 - 1e-5));
        ASSERT_LE(p.radius[i], 0.5 * dx * (1 + 1e-5));
        ++perCell[xform->worldToIndexCellCentered(Vec3d(p.position[i]))];
        (p.kind[i] == ParticleKind::Negative ? negative : positive)++;
    }
    for (const auto& [c, n] : perCell) ASSERT_LE(n, settings.particlesPerCell) << c;
    // The band's two shells hold (4/3) pi ((r + 3dx)^3 - (r - 3dx)^3) / dx^3 cells: every one of
    // them should be nearly full (cells at the band's edge may reject some attempts).
    const double shellCells =
        4.0 / 3.0 * M_PI * (std::pow(r + 3 * dx, 3) - std::pow(r - 3 * dx, 3)) / std::pow(dx, 3);
    EXPECT_GT(double(p.size()), 0.7 * settings.particlesPerCell * shellCells);
    EXPECT_LT(double(p.size()), 1.3 * settings.particlesPerCell * shellCells);
    // The outer shell is larger; both sides get a substantial share.
    EXPECT_GT(negative, p.size() / 4);
    EXPECT_GT(positive, negative);

    // Deterministic: the same seed gives the same markers.
    ParticleSet again;
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), again, settings, 7);
    ASSERT_EQ(again.size(), p.size());
    EXPECT_EQ(again.position[p.size() / 2], p.position[p.size() / 2]);
}

TEST(ParticleLevelSet, EscapedNegativeMarkerPullsTheSurfaceOutToItsSphere)
{
    auto phi = planeLevelSet();
    ParticleSet p;
    // 0.6 dx above the surface, radius 0.5 dx: escaped (wrong side by more than its radius).
    const Vec3f x = indexPoint(5.5, 10.6, 5.5);
    const float r = float(0.5 * kDx);
    p.add(x, Vec3f(0.0f), r, ParticleKind::Negative);
    ASSERT_EQ(correctWithEscapedMarkers(*phi, p), 1u);

    auto acc = phi->getConstAccessor();
    for (int i = 5; i <= 6; ++i)
        for (int k = 5; k <= 6; ++k) {
            // Nodes above: the sphere's distance |c - x| - r is smaller than phi = dx: it wins.
            const double d11 = (Vec3d(i, 11, k) * kDx - Vec3d(x)).length() - r;
            EXPECT_NEAR(acc.getValue(Coord(i, 11, k)), d11, 1e-6);
            // Nodes on the plane keep phi = 0 (the smaller magnitude).
            EXPECT_NEAR(acc.getValue(Coord(i, 10, k)), 0.0, 1e-7);
        }
    EXPECT_NEAR(acc.getValue(Coord(4, 11, 5)), kDx, 1e-7) << "a node outside the marker's cell";
    // The marker is no longer escaped: the surface moved out to within one radius of it.
    EXPECT_LT(phiAt(*phi, x), r);
    EXPECT_GT(phiAt(*phi, x), 0.0f);
}

TEST(ParticleLevelSet, EscapedPositiveMarkerCarvesItsSphereOutOfTheLiquid)
{
    auto phi = planeLevelSet();
    ParticleSet p;
    const Vec3f x = indexPoint(5.5, 9.4, 5.5);  // 0.6 dx under the surface, in the liquid
    const float r = float(0.5 * kDx);
    p.add(x, Vec3f(0.0f), r, ParticleKind::Positive);
    ASSERT_EQ(correctWithEscapedMarkers(*phi, p), 1u);
    auto acc = phi->getConstAccessor();
    const double d9 = r - (Vec3d(5, 9, 5) * kDx - Vec3d(x)).length();
    EXPECT_NEAR(acc.getValue(Coord(5, 9, 5)), d9, 1e-6);
    EXPECT_GT(phiAt(*phi, x), -r);
}

TEST(ParticleLevelSet, MarkersOnTheirOwnSideCorrectNothing)
{
    auto phi = planeLevelSet();
    const auto before = phi->deepCopy();
    ParticleSet p;
    p.add(indexPoint(3.5, 9.2, 3.5), Vec3f(0.0f), float(0.3 * kDx), ParticleKind::Negative);
    p.add(indexPoint(3.5, 10.8, 3.5), Vec3f(0.0f), float(0.3 * kDx), ParticleKind::Positive);
    // Slightly on the wrong side but by less than the radius: not escaped either.
    p.add(indexPoint(6.5, 10.1, 6.5), Vec3f(0.0f), float(0.3 * kDx), ParticleKind::Negative);
    // Exactly on the interface (phi = 0 at a row of cell centres): on neither side, no escape.
    p.add(indexPoint(8.0, 10.0, 8.0), Vec3f(0.0f), float(0.3 * kDx), ParticleKind::Negative);
    p.add(indexPoint(9.0, 10.0, 9.0), Vec3f(0.0f), float(0.3 * kDx), ParticleKind::Positive);
    EXPECT_EQ(correctWithEscapedMarkers(*phi, p), 0u);
    auto a = phi->getConstAccessor();
    for (auto it = before->cbeginValueOn(); it; ++it) ASSERT_EQ(a.getValue(it.getCoord()), *it);
}

TEST(ParticleLevelSet, FarEscapedMarkersBecomeSprayAndBubblesAndRejoinNearTheirSide)
{
    auto phi = planeLevelSet();
    ParticleSet p;
    const float r = float(0.4 * kDx);
    p.add(indexPoint(2.5, 11.0, 2.5), Vec3f(0.0f), r, ParticleKind::Negative); // 2.5 r out
    p.add(indexPoint(4.5, 10.5, 4.5), Vec3f(0.0f), r, ParticleKind::Negative); // 1.25 r out
    p.add(indexPoint(6.5, 9.0, 6.5), Vec3f(0.0f), r, ParticleKind::Positive);  // 2.5 r in
    const int64_t sprayId = p.id[0], bubbleId = p.id[2];
    PlsSettings s;
    const Vec3f u(1, 2, 3);
    const auto [removed, rejoined] =
        removeAndReincorporate(*phi, p, s, [&](const Vec3f&) { return u; });
    EXPECT_EQ(removed, 2u);
    EXPECT_EQ(rejoined, 0u);
    EXPECT_EQ(p.kind[0], ParticleKind::Spray);
    EXPECT_EQ(p.kind[1], ParticleKind::Negative) << "escaped by less than 1.5 radii: a marker";
    EXPECT_EQ(p.kind[2], ParticleKind::Bubble);
    EXPECT_EQ(p.velocity[0], u) << "removed particles take the grid velocity";
    EXPECT_EQ(p.id[0], sprayId);
    EXPECT_EQ(p.id[2], bubbleId);

    // The spray falls back to within one radius of the liquid; the bubble rises to the surface.
    p.position[0] = indexPoint(2.5, 10.3, 2.5);  // 0.75 r out
    p.position[2] = indexPoint(6.5, 10.2, 6.5);  // in the air
    const auto [removed2, rejoined2] =
        removeAndReincorporate(*phi, p, s, [&](const Vec3f&) { return u; });
    EXPECT_EQ(removed2, 0u);
    EXPECT_EQ(rejoined2, 2u);
    EXPECT_EQ(p.kind[0], ParticleKind::Negative);
    EXPECT_EQ(p.kind[2], ParticleKind::Positive);
    EXPECT_EQ(p.id[0], sprayId) << "ids persist through removal and reincorporation";
}

TEST(ParticleLevelSet, SprayFollowsTheBallisticParabola)
{
    ParticleSet p;
    const Vec3f x0(0, 1, 0), v0(2, 3, 0), g(0, -9.81f, 0);
    p.add(x0, v0, 0.01f, ParticleKind::Spray);
    const double dt = 1e-3;
    const int n = 500;
    for (int i = 0; i < n; ++i)
        advectParticles(p, dt, g, nullptr, [] { return [](const Vec3f&) { return Vec3f(0.0f); }; });
    const double t = n * dt;
    // Symplectic Euler: x_n = x0 + v0 t + g t^2 / 2 - g t dt / 2 (first order in dt), v exact.
    const Vec3d exact = Vec3d(x0) + Vec3d(v0) * t + 0.5 * Vec3d(g) * t * t;
    EXPECT_NEAR(p.position[0].x(), exact.x(), 1e-5);
    EXPECT_NEAR(p.position[0].y(), exact.y(), 0.5 * 9.81 * t * dt + 1e-5);
    EXPECT_NEAR(p.velocity[0].y(), v0.y() + g.y() * t, 1e-4);
}

TEST(ParticleLevelSet, MarkersFollowARigidRotationToSecondOrder)
{
    // u = omega x (-y, x): a quarter turn of radius 1. RK2's error falls ~4x per halving of dt.
    auto error = [](int steps) {
        ParticleSet p;
        p.add(Vec3f(1, 0, 0), Vec3f(0.0f), 0.01f, ParticleKind::Negative);
        const double dt = M_PI / 2 / steps;
        for (int i = 0; i < steps; ++i)
            advectParticles(p, dt, Vec3f(0.0f), nullptr,
                            [] { return [](const Vec3f& x) { return Vec3f(-x.y(), x.x(), 0); }; });
        return (Vec3d(p.position[0]) - Vec3d(0, 1, 0)).length();
    };
    const double coarse = error(20), fine = error(40);
    EXPECT_LT(coarse, 2e-3);
    EXPECT_GT(coarse / fine, 3.5);
    EXPECT_LT(coarse / fine, 4.5);
}

TEST(ParticleLevelSet, CacheCarriesSprayAndBubblePointsWithPersistentIds)
{
    TempDir dir("pls_cache");
    const Scene scene = parseScene(R"({ "name": "points",
      "domain": { "min": [0,0,0], "max": [0.32,0.32,0.32], "voxel_size": 0.04 },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.16,0.16,0.32] } ] },
      "output": { "dir": "cache", "channels": ["surface", "spray", "bubbles"] } })",
                                   dir.path.string());
    SimState s = makeInitialState(scene);
    s.frame = 1;
    s.particles = ParticleSet();
    s.particles.add(Vec3f(0.1f, 0.25f, 0.1f), Vec3f(1, 2, 3), 0.004f, ParticleKind::Spray);
    s.particles.add(Vec3f(0.2f, 0.28f, 0.1f), Vec3f(0, 1, 0), 0.005f, ParticleKind::Spray);
    s.particles.add(Vec3f(0.05f, 0.05f, 0.1f), Vec3f(0, 0.3f, 0), 0.006f, ParticleKind::Bubble);
    s.particles.add(Vec3f(0.05f, 0.15f, 0.1f), Vec3f(0.0f), 0.01f, ParticleKind::Negative);
    const std::vector<int64_t> ids = s.particles.id;
    writeFrame(scene, s, dir.path.string());

    openvdb::io::File file(framePath(dir.path.string(), "points", cacheFrame(s.frame)));
    file.open();
    auto spray = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("spray"));
    auto bubbles = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("bubbles"));
    ASSERT_TRUE(spray && bubbles);
    EXPECT_EQ(openvdb::points::pointCount(spray->tree()), 2u) << "markers are not spray";
    EXPECT_EQ(openvdb::points::pointCount(bubbles->tree()), 1u);

    std::set<int64_t> sprayIds;
    for (auto leaf = spray->tree().cbeginLeaf(); leaf; ++leaf) {
        for (const char* attr : {"P", "v", "pscale", "id"})
            ASSERT_NE(leaf->attributeSet().find(attr), openvdb::points::AttributeSet::INVALID_POS)
                << attr;
        openvdb::points::AttributeHandle<openvdb::Vec3f> P(leaf->constAttributeArray("P"));
        openvdb::points::AttributeHandle<openvdb::Vec3f> v(leaf->constAttributeArray("v"));
        openvdb::points::AttributeHandle<int64_t> id(leaf->constAttributeArray("id"));
        for (auto idx = leaf->beginIndexOn(); idx; ++idx) {
            const Vec3d world = spray->transform().indexToWorld(
                idx.getCoord().asVec3d() + Vec3d(P.get(*idx)));
            sprayIds.insert(id.get(*idx));
            if (id.get(*idx) == ids[0]) {
                EXPECT_NEAR(world.x(), 0.1, 1e-5);
                EXPECT_NEAR(world.y(), 0.25, 1e-5);
                EXPECT_EQ(v.get(*idx), Vec3f(1, 2, 3));
            }
        }
    }
    EXPECT_EQ(sprayIds, (std::set<int64_t>{ids[0], ids[1]}));
}

TEST(ParticleLevelSet, SwitchedOffTheSceneBuildsNoParticleStagesAndSeedsNoMarkers)
{
    const Scene on = parseScene(tinyScene("on", 1), "/");
    const Scene off = parseScene(
        tinyScene("off", 1, R"(, "particle_level_set": { "enabled": false })"), "/");
    Simulation simOn(on), simOff(off);
    const auto namesOn = simOn.stageNames(), namesOff = simOff.stageNames();
    auto has = [](const std::vector<std::string>& v, const char* n) {
        return std::find(v.begin(), v.end(), n) != v.end();
    };
    EXPECT_TRUE(has(namesOn, "advectParticles"));
    EXPECT_TRUE(has(namesOn, "correctLevelSet"));
    EXPECT_FALSE(has(namesOff, "advectParticles"));
    EXPECT_FALSE(has(namesOff, "correctLevelSet"));
    EXPECT_GT(simOn.state().particles.size(), 0u);
    EXPECT_EQ(simOff.state().particles.size(), 0u);
    simOff.advanceFrame();
    EXPECT_EQ(simOff.state().particles.size(), 0u);
}

namespace {

VerifyResult verifyCase(const std::string& name, int resolution, bool pls, const TempDir& dir)
{
    VerifyOptions o;
    o.caseName = name;
    o.resolution = resolution;
    o.particleLevelSet = pls;
    o.outDir = (dir.path / (name + (pls ? "_pls" : "_ls"))).string();
    const VerifyResult r = runVerify(o);
    std::printf("%s %d^3 %s: volume change %+.2f %%, shape error %.2f %% of the volume, %.1f s\n",
                name.c_str(), resolution, pls ? "pls" : "ls", 100 * r.volumeChange,
                100 * r.shapeErrorRelative, r.seconds);
    return r;
}

} // namespace

// The exact final shape of both cases is the initial one, so the errors below are measured
// against an analytic answer. Coarse grids here; `spindrift verify` runs the 100^3 sizes.

TEST(Verify, DeformedSphereReturnsWithAFifthOfTheLevelSetsErrors)
{
    // Measured at 50^3: LS +29.0 % volume, 107 % shape; PLS -1.9 %, 5.9 %.
    TempDir dir("verify_deformation");
    const VerifyResult ls = verifyCase("deformation", 50, false, dir);
    const VerifyResult pls = verifyCase("deformation", 50, true, dir);
    EXPECT_LT(std::abs(pls.volumeChange), 0.03) << "the 100^3 bound already holds at 50^3";
    EXPECT_LT(std::abs(pls.volumeChange), 0.2 * std::abs(ls.volumeChange));
    EXPECT_LT(pls.shapeError, 0.2 * ls.shapeError);
    // The exact initial volume (4/3) pi 0.15^3 is what the grid measures at the start, to the
    // sub-sampling's resolution (64 lattice samples per cell: ~1 %).
    EXPECT_NEAR(pls.initialVolume, 4.0 / 3.0 * M_PI * std::pow(0.15, 3), 0.015 * 0.0141372);

    for (const char* f : {"initial.vdb", "final.vdb"}) {
        openvdb::io::File file((dir.path / "deformation_pls" / f).string());
        file.open();
        auto grid = file.readGrid("surface");
        EXPECT_EQ(grid->getGridClass(), openvdb::GRID_LEVEL_SET) << f;
        EXPECT_NEAR(grid->voxelSize()[0], 1.0 / 50, 1e-9);
    }
}

TEST(Verify, ZalesakSphereKeepsMoreOfItsVolumeAndSlotWithParticles)
{
    // Measured at 50^3 (the slot is 2.5 cells wide): LS -18.9 % volume, 37.5 % shape;
    // PLS -6.7 %, 11.1 %. Our plain level set (monotone quadratic semi-Lagrangian) is already
    // strong on a rigid rotation, so the PLS gain here is ~3x, not the 5x of the deformation.
    TempDir dir("verify_zalesak");
    const VerifyResult ls = verifyCase("zalesak", 50, false, dir);
    const VerifyResult pls = verifyCase("zalesak", 50, true, dir);
    EXPECT_LT(std::abs(pls.volumeChange), 0.5 * std::abs(ls.volumeChange));
    EXPECT_LT(pls.shapeError, 0.4 * ls.shapeError);
    EXPECT_LT(std::abs(pls.volumeChange), 0.10);
}

namespace {

struct VolumeHistory {
    double initial = 0, worstFirstSecond = 0, worst = 0, finalTarget = 0;
    uint64_t removed = 0;
};

/// The default scene for 48 frames, the particle level set and volume control on or off, half as
/// deep (80 x 40 x 10 cells of 2 cm instead of 20): the column spans the tank's depth between two
/// slip walls, so the flow is the same across z and half the depth halves the test's time.
VolumeHistory damBreakVolumes(bool pls, bool volumeControl)
{
    Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/dam_break.json");
    scene.domain.max[2] *= 0.5;
    for (auto& s : scene.liquid.initial) s.max[2] = std::min(s.max[2], scene.domain.max[2]);
    scene.pls.enabled = pls;
    scene.liquid.volumeControl.enabled = volumeControl;
    Simulation sim(scene);
    VolumeHistory h;
    h.initial = liquidVolume(sim.state());
    for (int f = 1; f <= 48; ++f) {
        const FrameStats st = sim.advanceFrame();
        const double change = std::abs(st.liquidVolume - h.initial) / h.initial;
        h.worst = std::max(h.worst, change);
        if (f <= 24) h.worstFirstSecond = std::max(h.worstFirstSecond, change);
        h.removed = std::max<uint64_t>(h.removed, st.sprayParticles + st.bubbleParticles);
        h.finalTarget = st.volumeTarget;
    }
    std::printf("dam break (%s, volume control %s): largest volume change %.2f %% in the first "
                "second, %.2f %% over 2 s; up to %llu removed particles\n",
                pls ? "particle level set" : "plain level set", volumeControl ? "on" : "off",
                100 * h.worstFirstSecond, 100 * h.worst, (unsigned long long)h.removed);
    return h;
}

} // namespace

TEST(DamBreak, DefaultSceneHoldsItsVolumeWithinTwoPercentOverTwoSeconds)
{
    // The shipped scene's settings: particle level set and volume control on. Measured: within
    // 1.2 % at every frame (1.4 % at full depth; the worst as the returning wave breaks).
    const Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/dam_break.json");
    ASSERT_TRUE(scene.pls.enabled) << "the particle level set is on by default";
    ASSERT_TRUE(scene.liquid.volumeControl.enabled) << "volume control is on by default";
    const VolumeHistory h = damBreakVolumes(true, true);
    EXPECT_NEAR(h.initial, 0.4 * 0.4 * 0.2, 0.01 * 0.032) << "the column's exact volume";
    EXPECT_LT(h.worst, 0.02);
    EXPECT_NEAR(h.finalTarget, h.initial, 1e-3 * h.initial)
        << "the tank is tall enough that no water leaves through its open top";
    EXPECT_GT(h.removed, 0u) << "the surge throws spray and traps bubbles";
}

TEST(DamBreak, ParticleLevelSetAloneHalvesThePlainLevelSetsLoss)
{
    // Without volume control. Measured at half depth (full depth in brackets): PLS within 1.5 %
    // (1 %) through the first second (the surge and the run-up at the far wall), 7 % (8 %) lost
    // by 2 s as the wave breaks into sheets thinner than the 2 cm cells; the plain level set
    // loses 16.5 % (16 %).
    const VolumeHistory pls = damBreakVolumes(true, false);
    EXPECT_LT(pls.worstFirstSecond, 0.02);
    const VolumeHistory ls = damBreakVolumes(false, false);
    EXPECT_EQ(ls.removed, 0u);
    EXPECT_LT(pls.worst, 0.65 * ls.worst);
}

TEST(ParticleLevelSet, PositiveMarkerCarvingASubCellAirPocketIsDeleted)
{
    auto phi = planeLevelSet();
    // A one-node air pocket in the liquid: a local maximum of phi, as a carving marker leaves it.
    phi->tree().setValue(Coord(5, 8, 5), float(0.2 * kDx));
    ParticleSet p;
    const float r = float(0.4 * kDx);
    p.add(indexPoint(5.1, 8.1, 5.1), Vec3f(0.0f), r, ParticleKind::Positive);   // covers it
    p.add(indexPoint(3.5, 11.5, 3.5), Vec3f(0.0f), r, ParticleKind::Positive);  // in the air
    p.add(indexPoint(5.1, 8.1, 5.3), Vec3f(0.0f), r, ParticleKind::Negative);   // not positive
    const int64_t keptAir = p.id[1];
    EXPECT_EQ(deleteAtLocalMaxima(*phi, p), 1u);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p.id[0], keptAir);
    EXPECT_EQ(p.kind[1], ParticleKind::Negative);
}

TEST(LevelSet, AnOpenBandsFalseInsideTilesAreClearedAndTheTrueInteriorKept)
{
    // A sphere (closed band, interior tiles) and, apart from it, one leaf of inside values with
    // no band around it, like the phi a collider's copy leaves where a run-up thins: the flood
    // fill's scan carries its last (inside) value into the air tiles after it.
    auto xform = openvdb::math::Transform::createLinearTransform(0.01);
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.4f, openvdb::Vec3f(0.5f),
                                                                         0.01f, 3.0f);
    openvdb::FloatTree& tree = grid->tree();
    const float bg = tree.background();
    const openvdb::CoordBBox domain(openvdb::Coord(0), openvdb::Coord(255));
    auto insideVoxels = [&] {
        auto m = openvdb::tools::sdfInteriorMask(tree, 0.0f);
        return m->activeVoxelCount();
    };
    const auto sphere = insideVoxels();
    auto* leaf = tree.touchLeaf(openvdb::Coord(150, 8, 8));
    for (openvdb::Index i = 0; i < openvdb::FloatTree::LeafNodeType::SIZE; ++i)
        leaf->setValueOn(i, -0.5f * 0.01f);
    openvdb::tools::signedFloodFill(tree);
    const auto flooded = insideVoxels();
    ASSERT_GT(flooded, sphere + 2 * 512) << "the scan calls air tiles inside (the defect)";
    outsideBeyond(tree, domain);  // as reinitialisation does first
    ASSERT_GT(insideVoxels(), sphere + 2 * 512);
    clearFalseInsideTiles(tree, domain);
    EXPECT_EQ(insideVoxels(), sphere + 512);  // the sphere and the stray leaf only
    (void)bg;
}

TEST(ParticleLevelSet, SettlingInOnePassEqualsTheRulesRunOneAfterAnother)
{
    // A sphere's markers jittered by up to two cells (so some escape far, some a little, and a
    // band six cells wide lets some drift beyond the markers' four), spray
    // and bubbles on both sides, an air pocket at a local maximum, particles outside the domain
    // and inside a collider: every rule of the settle pass has work to do.
    const double dx = 1.0 / 32, r = 0.25;
    const auto xform = openvdb::math::Transform::createLinearTransform(dx);
    const Vec3d centre(0.5);
    auto phi = levelSetFromSdf([&](const Vec3d& p) { return (p - centre).length() - r; },
                               openvdb::BBoxd(centre - Vec3d(r), centre + Vec3d(r)), *xform, 6.0);
    phi->tree().setValue(Coord(16, 16, 16), float(0.2 * dx)); // a one-node pocket in the liquid
    auto solid = levelSetFromSdf([&](const Vec3d& p) { return p[0] - 0.3; },
                                 openvdb::BBoxd(Vec3d(0.0), Vec3d(0.3, 1, 1)), *xform, 3.0);
    PlsSettings settings;
    settings.particlesPerCell = 8;
    ParticleSet p;
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), p, settings, 3);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> jitter(float(-2 * dx), float(2 * dx)), unit(0, 1);
    for (size_t i = 0; i < p.size(); ++i) {
        p.position[i] += Vec3f(jitter(rng), jitter(rng), jitter(rng));
        if (i % 17 == 0) p.kind[i] = ParticleKind::Spray;
        if (i % 23 == 0) p.kind[i] = ParticleKind::Bubble;
        if (i % 101 == 0) p.position[i][1] += 0.6f; // leaves the unit box for some
    }
    p.add(Vec3f(xform->indexToWorld(Vec3d(16.1, 16.1, 16.1))), Vec3f(0.0f), float(0.4 * dx),
          ParticleKind::Positive); // covers the pocket
    const Vec3f u(0.5f, -1, 2);
    auto velocity = [&](const Vec3f& x) { return u + x; };
    const openvdb::BBoxd domain(Vec3d(0.0), Vec3d(1.0));

    ParticleSet seq = p, fused = p;
    RemovalLog seqLog, fusedLog;
    adjustRadii(*phi, seq, settings);
    const size_t pockets = deleteAtLocalMaxima(*phi, seq);
    const auto counts = removeAndReincorporate(*phi, seq, settings, velocity, &seqLog);
    const size_t beforeFar = seq.size();
    deleteFarAndSurplus(*phi, seq, settings, /*surplus=*/false);
    const size_t beforeOutside = seq.size();
    deleteOutside(seq, domain, solid.get());
    EXPECT_GE(pockets, 1u);
    EXPECT_GT(counts.first, 10u);
    EXPECT_GT(counts.second, 10u);
    EXPECT_GT(beforeFar, beforeOutside);
    EXPECT_GT(beforeOutside, seq.size());

    EXPECT_EQ(settleMarkers(*phi, fused, settings, velocity, &fusedLog, domain, solid.get()),
              counts);
    ASSERT_EQ(fused.size(), seq.size());
    EXPECT_EQ(fused.id, seq.id);
    EXPECT_EQ(fused.kind, seq.kind);
    EXPECT_EQ(fused.radius, seq.radius);
    EXPECT_EQ(fused.position, seq.position);
    EXPECT_EQ(fused.velocity, seq.velocity);
    auto sameEvents = [](const std::vector<RemovalLog::Event>& a,
                         const std::vector<RemovalLog::Event>& b) {
        if (a.size() != b.size()) return false;
        for (size_t k = 0; k < a.size(); ++k)
            if (a[k].id != b[k].id || a[k].position != b[k].position ||
                a[k].velocity != b[k].velocity)
                return false;
        return true;
    };
    EXPECT_TRUE(sameEvents(fusedLog.removedNegative, seqLog.removedNegative));
    EXPECT_TRUE(sameEvents(fusedLog.rejoinedSpray, seqLog.rejoinedSpray));
    EXPECT_TRUE(sameEvents(fusedLog.surfacedBubbles, seqLog.surfacedBubbles));
    EXPECT_FALSE(seqLog.removedNegative.empty());
}

/// settle takes phi at a marker from the correction's own read unless the correction changed a
/// cell of that marker's stencil: the same particles, bit for bit, as sampling phi afresh, with
/// markers on both sides of that rule.
TEST(ParticleLevelSet, SettlingOnTheCorrectionsReadsEqualsSamplingAfresh)
{
    const double dx = 1.0 / 32, r = 0.25;
    const auto xform = openvdb::math::Transform::createLinearTransform(dx);
    const Vec3d centre(0.5);
    auto phi = levelSetFromSdf([&](const Vec3d& p) { return (p - centre).length() - r; },
                               openvdb::BBoxd(centre - Vec3d(r), centre + Vec3d(r)), *xform, 6.0);
    PlsSettings settings;
    settings.particlesPerCell = 8;
    ParticleSet p;
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), p, settings, 5);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> jitter(float(-1.5 * dx), float(1.5 * dx));
    for (size_t i = 0; i < p.size(); ++i) {
        if (i % 3 == 0) p.position[i] += Vec3f(jitter(rng), jitter(rng), jitter(rng));
        if (i % 29 == 0) p.kind[i] = ParticleKind::Spray;
    }
    const openvdb::BBoxd domain(Vec3d(0.0), Vec3d(1.0));
    auto velocity = [](const Vec3f& x) { return Vec3f(1, 2, 3) + x; };
    auto phiRead = phi->deepCopy(), phiFresh = phi->deepCopy();
    ParticleSet withRead = p, fresh = p;
    MarkerPhi read;
    const size_t escaped = correctWithEscapedMarkers(*phiRead, withRead, nullptr, &read);
    EXPECT_EQ(correctWithEscapedMarkers(*phiFresh, fresh), escaped);
    EXPECT_GT(escaped, 100u);
    // Markers whose stencil the correction changed, and markers whose it did not.
    size_t stale = 0, kept = 0;
    openvdb::tree::ValueAccessor<const openvdb::BoolTree> acc(*read.stale);
    for (size_t i = 0; i < p.size(); ++i) {
        if (!isMarker(p.kind[i])) continue;
        const bool s = acc.isValueOn(floorCoord(xform->worldToIndex(Vec3d(p.position[i]))));
        stale += s;
        kept += !s;
    }
    EXPECT_GT(stale, 100u);
    EXPECT_GT(kept, 1000u);
    RemovalLog logRead, logFresh;
    EXPECT_EQ(settleMarkers(*phiRead, withRead, settings, velocity, &logRead, domain, nullptr,
                            &read),
              settleMarkers(*phiFresh, fresh, settings, velocity, &logFresh, domain, nullptr));
    ASSERT_EQ(withRead.size(), fresh.size());
    EXPECT_LT(fresh.size(), p.size());
    EXPECT_EQ(withRead.id, fresh.id);
    EXPECT_EQ(withRead.kind, fresh.kind);
    EXPECT_EQ(withRead.radius, fresh.radius);
    EXPECT_EQ(withRead.velocity, fresh.velocity);
    EXPECT_EQ(logRead.removedNegative.size(), logFresh.removedNegative.size());
}

TEST(ParticleLevelSet, SurplusDeletionKeepsTheSameMarkersWhateverTheirStorageOrder)
{
    // Two seedings of a sphere's band fill every cell to twice the limit. Radii set from phi make
    // s phi - r tie at 0 for most markers; which ones a full cell keeps must not depend on where
    // they sit in the store (two-way spray rejoining is appended at the end).
    const double dx = 1.0 / 32, r = 0.25;
    const auto xform = openvdb::math::Transform::createLinearTransform(dx);
    const Vec3d centre(0.5);
    auto phi = levelSetFromSdf([&](const Vec3d& p) { return (p - centre).length() - r; },
                               openvdb::BBoxd(centre - Vec3d(r), centre + Vec3d(r)), *xform, 3.0);
    PlsSettings settings;
    settings.particlesPerCell = 8;
    ParticleSet p, more;
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), p, settings, 3);
    seedMarkers(*phi, openvdb::CoordBBox(Coord(0), Coord(31)), more, settings, 4);
    more.nextId = p.nextId;
    for (int64_t& id : more.id) id += p.nextId;
    p.append(more);
    adjustRadii(*phi, p, settings);
    size_t ties = 0;
    for (size_t i = 0; i < p.size(); ++i)
        ties += sideOf(p.kind[i]) * phiAt(*phi, p.position[i]) == p.radius[i];
    ASSERT_GT(ties, p.size() / 20) << "no ties: the test would prove nothing";

    ParticleSet reversed;
    for (size_t i = p.size(); i-- > 0;) {
        reversed.add(p.position[i], p.velocity[i], p.radius[i], p.kind[i]);
        reversed.id.back() = p.id[i];
    }
    const size_t before = p.size();
    deleteFarAndSurplus(*phi, p, settings, /*surplus=*/true);
    deleteFarAndSurplus(*phi, reversed, settings, /*surplus=*/true);
    EXPECT_LT(p.size(), before * 3 / 4) << "the cells were over-full";
    std::set<int64_t> a(p.id.begin(), p.id.end()), b(reversed.id.begin(), reversed.id.end());
    EXPECT_EQ(a, b);
}

TEST(Particles, SortByLeafGivesTheLeafThenIdOrderFromShuffledAndFromNearlySortedInput)
{
    const double dx = 0.1;
    const auto xform = openvdb::math::Transform::createLinearTransform(dx);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> pos(-3.0f, 5.0f), nudge(float(-0.6 * dx), float(0.6 * dx));
    ParticleSet p;
    for (int i = 0; i < 20000; ++i)
        p.add(Vec3f(pos(rng), pos(rng), pos(rng)), Vec3f(float(i)), float(i), ParticleKind(i % 4));
    // Shuffle, so ids are out of order within leaves.
    std::vector<size_t> perm(p.size());
    std::iota(perm.begin(), perm.end(), size_t(0));
    std::shuffle(perm.begin(), perm.end(), rng);
    ParticleSet shuffled;
    for (size_t k : perm) {
        shuffled.position.push_back(p.position[k]);
        shuffled.velocity.push_back(p.velocity[k]);
        shuffled.radius.push_back(p.radius[k]);
        shuffled.id.push_back(p.id[k]);
        shuffled.kind.push_back(p.kind[k]);
        shuffled.age.push_back(p.age[k]);
    }
    auto leafOf = [&](const Vec3f& x) {
        const Coord c = xform->worldToIndexCellCentered(Vec3d(x));
        return Coord(c.x() & ~7, c.y() & ~7, c.z() & ~7);
    };
    auto expectLeafIdOrder = [&](const ParticleSet& s) {
        for (size_t i = 0; i < s.size(); ++i) {
            // Each particle's attributes travelled with it (they were made from its id).
            ASSERT_EQ(s.radius[i], float(s.id[i]));
            ASSERT_EQ(s.velocity[i], Vec3f(float(s.id[i])));
            if (i == 0) continue;
            const Coord a = leafOf(s.position[i - 1]), b = leafOf(s.position[i]);
            ASSERT_TRUE(a < b || (a == b && s.id[i - 1] < s.id[i])) << i;
        }
        size_t covered = 0;
        for (const auto& bucket : s.buckets) {
            ASSERT_EQ(bucket.begin, covered);
            ASSERT_LT(bucket.begin, bucket.end);
            for (size_t i = bucket.begin; i < bucket.end; ++i)
                ASSERT_EQ(leafOf(s.position[i]), bucket.origin);
            covered = bucket.end;
        }
        EXPECT_EQ(covered, s.size());
    };
    shuffled.sortByLeaf(*xform);
    expectLeafIdOrder(shuffled);
    // A substep's motion: everything moves by up to 0.6 of a cell, some across leaf faces.
    for (auto& x : shuffled.position) x += Vec3f(nudge(rng), nudge(rng), nudge(rng));
    shuffled.sortByLeaf(*xform);
    expectLeafIdOrder(shuffled);
}

TEST(ParticleLevelSet, CompactionKeepsTheFlaggedParticlesInOrderAcrossItsParallelChunks)
{
    // 300k particles (the compaction works in chunks of 65,536 after the first deleted one):
    // scattered deletions, a run of deletions across a chunk boundary, a wholly deleted chunk
    // and the last particle deleted. The survivors must be exactly those flagged, in their
    // order, each with all of its attributes.
    const size_t n = 300000;
    ParticleSet set;
    for (size_t i = 0; i < n; ++i) {
        const float f = float(i);
        set.add(openvdb::Vec3f(f, -f, 0.5f * f), openvdb::Vec3f(0, f, 0), 1e-3f * f,
                i % 2 ? ParticleKind::Negative : ParticleKind::Positive);
        set.age.back() = 2.0f * f;
    }
    std::mt19937 rng(17);
    std::vector<uint8_t> keep(n, 1);
    for (size_t i = 1000; i < n; ++i) keep[i] = rng() % 7 != 0;
    for (size_t i = 130000; i < 140000; ++i) keep[i] = 0;    // across the second boundary
    for (size_t i = 200000; i < 270000; ++i) keep[i] = 0;    // a whole chunk and more
    keep[n - 1] = 0;
    std::vector<int64_t> expected;
    for (size_t i = 0; i < n; ++i)
        if (keep[i]) expected.push_back(set.id[i]);
    set.compact(keep);
    ASSERT_EQ(set.size(), expected.size());
    for (size_t k = 0; k < set.size(); ++k) {
        ASSERT_EQ(set.id[k], expected[k]) << k;
        const float f = float(set.id[k]); // every particle was made from its index, its id
        ASSERT_EQ(set.position[k], openvdb::Vec3f(f, -f, 0.5f * f)) << k;
        ASSERT_EQ(set.velocity[k], openvdb::Vec3f(0, f, 0)) << k;
        ASSERT_EQ(set.radius[k], 1e-3f * f) << k;
        ASSERT_EQ(set.age[k], 2.0f * f) << k;
        ASSERT_EQ(set.kind[k], set.id[k] % 2 ? ParticleKind::Negative : ParticleKind::Positive);
    }
    // Nothing flagged off: nothing moves.
    const ParticleSet before = set;
    set.compact(std::vector<uint8_t>(set.size(), 1));
    EXPECT_EQ(set.id, before.id);
    EXPECT_EQ(set.position, before.position);
}

TEST(ParticleLevelSet, MovingAKindToAnotherSetKeepsEveryAttributeAndBothOrders)
{
    // Five markers and three spray particles interleaved; the spray moves to a set that holds
    // one particle already. Every attribute travels with its particle, both sets keep their
    // order, and the receiving set's id counter never falls behind the giving set's.
    ParticleSet from, to;
    for (int i = 0; i < 8; ++i) {
        const ParticleKind k = (i % 3 == 1) ? ParticleKind::Spray : ParticleKind::Negative;
        from.add(openvdb::Vec3f(float(i), 0, 0), openvdb::Vec3f(0, float(i), 0), 0.1f * float(i), k);
        from.age.back() = 2.0f * float(i);
    }
    to.add(openvdb::Vec3f(-1.0f), openvdb::Vec3f(0.0f), 0.5f, ParticleKind::Spray);
    to.id.back() = 100;
    ASSERT_EQ(from.moveKindTo(ParticleKind::Spray, to), 3u);
    ASSERT_EQ(from.size(), 5u);
    ASSERT_EQ(to.size(), 4u);
    // Particle n of @a set is the one added i-th, of kind @a k, with all it was given.
    auto expectParticle = [](const ParticleSet& set, size_t n, int64_t i, ParticleKind k) {
        EXPECT_EQ(set.id[n], i);
        EXPECT_EQ(set.kind[n], k);
        EXPECT_EQ(set.position[n][0], float(i));
        EXPECT_EQ(set.velocity[n][1], float(i));
        EXPECT_EQ(set.radius[n], 0.1f * float(i));
        EXPECT_EQ(set.age[n], 2.0f * float(i));
    };
    const std::vector<int64_t> kept = {0, 2, 3, 5, 6}, moved = {100, 1, 4, 7};
    for (size_t n = 0; n < kept.size(); ++n)
        expectParticle(from, n, kept[n], ParticleKind::Negative);
    for (size_t n = 1; n < moved.size(); ++n) expectParticle(to, n, moved[n], ParticleKind::Spray);
    EXPECT_EQ(to.id[0], 100);
    EXPECT_GE(to.nextId, from.nextId);
    EXPECT_EQ(from.moveKindTo(ParticleKind::Spray, to), 0u) << "nothing left to move";
}
