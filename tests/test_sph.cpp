// SPDX-License-Identifier: Apache-2.0
/// Diffuse SPH (Losasso et al. 2008, sections III-IV): kernel normalisation, ballistic motion,
/// density targeting, a column at rest, determinism across thread counts, and that a scene
/// without spray builds none of it.
#include "TestUtil.h"

#include "core/Measures.h"

#include <spindrift/Cache.h>
#include <spindrift/Estimate.h>
#include <spindrift/Simulation.h>

#include "sph/Sph.h"

#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

using namespace spindrift;

namespace {

/// An SPH-only scene in a closed 1 m^3-ish tank of 5 cm cells; @a spray is the body of "spray".
std::string sphScene(const std::string& spray, const std::string& physics = "",
                     const std::string& domain = R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.05)",
                     int frames = 24)
{
    return R"({ "name": "sph", "domain": { )" + domain +
           R"(, "boundary": {"y+": "wall"} }, "time": { "fps": 24, "frames": )" +
           std::to_string(frames) + R"( }, "particle_level_set": { "enabled": false }, )" +
           (physics.empty() ? "" : R"("physics": )" + physics + ",") +
           R"( "spray": { "coupling": "sph_only", )" + spray + R"( } })";
}

struct Bounds {
    openvdb::Vec3d min{1e30}, max{-1e30}, mean{0.0};
    double maxSpeed = 0;
    size_t count = 0;
};
Bounds sprayBounds(const SimState& s)
{
    Bounds b;
    const ParticleSet& p = s.spray;
    for (size_t i = 0; i < p.size(); ++i) {
        if (p.kind[i] != ParticleKind::Spray) continue;
        const openvdb::Vec3d x(p.position[i]);
        b.min = openvdb::math::minComponent(b.min, x);
        b.max = openvdb::math::maxComponent(b.max, x);
        b.mean += x;
        b.maxSpeed = std::max(b.maxSpeed, double(p.velocity[i].length()));
        ++b.count;
    }
    if (b.count) b.mean /= double(b.count);
    return b;
}

} // namespace

TEST(SphKernel, EachParticleDepositsOneOverCellsAndOneOverFacesWithinItsRadius)
{
    // Particles at awkward spots: on a cell centre, on a face, on an edge, at odd fractions.
    const Scene scene = parseScene(sphScene(R"("initial": [ { "type": "points", "positions":
        [[0.525, 0.525, 0.525], [0.5, 0.525, 0.525], [0.5, 0.5, 0.5], [0.3137, 0.4711, 0.6180],
         [0.7071, 0.1234, 0.8765]] } ])"), "/");
    SimState s = makeInitialState(scene);
    const sph::Settings st = sph::Settings::fromScene(scene);
    sph::Workspace ws;
    for (size_t i = 0; i < s.spray.size(); ++i) {
        // One particle at a time, so each deposit is checked on its own.
        SimState one = s;
        std::vector<uint8_t> keep(s.spray.size(), 0);
        keep[i] = 1;
        one.spray.compact(keep);
        one.spray.sortByLeaf(*one.xform);
        sph::computeWeights(one, st, ws);
        const openvdb::Vec3d x = one.xform->worldToIndex(openvdb::Vec3d(one.spray.position[0]));
        double cells = 0, faces = 0;
        for (auto it = one.sph.weight->cbeginValueOn(); it; ++it) {
            EXPECT_GE(*it, 0.0f);
            if (*it > 0) EXPECT_LT((it.getCoord().asVec3d() - x).length(), st.radius);
            cells += *it;
        }
        for (auto it = one.sph.faceWeight->cbeginValueOn(); it; ++it)
            for (int a = 0; a < 3; ++a) {
                EXPECT_GE((*it)[a], 0.0f);
                openvdb::Vec3d f = it.getCoord().asVec3d();
                f[a] -= 0.5;
                if ((*it)[a] > 0) EXPECT_LT((f - x).length(), st.radius);
                faces += (*it)[a];
            }
        EXPECT_NEAR(cells, 1.0, 1e-6) << "particle " << i;
        EXPECT_NEAR(faces, 1.0, 1e-6) << "particle " << i;
    }
}

TEST(SphKernel, UniformLatticeAtNPerCellGivesWEqualToNInTheInterior)
{
    // 2 x 2 x 2 per cell on a lattice offset from the cell centres by an odd fraction.
    std::string pts;
    const double dx = 0.05, h = dx / 2;
    // 24 points per axis: 12 cells, 6..17.
    for (int i = 0; i < 24; ++i)
        for (int j = 0; j < 24; ++j)
            for (int k = 0; k < 24; ++k) {
                char b[96];
                std::snprintf(b, sizeof b, "%s[%.6f,%.6f,%.6f]", pts.empty() ? "" : ",",
                              0.3 + (i + 0.37) * h, 0.3 + (j + 0.37) * h, 0.3 + (k + 0.37) * h);
                pts += b;
            }
    const Scene scene = parseScene(sphScene(R"("target_particles_per_cell": 8,
        "initial": [ { "type": "points", "positions": [)" + pts + "] } ]"), "/");
    SimState s = makeInitialState(scene);
    sph::Workspace ws;
    sph::computeWeights(s, sph::Settings::fromScene(scene), ws);
    // Interior: cells whose kernel support lies wholly inside the lattice (2 cells from its edge).
    auto acc = s.sph.weight->getConstAccessor();
    int checked = 0;
    for (int i = 8; i < 16; ++i)
        for (int j = 8; j < 16; ++j)
            for (int k = 8; k < 16; ++k) {
                EXPECT_NEAR(acc.getValue(openvdb::Coord(i, j, k)), 8.0, 0.08) << i << "," << j << "," << k;
                ++checked;
            }
    EXPECT_EQ(checked, 512);
}

TEST(SphBallistic, SolitaryParticleFollowsTheExactParabola)
{
    const Scene scene = parseScene(sphScene(R"("initial": [ { "type": "points",
        "positions": [[0.3137, 0.2, 0.471]], "velocity": [0.3, 3.0, -0.1] } ])",
                                            "", R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.05)", 12),
                                   "/");
    Simulation sim(scene);
    for (int f = 0; f < 12; ++f) sim.advanceFrame();
    const double t = sim.state().time;
    const openvdb::Vec3d x(sim.state().spray.position.at(0));
    const openvdb::Vec3d exact(0.3137 + 0.3 * t, 0.2 + 3.0 * t - 0.5 * 9.81 * t * t, 0.471 - 0.1 * t);
    EXPECT_NEAR(t, 0.5, 1e-12);
    EXPECT_LT((x - exact).length(), 1e-5) << x << " vs " << exact;
}

namespace {

/// A 10^3-cell block at 8 per cell, centred in the tank, no gravity; returns the state after
/// @a seconds.
SimState blockAfter(const std::string& keys, double seconds, Bounds* start = nullptr)
{
    const Scene scene = parseScene(
        sphScene(R"("target_particles_per_cell": 8, "dtau": 0.25, )" + keys +
                     R"(, "initial": [ { "type": "box", "min": [0.25,0.25,0.25],
                     "max": [0.75,0.75,0.75], "particles_per_cell": 8 } ])",
                 R"({ "gravity": [0, 0, 0] })", R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.05)",
                 int(std::lround(seconds * 24))),
        "/");
    Simulation sim(scene);
    if (start) *start = sprayBounds(sim.state());
    for (int f = 0; f < scene.time.frames; ++f) sim.advanceFrame();
    return sim.state();
}

} // namespace

TEST(SphDensityTargeting, OverDenseTargetCompressesTheCoreWithinFourDtau)
{
    const SimState s = blockAfter(R"("target_density": 2.0)", 1.0);
    EXPECT_NEAR(coreDensity(s, 8, {0.5, 0.5, 0.5}, 2.0).ratio, 2.0, 0.1);
}

TEST(SphDensityTargeting, UnderDenseTargetExpandsTheCoreWithinFourDtau)
{
    const SimState s = blockAfter(R"("target_density": 0.5)", 1.0);
    EXPECT_NEAR(coreDensity(s, 8, {0.5, 0.5, 0.5}, 2.0).ratio, 0.5, 0.025);
}

TEST(SphDensityTargeting, ExpansionOnlyDoesNotContractAnUnderDenseBlock)
{
    Bounds start;
    const SimState s = blockAfter(R"("target_density": 2.0, "expansion_only": true)", 1.0, &start);
    const Bounds end = sprayBounds(s);
    EXPECT_EQ(end.count, start.count);
    for (int a = 0; a < 3; ++a) {
        EXPECT_LE(end.min[a], start.min[a] + 1e-6);
        EXPECT_GE(end.max[a], start.max[a] - 1e-6);
    }
    EXPECT_LT(end.maxSpeed, 1e-3);
}

TEST(SphDensityTargeting, BlockAtItsTargetWithoutGravityStaysStill)
{
    EXPECT_LT(sprayBounds(blockAfter(R"("density_targeting": false)", 1.0)).maxSpeed, 1e-3);
    EXPECT_LT(sprayBounds(blockAfter(R"("density_targeting": true, "expansion_only": true)", 1.0))
                  .maxSpeed,
              1e-3);
}

namespace {

/// A 10 x 15 x 10-cell column at rest on the floor of a closed tank. With variable density the
/// column needs spray.divergence_expansion = 1 to hold: without it, it compacts by 13 % in 2 s
/// (measured), the unexpanded over-dense cells at its foot never recovering.
std::string columnScene(bool variableDensity)
{
    return sphScene(std::string(R"("target_particles_per_cell": 8, "variable_density": )") +
                        (variableDensity ? "true, \"divergence_expansion\": 1" : "false") +
                        R"(, "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.3,0.2],
                        "particles_per_cell": 8 } ])",
                    "", R"("min": [0,0,0], "max": [0.2,0.5,0.2], "voxel_size": 0.02)", 48);
}

void expectColumnAtRest(bool variableDensity)
{
    const Scene scene = parseScene(columnScene(variableDensity), "/");
    Simulation sim(scene);
    const Bounds start = sprayBounds(sim.state());
    for (int f = 0; f < scene.time.frames; ++f) {
        const FrameStats fs = sim.advanceFrame();
        if (std::getenv("SPH_DEBUG"))
            std::printf("frame %d substeps %d top %.4f mean %.4f unknowns %llu it %d\n", fs.frame,
                        fs.substeps, sprayBounds(sim.state()).max.y(), sprayBounds(sim.state()).mean.y(),
                        (unsigned long long)fs.sphUnknowns, fs.sphIterations);
    }
    const Bounds end = sprayBounds(sim.state());
    EXPECT_EQ(end.count, start.count);
    EXPECT_NEAR(end.max.y(), start.max.y(), 0.05 * start.max.y());
    EXPECT_NEAR(end.mean.y(), start.mean.y(), 0.05 * start.mean.y());
    for (int a = 0; a < 3; ++a) {
        EXPECT_GE(end.min[a], scene.domain.min[a]);
        EXPECT_LE(end.max[a], scene.domain.max[a]);
    }
}

} // namespace

TEST(SphColumn, RestsUnderGravityWithinFivePercentOfItsHeight)
{
    expectColumnAtRest(false);
}

TEST(SphColumn, RestsUnderGravityWithVariableDensity)
{
    expectColumnAtRest(true);
}

TEST(SphDeterminism, OneAndTwoThreadsAgreeToRoundOff)
{
    const Scene scene = parseScene(columnScene(false), "/");
    auto run = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
        Simulation sim(scene);
        for (int f = 0; f < 6; ++f) sim.advanceFrame();
        return sim.state().spray;
    };
    const ParticleSet a = run(1), b = run(2);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a.id[i], b.id[i]);
        EXPECT_NEAR(a.position[i].y(), b.position[i].y(), 1e-5) << "particle " << a.id[i];
    }
}

TEST(SphStages, SceneWithoutSprayBuildsNoSphStageAndNoSphGrid)
{
    const Scene scene = parseScene(test::tinyScene("nosph", 1), "/tmp");
    Simulation sim(scene);
    for (const std::string& n : sim.stageNames()) EXPECT_EQ(n.rfind("sph", 0), std::string::npos) << n;
    sim.advanceFrame();
    EXPECT_FALSE(sim.state().sph.weight);
    EXPECT_FALSE(sim.state().sph.velocity);

    const Scene sph = parseScene(columnScene(false), "/");
    Simulation withSph(sph);
    const std::vector<std::string> expected{"sphMove", "sphWeights", "sphRasterise", "sphSolve",
                                            "sphGather"};
    EXPECT_EQ(withSph.stageNames(), expected); // SPH alone: no grid stage either
}

TEST(SphScene, BadSprayValuesAreErrorsNamingTheKey)
{
    auto error = [](const std::string& spray) {
        try {
            const Scene s = parseScene(sphScene(spray), "/tmp");
            Simulation sim(s);
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(error(R"("dtau": 0)").rfind("spray.dtau:", 0), 0u) << error(R"("dtau": 0)");
    EXPECT_EQ(error(R"("sources": [{"type": "box", "min": [0,0,0], "max": [1,1,1], "rate": -5}])")
                  .rfind("spray.sources[0].rate:", 0),
              0u);
    EXPECT_EQ(error(R"("initial": [{"type": "points", "positions": []}])")
                  .rfind("spray.initial[0].positions:", 0),
              0u);
    test::TempDir dir("sphmask");
    const std::string missing = error(R"("target_density": {"file": ")" +
                                      (dir.path / "none.vdb").string() + R"("})");
    EXPECT_EQ(missing.rfind("spray.target_density.file:", 0), 0u) << missing;
}

TEST(SphScene, EverySprayKeySurvivesTheRoundTrip)
{
    const Scene s = parseScene(R"({ "spray": { "coupling": "sph_only",
        "target_particles_per_cell": 6, "dtau": 0.5, "ballistic_fraction": 0.03,
        "target_density": [[0, 1], [1, 2.5]], "expansion_only": true, "variable_density": true,
        "divergence_expansion": 0.5, "flip_ratio": 0.95, "kernel_radius": 2,
        "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.2,0.2], "particles_per_cell": 4,
                       "velocity": [1,0,0] },
                     { "type": "points", "positions": [[0.5,0.5,0.5]], "velocity": [0,1,0] } ],
        "sources": [ { "type": "sphere", "center": [0.5,0.8,0.5], "radius": 0.05, "rate": 100,
                       "velocity": [0,-1,0], "start": 0.5, "end": 1.5 } ] } })",
                               "/work");
    EXPECT_TRUE(s.spray.densityTargeting); // implied by a target_density
    EXPECT_EQ(s.spray.targetDensity.keys.size(), 2u);
    EXPECT_EQ(s.spray.sources.at(0).rate, 100);
    EXPECT_EQ(s.spray.initial.at(0).particlesPerCell, 4);
    const std::string text = sceneToJson(s);
    EXPECT_EQ(sceneToJson(parseScene(text, "/elsewhere")), text);
}

TEST(SphCoupled, RemovedLiquidMarkersBecomeSphParticlesAndStayInTheTank)
{
    // The tiny dam break with the particle level set: its escaped liquid-side markers are
    // removed to spray, and one-way coupling copies them into its SPH spray, which the frame's
    // spray pass moves (the grid is not changed).
    const Scene scene =
        parseScene(test::tinyScene("coupled", 24, R"(, "spray": { "coupling": "one_way" })"), "/tmp");
    Simulation sim(scene);
    const auto names = sim.stageNames();
    EXPECT_NE(std::find(names.begin(), names.end(), "correctLevelSet"), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), "oneWaySpray"), names.end());
    // Coupled spray is the removed markers: its target follows their density, 3/4 per cell.
    EXPECT_EQ(scene.spray.targetParticlesPerCell, 0.75 * scene.pls.particlesPerCell);
    size_t most = 0;
    for (int f = 0; f < scene.time.frames; ++f) {
        const FrameStats st = sim.advanceFrame();
        most = std::max<size_t>(most, st.sprayParticles);
        const double dx = sim.state().voxelSize();
        EXPECT_NEAR(st.sprayVolume,
                    double(st.sprayParticles) * dx * dx * dx / scene.spray.targetParticlesPerCell,
                    1e-15);
    }
    EXPECT_GT(most, 0u) << "no spray: the test would prove nothing";
    SimState spray;
    spray.spray = sim.state().spray;
    const Bounds b = sprayBounds(spray);
    for (int a = 0; a < 3; ++a) {
        if (b.count == 0) break;
        EXPECT_GE(b.min[a], scene.domain.min[a]);
        EXPECT_LE(b.max[a], scene.domain.max[a]); // open sides delete what leaves
    }
}

TEST(SphPicBlend, VarianceGateTakesCrossingStreamsToTheirMeanAndFlipKeepsThem)
{
    // Two interleaved lattices, one moving at +1 m/s in x, one at -1 m/s, no gravity: the local
    // velocity spread is 1 m/s everywhere. FLIP keeps each particle's own velocity (the grid sees
    // their mean, 0, and no divergence to remove); the variance-gated blend at 0.5 m/s takes
    // every particle to the grid's velocity, about 0.
    std::string plus, minus;
    const double dx = 0.05;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j)
            for (int k = 0; k < 12; ++k) {
                char b[96];
                std::snprintf(b, sizeof b, "%s[%.6f,%.6f,%.6f]", plus.empty() ? "" : ",",
                              0.3 + (i + 0.3) * dx / 2, 0.3 + (j + 0.3) * dx / 2, 0.3 + (k + 0.3) * dx / 2);
                plus += b;
                std::snprintf(b, sizeof b, "%s[%.6f,%.6f,%.6f]", minus.empty() ? "" : ",",
                              0.3 + (i + 0.8) * dx / 2, 0.3 + (j + 0.8) * dx / 2, 0.3 + (k + 0.8) * dx / 2);
                minus += b;
            }
    auto meanSpeedAfterOneStep = [&](const char* gate) {
        const Scene scene = parseScene(
            sphScene(std::string(R"("target_particles_per_cell": 16, "density_targeting": false,
                "pic_variance_speed": )") + gate + R"(, "initial": [
                { "type": "points", "positions": [)" + plus + R"(], "velocity": [1, 0, 0] },
                { "type": "points", "positions": [)" + minus + R"(], "velocity": [-1, 0, 0] } ])",
                     R"({ "gravity": [0, 0, 0] })",
                     R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.05)", 1),
            "/");
        Scene one = scene;
        one.time.fps = 1000; // one short substep
        Simulation sim(one);
        sim.advanceFrame();
        double sum = 0;
        size_t n = 0;
        // The core, where both streams are dense: away from the block's faces.
        for (size_t i = 0; i < sim.state().spray.size(); ++i) {
            const openvdb::Vec3f& x = sim.state().spray.position[i];
            if (std::abs(x.x() - 0.45) < 0.07 && std::abs(x.y() - 0.45) < 0.07 &&
                std::abs(x.z() - 0.45) < 0.07) {
                sum += std::abs(sim.state().spray.velocity[i].x());
                ++n;
            }
        }
        EXPECT_GT(n, 100u);
        return sum / double(std::max<size_t>(n, 1));
    };
    EXPECT_GT(meanSpeedAfterOneStep("0"), 0.95);
    EXPECT_LT(meanSpeedAfterOneStep("0.5"), 0.05);
}

TEST(SphScenes, FigureScenesLoadTheirAssetsAndRunAFrame)
{
    for (const char* name : {"fig1_density_targeting", "fig2_letters"}) {
        Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/" + name + ".json");
        scene.time.frames = 1;
        Simulation sim(scene);
        const FrameStats st = sim.advanceFrame();
        EXPECT_GT(st.sprayParticles, 0u) << name;
    }
    // The generated letters mask: 5 on a stroke (the S's top bar), 1 (the background) away.
    const Scene fig2 = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/fig2_letters.json");
    sph::TargetDensity mask(fig2.spray.targetDensity);
    auto at = mask.sampler(0.0);
    EXPECT_NEAR(at({0.145, 0.25, 0.05}), 5.0, 1e-6);
    EXPECT_NEAR(at({0.55, 0.6, 0.05}), 1.0, 1e-6);
}

TEST(SphSeeding, SphereHoldsItsVolumeTimesParticlesPerCell)
{
    // A sphere of radius 0.137 m (an odd number of cells) at 8 per cell: the count is its volume
    // in cells times 8, within 2 % (the staircase of cell strata around its surface).
    const Scene scene = parseScene(sphScene(R"("initial": [ { "type": "sphere",
        "center": [0.5123, 0.4871, 0.5], "radius": 0.137, "particles_per_cell": 8 } ])"), "/");
    const SimState s = makeInitialState(scene);
    const double cells = 4.0 / 3.0 * M_PI * std::pow(0.137, 3) / std::pow(0.05, 3);
    EXPECT_NEAR(double(s.spray.size()), 8 * cells, 0.02 * 8 * cells);
    for (size_t i = 0; i < s.spray.size(); ++i)
        ASSERT_LE((openvdb::Vec3d(s.spray.position[i]) - openvdb::Vec3d(0.5123, 0.4871, 0.5)).length(),
                  0.137 + 1e-6);
}

TEST(SphTarget, KeyframesInterpolateLinearlyAndHoldBeyondTheEnds)
{
    TargetDensitySpec spec;
    spec.type = TargetDensitySpec::Type::Keyframes;
    spec.keys = {{0.5, 1.0}, {1.5, 3.0}, {2.0, 0.5}};
    const sph::TargetDensity t(spec);
    EXPECT_DOUBLE_EQ(t.factorAt(0.0), 1.0);
    EXPECT_DOUBLE_EQ(t.factorAt(1.0), 2.0);
    EXPECT_DOUBLE_EQ(t.factorAt(1.75), 1.75);
    EXPECT_DOUBLE_EQ(t.factorAt(9.0), 0.5);
}

TEST(SphBoundaries, ParticlesLandOnAColliderAndLeaveThroughAnOpenTop)
{
    // A block falls onto a box collider (its top at 0.2537 m, an odd fraction of a cell); a
    // second block is shot up through the open top. After 1 s: no particle inside the collider
    // or below the floor, and none of the upward block left in the domain.
    const Scene scene = parseScene(R"({ "name": "sphcol",
        "domain": { "min": [0,0,0], "max": [1,1,0.5], "voxel_size": 0.05 },
        "time": { "fps": 24, "frames": 24 },
        "particle_level_set": { "enabled": false },
        "colliders": [ { "type": "box", "min": [0.2, -0.1, -0.1], "max": [0.8, 0.2537, 0.6] } ],
        "spray": { "coupling": "sph_only", "initial": [
            { "type": "box", "min": [0.3,0.5,0.1], "max": [0.6,0.7,0.4], "particles_per_cell": 8 },
            { "type": "points", "positions": [[0.1,0.8,0.25], [0.12,0.82,0.25], [0.9,0.85,0.2]],
              "velocity": [0, 12, 0] } ] } })",
                                   "/");
    Simulation sim(scene);
    const size_t start = sim.state().spray.size();
    for (int f = 0; f < scene.time.frames; ++f) sim.advanceFrame();
    const ParticleSet& p = sim.state().spray;
    EXPECT_EQ(p.size() + 3, start); // the three shot upward are gone, none of the block
    for (size_t i = 0; i < p.size(); ++i) {
        const openvdb::Vec3f& x = p.position[i];
        const bool overBox = x.x() > 0.2f && x.x() < 0.8f;
        if (overBox) EXPECT_GE(x.y(), 0.2537f - 1e-4f) << "particle " << p.id[i] << " in the collider";
        EXPECT_GE(x.y(), 0.0f);
    }
}

TEST(SphCache, FrameCarriesSprayPointsAndTheTargetedDensity)
{
    test::TempDir dir("sphcache");
    Scene scene = parseScene(sphScene(R"("initial": [ { "type": "box", "min": [0.3,0.3,0.3],
        "max": [0.7,0.7,0.7], "particles_per_cell": 8 } ])", R"({ "gravity": [0, 0, 0] })", 
        R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.05)", 1), "/");
    scene.output.channels = {"spray", "sph_density"};
    Simulation sim(scene);
    sim.advanceFrame();
    writeFrame(scene, sim.state(), dir.path.string());
    openvdb::io::File file(framePath(dir.path.string(), scene.name, cacheFrame(1)));
    file.open();
    auto density = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("sph_density"));
    ASSERT_TRUE(density);
    EXPECT_EQ(density->getGridClass(), openvdb::GRID_FOG_VOLUME);
    // W / n_t is 1 in the block's core (8 per cell at a target of 8).
    EXPECT_NEAR(density->getConstAccessor().getValue(density->transform().worldToIndexCellCentered(
                    openvdb::Vec3d(0.5, 0.5, 0.5))),
                1.0, 0.02);
    auto points = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("spray"));
    ASSERT_TRUE(points);
    EXPECT_EQ(openvdb::points::pointCount(points->tree()), sim.state().spray.size());
}

TEST(SphEstimate, CountsSeededAndEmittedParticlesAndRefusesAHugeSource)
{
    // 0.4^3 m at 2 cm and 8 per cell = 64 000 seeded; 1000/s for the first 0.5 s of a 1 s run.
    Scene scene = parseScene(sphScene(R"("initial": [ { "type": "box", "min": [0,0,0],
        "max": [0.4,0.4,0.4], "particles_per_cell": 8 } ],
        "sources": [ { "type": "box", "min": [0.5,0.5,0.5], "max": [0.6,0.6,0.6], "rate": 1000,
                       "end": 0.5 } ])",
                                      "", R"("min": [0,0,0], "max": [1,1,1], "voxel_size": 0.02)", 24),
                             "/");
    const CellEstimate e = estimateScene(scene);
    EXPECT_NEAR(e.sphParticles, 64000 + 500, 1.0);
    // A source of 1e10 particles/s is refused before any work, naming the memory limit.
    scene.spray.sources[0].rate = 1e10;
    try {
        checkLimits(estimateScene(scene), kDefaultMaxCells, 0);
        FAIL() << "accepted";
    } catch (const InputError& err) {
        EXPECT_NE(std::string(err.what()).find("scene: estimated"), std::string::npos) << err.what();
    }
}
