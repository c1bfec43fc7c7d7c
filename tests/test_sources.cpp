// SPDX-License-Identifier: Apache-2.0
/// Liquid sources and sinks against their analytic flux, and what the cache carries for
/// renderers: half-float grids, the surface mesh, points attributes and ids across frames.
#include "TestUtil.h"

#include <spindrift/Assets.h>
#include <spindrift/Cache.h>
#include <spindrift/Simulation.h>

#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

using namespace spindrift;
using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::Vec3f;
using openvdb::Vec3d;

namespace {

/// A square jet: a source box of 4 x 4 cells' cross-section (0.08 m)^2 at u = 1 m/s, no gravity;
/// its flux is Q = 6.4e-3 m^3/s. Its sides lie on faces, or with @a offset between them.
std::string jetScene(const std::string& sinks, int frames, double offset = 0)
{
    auto at = [&](double x) { return std::to_string(x + offset); };
    return R"({ "name": "jet",
      "domain": { "max": [0.64, 0.32, 0.32], "voxel_size": 0.02,
                  "boundary": { "x+": "open", "y+": "wall" } },
      "time": { "fps": 30, "frames": )" + std::to_string(frames) + R"( },
      "physics": { "gravity": [0, 0, 0] },
      "liquid": { "sources": [ { "type": "box", "min": [)" + at(0.04) + "," + at(0.12) + "," +
           at(0.12) + R"(], "max": [)" + at(0.12) + "," + at(0.2) + "," + at(0.2) + R"(],
                                 "velocity": [1, 0, 0] } ],
                  "sinks": )" + sinks + R"( } })";
}
constexpr double kJetFlux = 0.08 * 0.08 * 1.0;

} // namespace

TEST(Sources, BoxSourceAddsItsAnalyticFlux)
{
    const Scene scene = parseScene(jetScene("[]", 12), ".");
    Simulation sim(scene);
    std::map<int, double> volume;
    for (int f = 1; f <= 12; ++f) volume[f] = sim.advanceFrame().liquidVolume;
    // From frame 6 (0.2 s: volume control has returned the start-up deficit, the box's edges
    // rounded by the first advection, within 4 tau) to frame 12 (0.4 s: the jet's front is at
    // 0.52 m, short of the open side at x = 0.64 m). One step a frame moves the jet 1.6 cells
    // while the box refills each step, so single frames gain 0.55-1.4x the mean: six frames
    // average it (a three-frame window was up to 7 % off the mean).
    const double rate = (volume[12] - volume[6]) / (6.0 / 30.0);
    std::string trace;
    for (auto& [f, v] : volume) trace += std::to_string(v * 1e4).substr(0, 6) + " ";
    EXPECT_NEAR(rate, kJetFlux, 0.05 * kJetFlux) << trace;
}

TEST(Sources, JetLeavesAtTheSourceVelocityWithNoInflowAtItsBack)
{
    // A source's boundary faces are its own. One that set only the faces strictly inside it
    // left its back face to the projection, which made a sink there: the air beside the back
    // was drawn in at up to 0.47 m/s, and the jet ran at 1.046 m/s while it thinned (it
    // delivered 97 % of its flux, 94 % with 2-cell trace sub-steps). Sides on faces, and 0.35
    // cells off them (where no face lies on the surface: 0.51 m/s at the back with the faces
    // on the surface set, but not those of the cells it fills).
    for (const double offset : {0.0, 0.007}) {
        const Scene scene = parseScene(jetScene("[]", 10, offset), ".");
        Simulation sim(scene);
        for (int f = 1; f <= 10; ++f) sim.advanceFrame();
        const SimState& s = sim.state();
        auto phi = s.surface->getConstAccessor();
        auto vel = s.velocity->getConstAccessor();
        // The box fills cells x 2..5, y and z 6..9: from a cell behind it to four past its
        // front, two cells beside it on every side, liquid and air.
        double along = 0, across = 0;
        for (auto it = CoordBBox(Coord(1, 4, 4), Coord(9, 11, 11)).begin(); it; ++it) {
            const Coord c = *it;
            const Vec3f u = vel.getValue(c);
            if (phi.getValue(c) < 0 && phi.getValue(c.offsetBy(-1, 0, 0)) < 0)
                along = std::max(along, std::abs(u[0] - 1.0));
            across = std::max({across, double(std::abs(u[1])), double(std::abs(u[2]))});
        }
        // What is left is volume control's divergence, c dx a cell (c ~ 0.2 1/s): 0.004 m/s.
        EXPECT_LT(along, 0.01) << "offset " << offset << ", across " << across;
        EXPECT_LT(across, 0.01) << "offset " << offset << ", along " << along;
    }
}

TEST(Sinks, SinkInTheJetRemovesItsFlux)
{
    const Scene scene = parseScene(
        jetScene(R"([ { "type": "box", "min": [0.38, 0.06, 0.06], "max": [0.58, 0.26, 0.26] } ])", 24),
        ".");
    Simulation sim(scene);
    std::map<int, double> volume, target;
    for (int f = 1; f <= 24; ++f) {
        const FrameStats st = sim.advanceFrame();
        volume[f] = st.liquidVolume;
        target[f] = st.volumeTarget;
    }
    // The jet's front enters the sink at 0.27 s; from frame 18 (0.6 s) the blob it pushed in is
    // gone and volume control has settled: the liquid holds steady and the sink takes the
    // source's flux Q. What it removes is booked in the volume target (which grows by Q and
    // falls by the sink's removal). Measured: 99.2 % of Q, the liquid still gaining 1.3 % of Q
    // (and 99.1 % and 1.4 % with 2-cell trace sub-steps). (With volume control off the 4-cell
    // jet loses 12 % of its flux to the level set's dissipation on its 0.26 m way, and the sink
    // gets only the rest.)
    const double dt = 6.0 / 30.0;
    const double growth = (volume[24] - volume[18]) / dt;
    EXPECT_LT(std::abs(growth), 0.05 * kJetFlux) << "liquid growth " << growth << " m^3/s";
    const double removed = kJetFlux - (target[24] - target[18]) / dt;
    EXPECT_NEAR(removed, kJetFlux, 0.05 * kJetFlux);
}

TEST(Sinks, SinkRemovesTheLiquidInsideItAndBooksIt)
{
    // A still pool without gravity; a sink box inside it, active for the first substep only,
    // takes exactly the liquid in its shape, with the markers there, and the volume target
    // falls by the same amount (so volume control does not put it back).
    const Scene scene = parseScene(R"({ "name": "drain",
      "domain": { "max": [0.32, 0.32, 0.32], "voxel_size": 0.02 },
      "time": { "fps": 30, "frames": 2 },
      "physics": { "gravity": [0, 0, 0] },
      "liquid": { "initial": [ { "type": "box", "min": [0, 0, 0], "max": [0.32, 0.2, 0.32] } ],
                  "sinks": [ { "type": "box", "min": [0.1, 0.04, 0.1], "max": [0.22, 0.12, 0.22],
                               "end": 0.001 } ] } })", ".");
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    const FrameStats f1 = sim.advanceFrame();
    const FrameStats f2 = sim.advanceFrame();
    const double box = 0.12 * 0.08 * 0.12;
    // The level set rounds the hole's twelve edges (about dx^2 / 4 of section each: 4 % here).
    EXPECT_NEAR(v0 - f1.liquidVolume, box, 0.05 * box);
    EXPECT_NEAR(v0 - f1.volumeTarget, v0 - f1.liquidVolume, 1e-3 * box);
    EXPECT_NEAR(f2.liquidVolume, f1.liquidVolume, 0.03 * box); // the hole stays
    for (size_t i = 0; i < sim.state().particles.size(); ++i) {
        const auto& p = sim.state().particles.position[i];
        const bool inside = p[0] > 0.11 && p[0] < 0.21 && p[1] > 0.05 && p[1] < 0.11 &&
                            p[2] > 0.11 && p[2] < 0.21;
        ASSERT_FALSE(inside && isMarker(sim.state().particles.kind[i]) &&
                     sim.state().particles.kind[i] == ParticleKind::Negative)
            << "liquid marker left inside the sink at " << p;
    }
}

TEST(CacheOut, HalfFloatsApplyToVelocityNotTheSurface)
{
    test::TempDir dir("half");
    Scene scene = parseScene(test::tinyScene("half", 2), dir.path.string());
    scene.output.half = true;
    scene.output.dir = (dir.path / "cache").string();
    std::filesystem::create_directories(scene.output.dir);
    Simulation sim(scene);
    sim.advanceFrame();
    writeFrame(scene, sim.state(), scene.output.dir);
    openvdb::io::File file(framePath(scene.output.dir, "half", cacheFrame(1)));
    file.open();
    EXPECT_TRUE(file.readGridMetadata("vel")->saveFloatAsHalf());
    EXPECT_FALSE(file.readGridMetadata("surface")->saveFloatAsHalf());
    // Half floats keep 11 significant bits: the velocity read back is within 2^-10 relative.
    auto vel = openvdb::gridPtrCast<openvdb::Vec3fGrid>(file.readGrid("vel"));
    auto half = vel->getConstAccessor();
    scene.output.half = false;
    writeFrame(scene, sim.state(), scene.output.dir);
    openvdb::io::File full(framePath(scene.output.dir, "half", cacheFrame(1)));
    full.open();
    auto exact = openvdb::gridPtrCast<openvdb::Vec3fGrid>(full.readGrid("vel"));
    double worst = 0;
    for (auto it = exact->cbeginValueOn(); it; ++it)
        for (int a = 0; a < 3; ++a)
            worst = std::max(worst, double(std::abs(half.getValue(it.getCoord())[a] - (*it)[a])) /
                                        std::max(1e-3, double(std::abs((*it)[a]))));
    EXPECT_LT(worst, 1.0 / 1024);
}

TEST(CacheOut, PlyMeshIsClosedAndEnclosesTheLiquidVolume)
{
    test::TempDir dir("ply");
    Scene scene = parseScene(R"({ "name": "blob", "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
        "time": { "frames": 1 },
        "liquid": { "initial": [ { "type": "sphere", "center": [0.15, 0.17, 0.16], "radius": 0.12 } ] },
        "output": { "mesh": "ply" } })", dir.path.string());
    scene.output.dir = dir.path.string();
    SimState s = makeInitialState(scene);
    s.frame = 1;
    writeFrame(scene, s, dir.path.string());
    const std::string ply =
        meshFramePath(dir.path.string(), "blob", cacheFrame(s.frame), OutputSpec::Mesh::Ply);
    std::ifstream in(ply, std::ios::binary);
    std::string header;
    for (std::string line; std::getline(in, line) && line != "end_header";) header += line + "\n";
    EXPECT_NE(header.find("property float vx"), std::string::npos);
    ShapeSpec shape;
    shape.type = ShapeSpec::Type::Mesh;
    shape.file = ply;
    shape.jsonPath = "test";
    const MeshData mesh = readMesh(shape);
    EXPECT_TRUE(mesh.closed);
    // Divergence theorem: sum over triangles of det(a, b, c) / 6 is the enclosed volume, positive
    // for outward (counter-clockwise seen from outside) winding.
    double volume = 0;
    for (const auto& t : mesh.triangles) {
        const Vec3d a(mesh.points[t[0]]), b(mesh.points[t[1]]), c(mesh.points[t[2]]);
        volume += a.dot(b.cross(c)) / 6.0;
    }
    // Against the level set's own volume: the mesh is its zero iso-surface (marching cubes'
    // chords cut about 2 % off a 6-cell sphere).
    const double lsVolume = liquidVolume(s);
    EXPECT_NEAR(volume, lsVolume, 0.03 * lsVolume);
}

TEST(CacheOut, SprayPointsCarryAttributesAndIdsFollowTheirFlight)
{
    test::TempDir dir("ids");
    const Scene scene = parseScene(R"({ "name": "dam", "domain": { "max": [1.6, 0.8, 0.4],
        "voxel_size": 0.04, "boundary": {"y+": "open"} },
        "time": { "fps": 24, "frames": 14 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.4] } ] },
        "output": { "channels": ["surface", "spray"] } })", dir.path.string());
    Simulation sim(scene);
    const double dt = 1.0 / 24;
    std::map<int64_t, std::pair<openvdb::Vec3f, openvdb::Vec3f>> before;
    std::vector<double> errors;
    for (int f = 1; f <= 14; ++f) {
        sim.advanceFrame();
        writeFrame(scene, sim.state(), dir.path.string());
        openvdb::io::File file(framePath(dir.path.string(), "dam", cacheFrame(f)));
        file.open();
        auto grid = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("spray"));
        std::map<int64_t, std::pair<openvdb::Vec3f, openvdb::Vec3f>> now;
        for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
            for (const char* name : {"P", "v", "pscale", "id", "age"})
                ASSERT_TRUE(leaf->hasAttribute(name)) << name;
            openvdb::points::AttributeHandle<openvdb::Vec3f> P(leaf->constAttributeArray("P"));
            openvdb::points::AttributeHandle<openvdb::Vec3f> v(leaf->constAttributeArray("v"));
            openvdb::points::AttributeHandle<int64_t> id(leaf->constAttributeArray("id"));
            for (auto it = leaf->beginIndexOn(); it; ++it) {
                const Vec3d x = grid->transform().indexToWorld(it.getCoord().asVec3d() +
                                                               Vec3d(P.get(*it)));
                now[id.get(*it)] = {openvdb::Vec3f(x), v.get(*it)};
            }
        }
        for (const auto& [id, xv] : now) {
            auto old = before.find(id);
            if (old == before.end()) continue;
            // A ballistic flight: x1 = x0 + v0 dt + g dt^2 / 2 (free of walls for most).
            const openvdb::Vec3f predicted = old->second.first + old->second.second * float(dt) +
                                             openvdb::Vec3f(0, float(-9.81 * 0.5 * dt * dt), 0);
            errors.push_back((xv.first - predicted).length());
        }
        before = now;
    }
    ASSERT_GT(errors.size(), 20u) << "too little spray lived across frames to compare";
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    EXPECT_LT(errors[errors.size() / 2], 0.1 * 0.04);
}
