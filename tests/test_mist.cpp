// SPDX-License-Identifier: Apache-2.0
/// Mist (Losasso et al. 2008, Fig. 6): mist is shed only by fast spray, it relaxes toward the
/// air at its drag rate and moves with it, the spray drags the air along, the air's projection
/// leaves it divergence free, the checkpoint resumes it exactly, the cache carries it, a scene
/// without mist builds none of it, and the scene keys are checked.
#include "TestUtil.h"

#include <spindrift/Cache.h>
#include <spindrift/Simulation.h>

#include "core/MacSampler.h"
#include "mist/AirSim.h"

#include <openvdb/io/File.h>
#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>
#include <unordered_set>

using namespace spindrift;
using openvdb::Vec3d;

namespace {

constexpr double kDx = 0.05;

std::string num(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}
std::string vec(const Vec3d& v) { return "[" + num(v[0]) + "," + num(v[1]) + "," + num(v[2]) + "]"; }

/// SPH alone (no liquid, no gravity) in a 1.2 x 0.6 x 0.8 m tank of 5 cm cells; @a spray is the
/// body of "spray", @a mist the "mist" object ("" for none).
std::string mistScene(const std::string& spray, const std::string& mist, double fps, int frames,
                      const std::string& boundary = R"("y+": "wall")")
{
    return R"({ "name": "mist",
      "domain": { "min": [0,0,0], "max": [1.2,0.6,0.8], "voxel_size": )" + num(kDx) +
           R"(, "boundary": { )" + boundary + R"( } },
      "time": { "fps": )" + num(fps) + R"(, "frames": )" + std::to_string(frames) + R"( },
      "physics": { "gravity": [0, 0, 0] },
      "particle_level_set": { "enabled": false },
      "spray": { "coupling": "sph_only", )" + spray + " }" +
           (mist.empty() ? "" : R"(, "mist": )" + mist) + " }";
}

/// 27 SPH points 1.5 cells apart around @a centre (sparse: they fly ballistically), at @a v.
std::string cluster(const Vec3d& centre, const Vec3d& v)
{
    std::string pts;
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = -1; k <= 1; ++k)
                pts += (pts.empty() ? "" : ",") + vec(centre + 1.5 * kDx * Vec3d(i, j, k));
    return R"({ "type": "points", "positions": [)" + pts + R"(], "velocity": )" + vec(v) + " }";
}

const Vec3d kFastStart(0.175, 0.3, 0.2), kSlowStart(0.175, 0.3, 0.65);
constexpr double kClusterHalf = 1.5 * kDx;

/// A cluster at 6 m/s and one at 1 m/s, 0.45 m apart across the flight; default mist.
std::string clustersScene(int frames)
{
    return mistScene(R"("initial": [)" + cluster(kFastStart, Vec3d(6, 0, 0)) + "," +
                         cluster(kSlowStart, Vec3d(1, 0, 0)) + "]",
                     "{}", 24, frames);
}

/// A steady spray jet at 6 m/s along x through an open x+ side, 240 frames per second so each
/// frame is one substep (the jet's CFL step is 8 ms).
std::string jetScene(const std::string& mist, int frames)
{
    return mistScene(R"("sources": [ { "type": "box", "min": [0.05,0.25,0.35],
                                       "max": [0.15,0.35,0.45], "rate": 3000,
                                       "velocity": [6,0,0] } ])",
                     mist, 240, frames, R"("y+": "wall", "x+": "open")");
}

/// The jet after 0.4 s (96 substeps), with the mist as it was one substep before.
struct JetRun {
    Scene scene;
    SimState last;
    ParticleSet mistBefore;
    double dt = 0;
    int lastSubsteps = 0;
};
const JetRun& jetRun()
{
    static const JetRun run = [] {
        JetRun r;
        r.scene = parseScene(jetScene("{}", 96), "/");
        Simulation sim(r.scene);
        for (int f = 0; f < r.scene.time.frames; ++f) {
            r.mistBefore = sim.state().mist;
            const double t0 = sim.state().time;
            r.lastSubsteps = sim.advanceFrame().substeps;
            r.dt = sim.state().time - t0;
        }
        r.last = sim.state();
        return r;
    }();
    return run;
}

/// Largest |sum of face fluxes| (m/s: divergence times dxAir) over the air unknowns.
double maxFluxSum(const SimState& s, const openvdb::BoolTree& unknowns)
{
    auto u = s.air->getConstAccessor();
    double worst = 0;
    for (auto it = unknowns.cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        double sum = 0;
        for (int a = 0; a < 3; ++a) {
            openvdb::Coord hi = c;
            hi[a] += 1;
            sum += double(u.getValue(hi)[a]) - double(u.getValue(c)[a]);
        }
        worst = std::max(worst, std::abs(sum));
    }
    return worst;
}

double maxAirSpeed(const SimState& s)
{
    double m = 0;
    for (auto it = s.air->cbeginValueOn(); it; ++it)
        for (int a = 0; a < 3; ++a) m = std::max(m, double(std::abs((*it)[a])));
    return m;
}

std::string errorOf(const std::string& json)
{
    try {
        parseScene(json, "/base");
    } catch (const SceneError& e) {
        return e.what();
    }
    return "(no error)";
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Sourcing and motion

TEST(Mist, MistAppearsOnlyWhereSprayIsFast)
{
    const Scene scene = parseScene(clustersScene(3), "/");
    Simulation sim(scene);
    for (int f = 0; f < scene.time.frames; ++f) sim.advanceFrame();
    const SimState& s = sim.state();
    const double t = s.time;
    ASSERT_FALSE(s.mist.empty());
    // Only the 27 fast particles shed, 20 per second each; the carry keeps the total exact.
    EXPECT_NEAR(double(s.mist.size()), 20.0 * 27 * t, 1.0);

    // Mist is born within half a cell of a fast particle at its velocity and can only slow down
    // toward the (slower) air: it stays on the fast cluster's path. Two cells of margin.
    const double margin = 2 * kDx;
    const openvdb::BBoxd fastPath(kFastStart - Vec3d(kClusterHalf + margin),
                                  kFastStart + Vec3d(kClusterHalf + margin) + Vec3d(6 * t, 0, 0));
    const openvdb::BBoxd slowPath(kSlowStart - Vec3d(kClusterHalf + margin),
                                  kSlowStart + Vec3d(kClusterHalf + margin) + Vec3d(1 * t, 0, 0));
    std::unordered_set<int64_t> ids;
    for (size_t i = 0; i < s.mist.size(); ++i) {
        const Vec3d x(s.mist.position[i]);
        EXPECT_TRUE(fastPath.isInside(x)) << "mist " << s.mist.id[i] << " at " << x;
        EXPECT_FALSE(slowPath.isInside(x)) << "mist " << s.mist.id[i] << " at " << x;
        EXPECT_EQ(s.mist.kind[i], ParticleKind::Mist);
        EXPECT_FLOAT_EQ(s.mist.radius[i], float(0.25 * kDx));
        EXPECT_TRUE(ids.insert(s.mist.id[i]).second) << "duplicate id " << s.mist.id[i];
    }
}

TEST(Mist, MistMovesWithTheAir)
{
    const JetRun& r = jetRun();
    const SimState& s = r.last;
    ASSERT_EQ(r.lastSubsteps, 1);
    ASSERT_TRUE(s.air);
    ASSERT_GT(s.mist.size(), 200u);

    // Over the last substep each surviving particle relaxed toward the air at its position by
    // exactly exp(-particle_drag dt) (relaxation time 25 ms), then moved with its new velocity.
    const double k = r.scene.mist.particleDrag, decay = std::exp(-k * r.dt);
    std::unordered_map<int64_t, size_t> before;
    for (size_t j = 0; j < r.mistBefore.size(); ++j) before[r.mistBefore.id[j]] = j;
    MacSampler air(*s.air);
    size_t checked = 0, old = 0;
    double lag = 0, toSpray = 0;
    for (size_t i = 0; i < s.mist.size(); ++i) {
        const auto found = before.find(s.mist.id[i]);
        if (found == before.end()) continue; // born this substep
        const Vec3d x0(r.mistBefore.position[found->second]), v0(r.mistBefore.velocity[found->second]);
        const Vec3d x(s.mist.position[i]), v(s.mist.velocity[i]);
        const Vec3d u0(air(r.mistBefore.position[found->second]));
        const Vec3d expected = u0 + (v0 - u0) * decay;
        EXPECT_LT((v - expected).length(), 1e-4 + 1e-5 * v.length()) << "mist " << s.mist.id[i];
        EXPECT_LT((x - (x0 + r.dt * v)).length(), 1e-5) << "mist " << s.mist.id[i];
        ++checked;
        // Older than 8 relaxation times, a particle has forgotten the spray's velocity it was
        // born with (e^-8): what is left is the lag tau Du/Dt behind a changing air.
        if (s.mist.age[i] >= 8 / k) {
            const Vec3d u(air(s.mist.position[i]));
            lag += (v - u).length();
            toSpray += (Vec3d(6, 0, 0) - u).length();
            ++old;
        }
    }
    EXPECT_GT(checked, 200u);
    ASSERT_GT(old, 50u);
    // The lag is estimated at under a tenth of the gap between the spray and the air here; a
    // particle that kept the spray's velocity would show the whole gap.
    EXPECT_LT(lag / double(old), 0.25 * toSpray / double(old));

    // The air at the spray in the jet is dragged along the spray's direction.
    Vec3d mean(0.0);
    size_t n = 0;
    for (size_t i = 0; i < s.spray.size(); ++i) {
        const Vec3d x(s.spray.position[i]);
        if (x.x() < 0.3 || x.x() > 1.0) continue;
        mean += Vec3d(air(s.spray.position[i]));
        ++n;
    }
    ASSERT_GT(n, 100u);
    mean /= double(n);
    EXPECT_GT(mean.x(), 0.5) << mean;
    EXPECT_LT(std::abs(mean.y()), 0.25 * mean.x()) << mean;
    EXPECT_LT(std::abs(mean.z()), 0.25 * mean.x()) << mean;
    EXPECT_LT(mean.x(), 6.0) << mean; // never faster than what drags it
}

TEST(Mist, AirProjectionIsDivergenceFree)
{
    const JetRun& r = jetRun();
    SimState s = r.last; // fitAir gives the copy its own air grid; the run's stays as it was
    const mist::Settings st = mist::Settings::fromScene(r.scene);
    mist::Workspace ws;
    const mist::SprayView spray = mist::sprayView(s, st, r.dt);
    mist::fitAir(s, st, spray, ws);
    // A long step (the drag is exact for any dt), so the unprojected field is clearly divergent:
    // one 4 ms substep's drag changes the air by under 1 % of its speed.
    const double dt = 0.05;
    mist::dragAir(s, st, spray, ws, dt);
    mist::advectAir(s, ws, dt);
    ASSERT_GT(ws.unknowns->activeVoxelCount(), 50u);
    const double umax = maxAirSpeed(s);
    ASSERT_GT(umax, 0.5);
    const double before = maxFluxSum(s, *ws.unknowns);
    EXPECT_GT(before, 1e-2 * umax); // the drag and advection did leave something to project

    mist::projectAir(s, st, ws);
    EXPECT_TRUE(ws.converged) << ws.iterations << " iterations, residual " << ws.residual;
    // The solve stops at a relative residual of 1e-4 of its right-hand side (at most 6 umax).
    EXPECT_LT(maxFluxSum(s, *ws.unknowns), 1e-3 * umax);
    // No unknown lies in a solid, outside the domain, or was left out of the air grid's faces.
    for (auto it = ws.unknowns->cbeginValueOn(); it; ++it) {
        for (int a = 0; a < 3; ++a) {
            EXPECT_GE(it.getCoord()[a], 0);
            EXPECT_LT(it.getCoord()[a], ws.cells[a]);
            openvdb::Coord hi = it.getCoord();
            hi[a] += 1;
            EXPECT_TRUE(s.air->tree().isValueOn(hi));
        }
    }
}

TEST(Mist, MistOffCostsNothing)
{
    const Scene off = parseScene(jetScene("", 2), "/");
    EXPECT_FALSE(off.mist.enabled);
    EXPECT_FALSE(off.wantsChannel("mist"));
    Simulation sim(off);
    for (const std::string& n : sim.stageNames()) EXPECT_NE(n, "mist");
    sim.advanceFrame();
    sim.advanceFrame();
    EXPECT_FALSE(sim.state().air);
    EXPECT_TRUE(sim.state().mist.empty());

    const Scene on = parseScene(jetScene("{}", 2), "/");
    Simulation withMist(on);
    ASSERT_FALSE(withMist.stageNames().empty());
    EXPECT_EQ(withMist.stageNames().back(), "mist");
}

TEST(Mist, MistNeverChangesTheLiquidOrTheSpray)
{
    // A collapsing block of water under a spray jet at 5 m/s: the air feels both (drag from the
    // spray, the surface's drag, Neumann faces at the liquid's velocity), neither feels the air.
    const auto run = [](const std::string& mist) {
        Simulation sim(parseScene(R"({ "name": "oneway",
            "domain": { "min": [0,0,0], "max": [0.8,0.4,0.4], "voxel_size": 0.04,
                        "boundary": { "x+": "open" } },
            "time": { "fps": 24, "frames": 3 },
            "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.3,0.25,0.4] } ] },
            "particle_level_set": { "enabled": false },
            "spray": { "coupling": "sph_only",
                       "sources": [ { "type": "box", "min": [0.05,0.3,0.15], "max": [0.13,0.36,0.25],
                                      "rate": 1000, "velocity": [5,0,0] } ] } )" + mist + "}",
                                  "/"));
        for (int f = 0; f < 3; ++f) sim.advanceFrame();
        return sim.state();
    };
    const SimState plain = run(""), misty = run(R"(, "mist": {})");
    ASSERT_TRUE(misty.air);
    EXPECT_GT(misty.air->activeVoxelCount(), 0u);
    EXPECT_FALSE(misty.mist.empty());
    EXPECT_FALSE(plain.air);
    ASSERT_EQ(plain.surface->activeVoxelCount(), misty.surface->activeVoxelCount());
    auto phi = misty.surface->getConstAccessor();
    for (auto it = plain.surface->cbeginValueOn(); it; ++it)
        ASSERT_EQ(phi.getValue(it.getCoord()), *it) << it.getCoord();
    ASSERT_EQ(plain.velocity->activeVoxelCount(), misty.velocity->activeVoxelCount());
    auto u = misty.velocity->getConstAccessor();
    for (auto it = plain.velocity->cbeginValueOn(); it; ++it)
        ASSERT_EQ(u.getValue(it.getCoord()), *it) << it.getCoord();
    const ParticleSet &a = plain.spray, &b = misty.spray;
    ASSERT_GT(a.size(), 0u) << "no spray: nothing compared";
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.position, b.position);
    EXPECT_EQ(a.velocity, b.velocity);
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.kind, b.kind);
}

// ---------------------------------------------------------------------------------------------
// Cache and checkpoint

TEST(MistCache, CheckpointKeepsMistAndAirAndResumesIdentically)
{
    const Scene scene = parseScene(clustersScene(3), "/");
    Simulation sim(scene);
    sim.advanceFrame();
    sim.advanceFrame();
    const SimState& s = sim.state();
    ASSERT_FALSE(s.mist.empty());
    ASSERT_TRUE(s.air);
    ASSERT_GT(s.air->activeVoxelCount(), 0u);

    test::TempDir dir("mist_checkpoint");
    writeCheckpoint(scene, s, dir.path.string());
    SimState back = readCheckpoint(scene, dir.path.string());
    ASSERT_EQ(back.mist.size(), s.mist.size());
    EXPECT_EQ(back.mist.nextId, s.mist.nextId);
    EXPECT_EQ(back.mistCarry, s.mistCarry);
    for (size_t i = 0; i < s.mist.size(); ++i) { // both sorted by (leaf, id)
        ASSERT_EQ(back.mist.id[i], s.mist.id[i]);
        EXPECT_EQ(back.mist.position[i], s.mist.position[i]);
        EXPECT_EQ(back.mist.velocity[i], s.mist.velocity[i]);
        EXPECT_EQ(back.mist.age[i], s.mist.age[i]);
        EXPECT_EQ(back.mist.radius[i], s.mist.radius[i]);
        EXPECT_EQ(back.mist.kind[i], ParticleKind::Mist);
    }
    ASSERT_TRUE(back.air);
    EXPECT_EQ(back.air->transform(), s.air->transform());
    EXPECT_DOUBLE_EQ(back.air->voxelSize()[0], scene.mist.coarsening * kDx);
    EXPECT_EQ(back.air->activeVoxelCount(), s.air->activeVoxelCount());
    auto restored = back.air->getConstAccessor();
    for (auto it = s.air->cbeginValueOn(); it; ++it)
        EXPECT_EQ(restored.getValue(it.getCoord()), *it) << it.getCoord();

    // One more frame from each: the same mist (air momentum, carry and ids included).
    Simulation resumed(scene, std::move(back));
    sim.advanceFrame();
    resumed.advanceFrame();
    const ParticleSet& a = sim.state().mist;
    const ParticleSet& b = resumed.state().mist;
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.nextId, b.nextId);
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a.id[i], b.id[i]);
        EXPECT_LT((Vec3d(a.position[i]) - Vec3d(b.position[i])).length(), 1e-6) << a.id[i];
        EXPECT_LT((Vec3d(a.velocity[i]) - Vec3d(b.velocity[i])).length(), 1e-5) << a.id[i];
    }
}

TEST(MistCache, FrameCarriesMistPointsWithTheirAttributes)
{
    Scene scene = parseScene(clustersScene(1), "/");
    EXPECT_TRUE(scene.wantsChannel("mist")); // on by default with mist
    scene.output.channels = {"mist"};
    Simulation sim(scene);
    sim.advanceFrame();
    const ParticleSet& m = sim.state().mist;
    ASSERT_FALSE(m.empty());

    test::TempDir dir("mist_cache");
    writeFrame(scene, sim.state(), dir.path.string());
    openvdb::io::File file(framePath(dir.path.string(), scene.name, cacheFrame(1)));
    file.open();
    auto points = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("mist"));
    ASSERT_TRUE(points);
    EXPECT_EQ(openvdb::points::pointCount(points->tree()), m.size());
    auto leaf = points->tree().cbeginLeaf();
    ASSERT_TRUE(leaf);
    for (const char* attribute : {"P", "v", "pscale", "id", "age"})
        EXPECT_TRUE(leaf->hasAttribute(attribute)) << attribute;
}

// ---------------------------------------------------------------------------------------------
// Scene keys

TEST(MistScene, AbsentObjectIsOffAndAnObjectIsOnWithEveryDefault)
{
    const Scene off = parseScene("{}", "/");
    EXPECT_FALSE(off.mist.enabled);
    EXPECT_EQ(sceneToJson(off).find("\"mist\""), std::string::npos);

    const Scene on = parseScene(R"({"mist": {}})", "/");
    const MistSpec& m = on.mist;
    EXPECT_TRUE(m.enabled);
    EXPECT_EQ(m.coarsening, 2);
    EXPECT_EQ(m.sourceSpeed, 3.0);
    EXPECT_EQ(m.rate, 20.0);
    EXPECT_EQ(m.sprayDrag, 10.0);
    EXPECT_EQ(m.surfaceDrag, 5.0);
    EXPECT_EQ(m.particleDrag, 40.0);
    EXPECT_EQ(m.lifetime, 2.0);
    EXPECT_EQ(m.radius, 0.0);
    EXPECT_EQ(m.maxParticles, 2000000);
    EXPECT_EQ(on.output.channels, (std::vector<std::string>{"surface", "vel", "mist"}));

    EXPECT_FALSE(parseScene(R"({"mist": {"enabled": false}})", "/").mist.enabled);
    // Channels the scene lists are kept as given; "mist" is a known channel.
    EXPECT_EQ(parseScene(R"({"mist": {}, "output": {"channels": ["surface"]}})", "/").output.channels,
              (std::vector<std::string>{"surface"}));
    const std::vector<std::string>& known = knownChannels();
    EXPECT_NE(std::find(known.begin(), known.end(), "mist"), known.end());
}

TEST(MistScene, EveryKeySurvivesTheRoundTrip)
{
    const Scene s = parseScene(R"({"mist": {"coarsening": 3, "source_speed": 2.5, "rate": 7,
        "spray_drag": 4, "surface_drag": 0, "particle_drag": 12.5, "lifetime": 0.75,
        "radius": 0.002, "max_particles": 1234}})", "/work");
    const std::string text = sceneToJson(s);
    const Scene back = parseScene(text, "/elsewhere");
    EXPECT_EQ(back.mist.coarsening, 3);
    EXPECT_EQ(back.mist.sourceSpeed, 2.5);
    EXPECT_EQ(back.mist.rate, 7.0);
    EXPECT_EQ(back.mist.sprayDrag, 4.0);
    EXPECT_EQ(back.mist.surfaceDrag, 0.0);
    EXPECT_EQ(back.mist.particleDrag, 12.5);
    EXPECT_EQ(back.mist.lifetime, 0.75);
    EXPECT_EQ(back.mist.radius, 0.002);
    EXPECT_EQ(back.mist.maxParticles, 1234);
    EXPECT_EQ(back.output.channels, s.output.channels);
    EXPECT_EQ(sceneToJson(back), text);
}

TEST(MistScene, UnknownKeyAndBadValuesAreRefusedNamingTheKey)
{
    EXPECT_EQ(errorOf(R"({"mist": {"rates": 5}})"), R"(mist: unknown key "rates")");
    EXPECT_EQ(errorOf(R"({"mist": true})"), "mist: expected an object, got true");
    EXPECT_EQ(errorOf(R"({"mist": {"coarsening": 0}})"), "mist.coarsening: must be >= 1, got 0");
    EXPECT_EQ(errorOf(R"({"mist": {"coarsening": 1.5}})"),
              "mist.coarsening: expected an integer, got 1.5");
    EXPECT_EQ(errorOf(R"({"mist": {"source_speed": 0}})"), "mist.source_speed: must be > 0, got 0");
    EXPECT_EQ(errorOf(R"({"mist": {"rate": -1}})"), "mist.rate: must be >= 0, got -1");
    EXPECT_EQ(errorOf(R"({"mist": {"particle_drag": 0}})"),
              "mist.particle_drag: must be > 0, got 0");
    EXPECT_EQ(errorOf(R"({"mist": {"lifetime": -2}})"), "mist.lifetime: must be > 0, got -2");
    EXPECT_EQ(errorOf(R"({"mist": {"max_particles": -1}})"),
              "mist.max_particles: must be >= 0, got -1");
    EXPECT_EQ(errorOf(R"({"mist": {"enabled": 1}})"), "mist.enabled: expected true or false, got 1");
}
