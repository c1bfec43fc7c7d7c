// SPDX-License-Identifier: Apache-2.0
/// Coupling of SPH spray with the level-set liquid (Losasso et al. 2008, section V): one-way
/// leaves the liquid bitwise alone and equals the post-process over its cache; two-way rest,
/// momentum hand-over and volume; conversion of dense spray; foam.
#include "TestUtil.h"

#include <spindrift/Cache.h>
#include <spindrift/Run.h>
#include <spindrift/Simulation.h>
#include <spindrift/SprayPost.h>

#include "io/PointsIO.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/Interpolation.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

using namespace spindrift;
using openvdb::Vec3f;

namespace {

/// The default dam break at 4 cm cells (40 x 20 x 10), with @a spray as the spray section.
std::string damBreak(const std::string& spray, int frames, const std::string& extra = "")
{
    return R"({ "name": "dam", "domain": { "min": [0,0,0], "max": [1.6,0.8,0.4],
      "voxel_size": 0.04, "boundary": {"y+": "open"} },
      "time": { "fps": 24, "frames": )" + std::to_string(frames) + R"(, "max_substeps": 20 },
      "physics": { "gravity": [0, -9.81, 0] },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.4] } ] },
      "spray": )" + spray + extra + R"(,
      "output": { "channels": ["surface", "vel_mac", "spray", "foam"] } })";
}

template<typename TreeT>
bool sameTree(const TreeT& a, const TreeT& b)
{
    if (a.activeVoxelCount() != b.activeVoxelCount() || a.leafCount() != b.leafCount()) return false;
    openvdb::tree::ValueAccessor<const TreeT> acc(b);
    for (auto it = a.cbeginValueOn(); it; ++it) {
        if (!acc.isValueOn(it.getCoord())) return false;
        if (std::memcmp(&*it, &acc.getValue(it.getCoord()), sizeof(*it)) != 0) return false;
    }
    return true;
}

double rho() { return 1000.0; }

/// Horizontal momentum (kg m/s) of the liquid (x faces weighted by their liquid fraction
/// clamp(1/2 - phi_f / dx, 0, 1), phi_f the mean of their two cells, as liquidVolume weighs
/// cells) and of the SPH particles (m_p = rho dx^3 / n_t each).
double momentumX(const SimState& s, double nt)
{
    const double dx = s.voxelSize(), cell = rho() * dx * dx * dx;
    double liquid = 0;
    auto phi = s.surface->getConstAccessor();
    for (auto it = s.velocity->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        if (!s.inDomain(c) || c.x() == 0) continue;
        const double f = 0.5 * (phi.getValue(c) + phi.getValue(c.offsetBy(-1, 0, 0)));
        liquid += cell * std::clamp(0.5 - f / dx, 0.0, 1.0) * (*it)[0];
    }
    double spray = 0;
    for (const openvdb::Vec3f& v : s.spray.velocity) spray += cell / nt * v[0];
    return liquid + spray;
}

size_t sprayCount(const SimState& s) { return s.spray.size(); }

} // namespace

TEST(OneWayCoupling, LeavesTheLiquidBitwiseEqualToTheUncoupledRun)
{
    const Scene off = parseScene(damBreak(R"({"coupling": "off"})", 10), "/");
    const Scene one = parseScene(damBreak(R"({"coupling": "one_way", "surface_emission": {"speed": 1.0}})", 10), "/");
    Simulation a(off), b(one);
    size_t sprayed = 0;
    for (int f = 1; f <= 10; ++f) {
        const FrameStats fa = a.advanceFrame(), fb = b.advanceFrame();
        ASSERT_EQ(fa.substeps, fb.substeps) << "frame " << f;
        ASSERT_TRUE(sameTree(a.state().surface->tree(), b.state().surface->tree())) << "frame " << f;
        ASSERT_TRUE(sameTree(a.state().velocity->tree(), b.state().velocity->tree())) << "frame " << f;
        ASSERT_EQ(a.state().particles.position, b.state().particles.position) << "frame " << f;
        sprayed = std::max(sprayed, b.state().spray.size());
    }
    // The coupling did something: removed markers and the fast surface seeded spray.
    EXPECT_GT(sprayed, 100u);
    EXPECT_EQ(b.stageNames().back(), "oneWaySpray");
}

TEST(OneWayCoupling, PostProcessOverTheCacheGivesTheInRunSpray)
{
    test::TempDir dir("spraypost");
    // No marker removal: the in-run spray is seeded only from the surface, as the post-process.
    const std::string text = damBreak(
        R"({"coupling": "one_way", "surface_emission": {"speed": 1.0}})", 8,
        R"(, "particle_level_set": {"removed_particles": false})");
    const Scene scene = parseScene(text, dir.path.string());
    RunOptions run;
    run.outDir = (dir.path / "cache").string();
    runScene(scene, run);
    SprayPostOptions post;
    post.cacheDir = run.outDir;
    post.outDir = (dir.path / "post").string();
    const SprayPostResult r = runSprayPost(scene, post);
    ASSERT_EQ(r.frames, cacheFrame(8)); // the start and the 8 frames simulated
    auto read = [](const std::string& path, const char* grid) {
        openvdb::io::File file(path);
        file.open(false);
        auto g = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid(grid));
        file.close();
        std::vector<uint8_t> keepKind;
        ParticleSet p = fromPointsGrid(*g);
        std::map<int64_t, Vec3f> byId;
        for (size_t i = 0; i < p.size(); ++i) byId[p.id[i]] = p.position[i];
        return byId;
    };
    size_t compared = 0;
    for (int f = 1; f <= cacheFrame(8); ++f) {
        const auto inRun = read(framePath(run.outDir, scene.name, f), "spray");
        const auto postRun = read(sprayFramePath(post.outDir, scene.name, f), "spray");
        ASSERT_EQ(inRun.size(), postRun.size()) << "frame " << f;
        for (const auto& [id, x] : inRun) {
            auto it = postRun.find(id);
            ASSERT_NE(it, postRun.end()) << "frame " << f << " id " << id;
            EXPECT_LT((it->second - x).length(), 1e-5f) << "frame " << f << " id " << id;
            ++compared;
        }
    }
    EXPECT_GT(compared, 100u);
}

TEST(OneWayCoupling, PostProcessRefusesAMissingCacheWithTheFolderNamed)
{
    test::TempDir dir("spraypost_missing");
    const Scene scene = parseScene(damBreak(R"({"coupling": "off"})", 2), "/");
    SprayPostOptions post;
    post.cacheDir = (dir.path / "nothing").string();
    try {
        runSprayPost(scene, post);
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(post.cacheDir), std::string::npos) << e.what();
    }
}

namespace {

/// A closed 0.6 x 0.6 x 0.3 m tank of 5 cm cells with a pool 0.2 m deep.
std::string poolScene(const std::string& spray, int frames, const std::string& domain =
                      R"("min": [0,0,0], "max": [0.6,0.6,0.3])")
{
    return R"({ "name": "pool", "domain": { )" + domain + R"(, "voxel_size": 0.05,
      "boundary": {"y+": "wall"} },
      "time": { "fps": 24, "frames": )" + std::to_string(frames) + R"( },
      "physics": { "gravity": [0, -9.81, 0] },
      "liquid": { "initial": [ { "type": "box", "min": [-1,-1,-1], "max": [9,0.2,9] } ],
                  "volume_control": {"enabled": false} },
      "spray": )" + spray + "}";
}

} // namespace

/// A layer of spray 3 cells thick over the whole pool (a narrower block would be a column of
/// water on water, which spreads). Density targeting with expansion only holds the layer's top,
/// where cells are half full, at zero divergence; PIC (flip_ratio 0) keeps the particles' own
/// noise out: with FLIP the particles keep the noise FLIP preserves, move at up to 0.6 m/s and
/// the layer settles 3.7 cm (three quarters of a cell) in 1 s (measured).
TEST(TwoWayCoupling, SprayAtItsTargetDensityRestsOnThePool)
{
    const Scene scene = parseScene(poolScene(R"({"coupling": "two_way", "conversion": false,
        "target_particles_per_cell": 8, "density_targeting": true, "expansion_only": true, "flip_ratio": 0,
        "initial": [{"type": "box", "min": [0, 0.2, 0], "max": [0.6, 0.35, 0.3],
                     "particles_per_cell": 8}]})", 24), "/");
    Simulation sim(scene);
    auto heights = [](const SimState& s) {
        std::vector<float> y;
        for (const openvdb::Vec3f& x : s.spray.position) y.push_back(x[1]);
        std::sort(y.begin(), y.end());
        return y;
    };
    const auto y0 = heights(sim.state());
    ASSERT_GT(y0.size(), 500u);
    for (int f = 0; f < 24; ++f) sim.advanceFrame();
    const auto y1 = heights(sim.state());
    double speed = 0;
    for (const openvdb::Vec3f& v : sim.state().spray.velocity) speed = std::max(speed, double(v.length()));
    EXPECT_LT(speed, 1e-2);
    ASSERT_GT(y1.size(), y0.size() / 2);
    EXPECT_NEAR(y1[y1.size() / 2], y0[y0.size() / 2], 0.05);
}

TEST(TwoWayCoupling, ABlobThrownIntoAStillPoolHandsOverItsHorizontalMomentum)
{
    const Scene scene = parseScene(poolScene(R"({"coupling": "two_way", "conversion": false,
        "target_particles_per_cell": 8, "initial": [{"type": "sphere", "center": [0.6, 0.32, 0.15], "radius": 0.08,
                     "particles_per_cell": 8, "velocity": [2, 0, 0]}]})", 12,
        R"("min": [0,0,0], "max": [2.4,0.6,0.3])"), "/");
    Simulation sim(scene);
    const double p0 = momentumX(sim.state(), 8);
    const size_t n0 = sprayCount(sim.state());
    ASSERT_GT(p0, 0.0);
    for (int f = 0; f < 12; ++f) sim.advanceFrame();
    const double p1 = momentumX(sim.state(), 8);
    // Most of the blob has reached the liquid: the hand-over happened.
    EXPECT_LT(sprayCount(sim.state()), n0 / 2);
    EXPECT_NEAR(p1 / p0, 1.0, 0.05) << "p0 " << p0 << " p1 " << p1;
}

TEST(TwoWayCoupling, ConvertingADenseBlobKeepsTheVolume)
{
    const Scene scene = parseScene(R"({ "name": "blob", "domain": { "min": [0,0,0],
        "max": [0.8,0.8,0.8], "voxel_size": 0.05, "boundary": {"y+": "wall"} },
      "time": { "fps": 24, "frames": 2 }, "physics": { "gravity": [0, 0, 0] },
      "liquid": { "initial": [ { "type": "box", "min": [-1,-1,-1], "max": [9,0.1,9] } ],
                  "volume_control": {"enabled": false} },
      "spray": {"coupling": "two_way", "conversion": true, "target_particles_per_cell": 8,
        "initial": [{"type": "box", "min": [0.2, 0.3, 0.2], "max": [0.6, 0.6, 0.6],
                     "particles_per_cell": 8}]} })", "/");
    Simulation sim(scene);
    const double dx3 = 0.05 * 0.05 * 0.05;
    auto total = [&](const SimState& s) {
        return liquidVolume(s) + double(sprayCount(s)) * dx3 / 8;
    };
    const double v0 = total(sim.state()), spray0 = double(sprayCount(sim.state()));
    sim.advanceFrame();
    const double v1 = total(sim.state());
    // Most of the blob became liquid, and the total volume held.
    EXPECT_LT(double(sprayCount(sim.state())), 0.5 * spray0);
    EXPECT_NEAR(v1 / v0, 1.0, 0.05) << "v0 " << v0 << " v1 " << v1;
}

TEST(TwoWayCoupling, SphParticlesLiveApartFromTheMarkersWithIdsUniqueOverBoth)
{
    // The dam break throws spray (removed negatives) that falls back and rejoins: every frame the
    // markers' set holds no SPH particle, the SPH set nothing else, and no id is in both.
    const Scene scene = parseScene(damBreak(R"({"coupling": "two_way"})", 14), "/");
    Simulation sim(scene);
    size_t most = 0;
    for (int f = 0; f < 14; ++f) {
        sim.advanceFrame();
        const SimState& s = sim.state();
        EXPECT_EQ(s.particles.count(ParticleKind::Spray), 0u) << "frame " << f + 1;
        EXPECT_EQ(s.spray.count(ParticleKind::Spray), s.spray.size()) << "frame " << f + 1;
        std::set<int64_t> ids(s.particles.id.begin(), s.particles.id.end());
        ASSERT_EQ(ids.size(), s.particles.size());
        for (int64_t id : s.spray.id) ASSERT_TRUE(ids.insert(id).second) << "id " << id << " twice";
        most = std::max(most, s.spray.size());
    }
    EXPECT_GT(most, 0u) << "no spray: nothing was checked";
}

TEST(TwoWayCoupling, ACheckpointWithSprayAmongTheMarkersResumesWithItsOwnSet)
{
    // Checkpoints written before the SPH particles had their own set kept them in `particles`.
    const Scene scene = parseScene(damBreak(R"({"coupling": "two_way"})", 2), "/");
    SimState old = makeInitialState(scene);
    const size_t markers = old.particles.size();
    ASSERT_GT(markers, 0u);
    std::set<int64_t> sprayIds;
    for (const Vec3f& x : {Vec3f(0.5f, 0.6f, 0.2f), Vec3f(0.9f, 0.5f, 0.1f)}) {
        old.particles.add(x, Vec3f(1, 0, 0), 0.01f, ParticleKind::Spray);
        sprayIds.insert(old.particles.id.back());
    }
    old.particles.sortByLeaf(*old.xform);
    Simulation sim(scene, std::move(old));
    const SimState& s = sim.state();
    EXPECT_EQ(s.particles.size(), markers);
    EXPECT_EQ(s.particles.count(ParticleKind::Spray), 0u);
    EXPECT_EQ(std::set<int64_t>(s.spray.id.begin(), s.spray.id.end()), sprayIds);
    EXPECT_EQ(sim.advanceFrame().sprayParticles, s.spray.size());
}

TEST(Foam, IdsPersistAndFoamStaysOnTheSurface)
{
    const Scene scene = parseScene(damBreak(R"({"coupling": "one_way"})", 24), "/");
    Simulation sim(scene);
    std::map<int64_t, float> lastAge;
    size_t seen = 0, persisted = 0;
    for (int f = 1; f <= 24; ++f) {
        sim.advanceFrame();
        const SimState& s = sim.state();
        const ParticleSet& foam = s.foam;
        auto phi = s.surface->getConstAccessor();
        std::map<int64_t, float> age;
        for (size_t i = 0; i < foam.size(); ++i) {
            ASSERT_EQ(foam.kind[i], ParticleKind::Foam);
            const float d = openvdb::tools::BoxSampler::sample(
                phi, s.xform->worldToIndex(openvdb::Vec3d(foam.position[i])));
            EXPECT_GT(d, -s.voxelSize()) << "foam " << foam.id[i] << " frame " << f;
            age[foam.id[i]] = foam.age[i];
            auto it = lastAge.find(foam.id[i]);
            if (it != lastAge.end()) {
                EXPECT_NEAR(foam.age[i] - it->second, 1.0 / 24, 1e-4);
                ++persisted;
            }
            EXPECT_LE(foam.age[i], 2.0f + 1e-4f);
        }
        seen += foam.size();
        lastAge = age;
    }
    EXPECT_GT(seen, 0u);
    EXPECT_GT(persisted, 0u);
}

namespace {

/// A sheet 1.5 cells thick falling 0.3 m onto a block (4 cm cells), volume control off.
std::string sheetScene(const std::string& spray)
{
    return R"({ "name": "sheet", "domain": { "min": [0,0,0], "max": [0.8,0.6,0.4],
      "voxel_size": 0.04, "boundary": {"y+": "open"} },
      "time": { "fps": 24, "frames": 24 }, "physics": { "gravity": [0, -9.81, 0] },
      "liquid": { "initial": [ { "type": "box", "min": [0.2, 0.44, 0], "max": [0.6, 0.5, 0.4] } ],
                  "volume_control": {"enabled": false} },
      "colliders": [ { "type": "box", "min": [0.3, -1, -1], "max": [0.5, 0.16, 9] } ],
      "spray": )" + spray + "}";
}

/// |V / V(0) - 1| of liquid (+ spray when @a withSpray) after 1 s, and the largest on the way.
std::pair<double, double> volumeChange(const Scene& scene, bool withSpray)
{
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    double worst = 0, last = 0;
    for (int f = 0; f < scene.time.frames; ++f) {
        const FrameStats st = sim.advanceFrame();
        last = std::abs((st.liquidVolume + (withSpray ? st.sprayVolume : 0.0)) / v0 - 1);
        worst = std::max(worst, last);
    }
    return {last, worst};
}

} // namespace

/// The sheet breaks up on the block: the level set alone loses all of it within 1 s. With
/// two-way coupling the removed markers carry it as spray. The sum swings while the sheet
/// breaks up on the block (the sheet is 1.5 cells thick, and its first measure is 6 % below
/// its box): measured 16.3 % at most on the way and 12.0 % off the first measure at 1 s.
/// Bounded at 25 % on the way and 15 % at 1 s, against the level set's 99 % alone.
TEST(TwoWayCoupling, SprayCarriesTheVolumeAThinSheetLosesOnImpact)
{
    const auto alone = volumeChange(parseScene(sheetScene(R"({"coupling": "off"})"), "/"), false);
    const auto coupled =
        volumeChange(parseScene(sheetScene(R"({"coupling": "two_way"})"), "/"), true);
    std::printf("thin sheet onto a block: after 1 s the level set alone has changed volume by "
                "%.1f %%, level set + spray (two-way) by %.1f %% (largest on the way %.1f %%)\n",
                100 * alone.first, 100 * coupled.first, 100 * coupled.second);
    EXPECT_GT(alone.first, 0.5);
    EXPECT_LT(coupled.first, 0.15);
    EXPECT_LT(coupled.second, 0.25);
}

TEST(CouplingScenes, FigureScenesLoadTheirCollidersAndRunAFrameWithLiquidFromTheirSources)
{
    for (const char* name : {"fig3_glass", "fig4_bowl", "fig4_bowl_levelset", "fig5_sources"}) {
        Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/" + name + ".json");
        scene.time.frames = 1;
        Simulation sim(scene);
        const double before = liquidVolume(sim.state());
        const FrameStats st = sim.advanceFrame();
        // Each pours from a liquid source: one frame adds its flux (at least half of it: the
        // stream is still forming).
        const LiquidSourceSpec& src = scene.liquid.sources.at(0);
        const auto& s = src.shape;
        const double area = (s.max[0] - s.min[0]) * (s.max[2] - s.min[2]);
        const double volume = (s.max[0] - s.min[0]) * (s.max[1] - s.min[1]) * (s.max[2] - s.min[2]);
        EXPECT_GT(st.liquidVolume - before, 0.5 * volume) << name << " area " << area;
        if (!scene.colliders.empty()) EXPECT_TRUE(sim.state().collider) << name;
    }
}

namespace {

/// The issue's case: a block of spray at its target density (8 a cell) on a 0.4 x 0.2 x 0.2 m
/// pool in a closed 0.4 x 0.4 x 0.2 m tank at 2 cm, defaults otherwise (volume control on).
Scene sprayOnAPool(const std::string& coupling)
{
    return parseScene(R"({ "name": "block",
      "domain": { "min": [0,0,0], "max": [0.4,0.4,0.2], "voxel_size": 0.02,
                  "boundary": {"y+": "wall"} },
      "time": { "fps": 24, "frames": 24 },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.2,0.2] } ] },
      "spray": { "coupling": ")" + coupling + R"(", "conversion": true,
                 "target_particles_per_cell": 8,
                 "initial": [ { "type": "box", "min": [0.1,0.2,0.05], "max": [0.3,0.3,0.15],
                                "particles_per_cell": 8 } ] } })",
                      "/");
}

} // namespace

/// Volume control holds liquid + spray in two-way coupling: the block converts in the first
/// frame, and removal and reincorporation go on as it spreads. Before, the target ignored the
/// spray and the total fell 10 % in 5 frames (the converted spray taken away again). Now the
/// total is off what was placed by just what the liquid is off its target (volume control
/// returning the level set's own loss over its time constant, 0.05 s: measured -3.8 % to
/// +6.8 % as the pool sloshes); the spray's exchanges with the liquid add nothing to it.
TEST(TwoWayCoupling, VolumeControlHoldsLiquidPlusSprayThroughConversionAndRemoval)
{
    const Scene scene = sprayOnAPool("two_way");
    const double placed = 0.4 * 0.2 * 0.2 + 0.2 * 0.1 * 0.1; // pool + block at n_t
    Simulation sim(scene);
    double worst = 0, sum = 0;
    for (int f = 0; f < scene.time.frames; ++f) {
        const FrameStats s = sim.advanceFrame();
        const double off = s.liquidVolume + s.sprayVolume - placed;
        if (f == 0) EXPECT_NEAR(off / placed, 0.0, 0.01) << "the conversion frame";
        EXPECT_NEAR(off, s.liquidVolume - s.volumeTarget, 0.01 * placed) << "frame " << f + 1;
        worst = std::max(worst, std::abs(off / placed));
        sum += off / placed;
    }
    EXPECT_LT(worst, 0.1);
    EXPECT_LT(std::abs(sum / scene.time.frames), 0.01) << "the mean over the run";
}

/// One-way spray is an extra: volume control holds the liquid to its own volume, whatever the
/// spray does (a drop splashing into the pool of the case above makes it).
TEST(OneWayCoupling, VolumeControlHoldsTheLiquidAlone)
{
    const Scene scene = parseScene(R"({ "name": "splash",
      "domain": { "min": [0,0,0], "max": [0.4,0.4,0.2], "voxel_size": 0.02,
                  "boundary": {"y+": "wall"} },
      "time": { "fps": 24, "frames": 12 },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.2,0.2] },
                               { "type": "sphere", "center": [0.2,0.32,0.1], "radius": 0.05 } ] },
      "spray": { "coupling": "one_way" } })",
                                   "/");
    Simulation sim(scene);
    const double target = sim.state().volumeTarget;
    FrameStats s;
    for (int f = 0; f < scene.time.frames; ++f) {
        s = sim.advanceFrame();
        EXPECT_EQ(s.volumeTarget, target) << "frame " << f + 1;
    }
    EXPECT_GT(s.sprayParticles, 0u) << "no spray: the case tests nothing";
}

/// fig3_glass as shipped (two-way, conversion on): a 0.08 x 0.06 m source pours at 1.2 m/s for
/// 1.2 s from a 6 cm deep box, 0.0072 m^3. The run ends with liquid + spray at what was poured;
/// before, volume control made back the liquid that became spray and the total ended at +48 %.
/// Within 5 %: volume control returns the liquid's loss with a lag, and from frame 32 on, as the
/// spray converts and rejoins, the total swings between -7.4 % and +0.6 % of what was poured
/// (every fourth frame; -2.8 % at the last): where the last frame falls in that swing is chance.
TEST(CouplingScenes, TheGlassEndsWithLiquidPlusSprayAtWhatWasPoured)
{
    Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/fig3_glass.json");
    Simulation sim(scene);
    const double poured = 0.08 * 0.06 * (1.2 * 1.2 + 0.06);
    FrameStats s;
    for (int f = 0; f < scene.time.frames; ++f) s = sim.advanceFrame();
    ASSERT_GT(s.sprayVolume, 0.1 * poured) << "the glass makes spray: the case tests nothing";
    EXPECT_NEAR((s.liquidVolume + s.sprayVolume) / poured, 1.0, 0.05);
}
