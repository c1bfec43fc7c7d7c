// SPDX-License-Identifier: Apache-2.0
/// Colliders from production assets: VDB grids in their own (rotated, scaled) transforms, moving
/// shapes whose velocity enters the Neumann condition, VDB file sequences, OBJ/PLY meshes (closed
/// and open).
#include "TestUtil.h"
#include <spindrift/Cache.h>
#include <spindrift/Run.h>

#include <spindrift/Assets.h>
#include <spindrift/Estimate.h>
#include <spindrift/Shapes.h>
#include <spindrift/Simulation.h>

#include "core/Colliders.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/MeshToVolume.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace spindrift;
using openvdb::Vec3d;

namespace {

/// The eight corners and six quads of an axis-aligned box, outward winding unless @a flip.
void boxMesh(const Vec3d& lo, const Vec3d& hi, std::vector<openvdb::Vec3s>& pts,
             std::vector<openvdb::Vec4I>& quads, bool flip = false)
{
    pts.clear();
    for (int i = 0; i < 8; ++i)
        pts.emplace_back(float(i & 1 ? hi[0] : lo[0]), float(i & 2 ? hi[1] : lo[1]),
                         float(i & 4 ? hi[2] : lo[2]));
    quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    if (flip)
        for (auto& q : quads) std::swap(q[1], q[3]);
}

std::string objText(const std::vector<openvdb::Vec3s>& pts, const std::vector<openvdb::Vec4I>& quads)
{
    std::string s;
    for (const auto& p : pts)
        s += "v " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
    for (const auto& q : quads)
        s += "f " + std::to_string(q[0] + 1) + " " + std::to_string(q[1] + 1) + " " +
             std::to_string(q[2] + 1) + " " + std::to_string(q[3] + 1) + "\n";
    return s;
}

/// A box level set written in a transform rotated 30 degrees about z, voxel 13 mm, offset.
std::string writeRotatedBoxVdb(const test::TempDir& dir, const Vec3d& lo, const Vec3d& hi,
                               const std::string& name = "rock.vdb")
{
    auto xform = openvdb::math::Transform::createLinearTransform(0.013);
    xform->postRotate(M_PI / 6, openvdb::math::Z_AXIS);
    xform->postTranslate(Vec3d(0.0031, -0.0017, 0.0043));
    std::vector<openvdb::Vec3s> pts;
    std::vector<openvdb::Vec4I> quads;
    boxMesh(lo, hi, pts, quads);
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, pts, quads, 3.0f);
    grid->setName("rock");
    const std::string path = (dir.path / name).string();
    openvdb::io::File(path).write({grid});
    return path;
}

/// Largest |phi - exact box distance| over the collider's band voxels within @a within (m) of
/// the surface whose nearest box point is at least @a margin (m) from the box's edges (edges
/// and corners are rounded by any resampling at the source's voxel size).
double worstBoxError(const openvdb::FloatGrid& phi, const Vec3d& lo, const Vec3d& hi,
                     double within, double margin = 0)
{
    const openvdb::BBoxd box(lo, hi);
    double worst = 0;
    for (auto it = phi.cbeginValueOn(); it; ++it) {
        const Vec3d p = phi.transform().indexToWorld(it.getCoord());
        int interior = 0;
        for (int a = 0; a < 3; ++a) {
            const double c = std::clamp(p[a], lo[a], hi[a]);
            if (c > lo[a] + margin && c < hi[a] - margin) ++interior;
        }
        if (interior < 2) continue; // near an edge of the box
        const double exact = boxSignedDistance(p, box);
        if (std::abs(exact) < within) worst = std::max(worst, std::abs(*it - exact));
    }
    return worst;
}

/// Liquid volume (m^3) below height @a y.
double volumeBelow(const SimState& s, double y)
{
    const double dx = s.voxelSize();
    double v = 0;
    auto acc = s.surface->getConstAccessor();
    const int jmax = int(std::floor((y - 0.0) / dx));
    for (int i = 0; i < s.cells.x(); ++i)
        for (int j = 0; j < std::min(jmax, s.cells.y()); ++j)
            for (int k = 0; k < s.cells.z(); ++k) {
                const float p = acc.getValue(openvdb::Coord(i, j, k));
                v += std::clamp(0.5 - p / dx, 0.0, 1.0) * dx * dx * dx;
            }
    return v;
}

} // namespace

TEST(Colliders, VdbInRotatedScaledTransformLoadsAtItsWorldPlace)
{
    openvdb::initialize();
    test::TempDir dir("rot");
    const Vec3d lo(0.1, 0.05, 0.12), hi(0.23, 0.19, 0.2);
    writeRotatedBoxVdb(dir, lo, hi);
    const Scene scene = parseScene(R"({ "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
        "colliders": [ { "type": "vdb", "file": "rock.vdb", "grid": "rock" } ] })",
                                   dir.path.string());
    const SimState s = makeInitialState(scene);
    ASSERT_TRUE(s.collider);
    // Resampled from 13 mm voxels in a rotated frame onto 20 mm cells: within a quarter cell of
    // the exact box distance near its faces (edges are rounded by a source voxel or so).
    EXPECT_LT(worstBoxError(*s.collider, lo, hi, 0.02, 0.03), 0.25 * 0.02);
    auto acc = s.collider->getConstAccessor();
    EXPECT_LT(acc.getValue(s.xform->worldToIndexCellCentered(0.5 * (lo + hi))), 0.0f);
    EXPECT_GT(acc.getValue(s.xform->worldToIndexCellCentered(Vec3d(0.29, 0.29, 0.29))), 0.0f);
}

TEST(Colliders, KeyframedPoseVelocityIsTheRateOfItsPositions)
{
    ShapeSpec shape;
    shape.motion.translate = {{0.0, 0.0, 0.0, 0.0}, {1.0, 0.3, 0.1, -0.2}, {2.0, 0.3, 0.5, -0.2}};
    shape.motion.rotate = {{0.0, 0, 0, 1, 0.0}, {2.0, 1, 1, 1, 120.0}};
    shape.motion.pivot = {0.1, 0.2, 0.3};
    const Vec3d x0(0.4, -0.1, 0.25);
    for (double t : {0.3, 1.4}) {
        const RigidPose p = rigidPoseAt(shape, t);
        const double h = 1e-5;
        const Vec3d fd = (rigidPoseAt(shape, t + h).apply(x0) - rigidPoseAt(shape, t - h).apply(x0)) / (2 * h);
        const Vec3d v = p.velocityAt(p.apply(x0));
        EXPECT_LT((v - fd).length(), 1e-6 * std::max(1.0, fd.length())) << "t = " << t;
        EXPECT_LT((p.applyInverse(p.apply(x0)) - x0).length(), 1e-12);
    }
    // Held beyond the last key: at rest, at the last key's pose.
    const RigidPose end = rigidPoseAt(shape, 5.0);
    EXPECT_EQ(end.linearVelocity.length(), 0.0);
    EXPECT_EQ(end.angularVelocity.length(), 0.0);
    EXPECT_NEAR(end.translation[1], 0.5, 1e-12);
}

TEST(Colliders, MovingPaddleDrivesTheLiquidAheadAtItsSpeed)
{
    // A channel full of liquid under a lid, open at its far end, no gravity: a paddle spanning
    // the cross-section moving at v must push every bit of liquid ahead of it at v (plug flow;
    // mass conservation leaves no other way). The paddle reaches back through the x- wall.
    // With volume control at its default (on): the volume it holds counts cells a collider cuts
    // by their sub-samples outside the solid; counted a whole cell at a time as the paddle's face
    // crossed cell centres, it saw a sawtooth loss and drove the liquid 33 % too fast here.
    const double v = 0.25;
    const Scene scene = parseScene(R"({ "name": "paddle",
        "domain": { "max": [0.96, 0.16, 0.08], "voxel_size": 0.02,
                    "boundary": { "x+": "open", "y+": "wall" } },
        "time": { "fps": 30, "frames": 4 },
        "physics": { "gravity": [0, 0, 0] },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.96, 0.16, 0.08] } ] },
        "particle_level_set": { "enabled": false },
        "colliders": [ { "type": "box", "min": [-0.2, -0.1, -0.1], "max": [0.14, 0.26, 0.18],
                         "velocity": [0.25, 0, 0] } ] })", ".");
    Simulation sim(scene);
    for (int f = 0; f < 4; ++f) sim.advanceFrame();
    const SimState& s = sim.state();
    // The paddle's front face is at x = 0.14 + v t; u_x on the liquid x-faces of the first
    // three cell columns ahead of it and of the channel's middle.
    const double dx = s.voxelSize(), front = 0.14 + v * s.time;
    auto vel = s.velocity->getConstAccessor();
    double worst = 0;
    int n = 0;
    openvdb::Coord where;
    const int i0 = int(std::ceil(front / dx + 0.5));
    for (int i : {i0, i0 + 1, i0 + 2, s.cells.x() / 2})
        for (int j = 0; j < s.cells.y(); ++j)
            for (int k = 0; k < s.cells.z(); ++k) {
                const double e = std::abs(vel.getValue(openvdb::Coord(i, j, k))[0] - v);
                if (e > worst) { worst = e; where = openvdb::Coord(i, j, k); }
                ++n;
            }
    EXPECT_LT(worst, 0.05 * v) << "over " << n << " faces; paddle front at x = " << front
                               << "; worst at " << where << "\n" << [&] {
                                      std::string t;
                                      for (int j = 0; j < s.cells.y(); ++j) {
                                          for (int k = 0; k < s.cells.z(); ++k)
                                              t += std::to_string(vel.getValue(openvdb::Coord(24, j, k))[0]).substr(0, 5) + " ";
                                          t += "\n";
                                      }
                                      return t;
                                  }();
}

TEST(Colliders, SequenceFloorHoldsAFallingDrop)
{
    openvdb::initialize();
    test::TempDir dir("seq");
    // A plate 1.5 cells thick, rising 1 mm a frame, written as plate.0001.vdb ... plate.0013.vdb
    // (file 1 at t = 0, the default start frame).
    for (int n = 1; n <= 13; ++n) {
        const double y = 0.08 + 0.001 * (n - 1);
        writeRotatedBoxVdb(dir, Vec3d(-0.1, y, -0.1), Vec3d(0.42, y + 0.03, 0.42),
                           "plate." + std::string(n < 10 ? "000" : "00") + std::to_string(n) + ".vdb");
    }
    const std::string text = R"({ "name": "drop",
        "domain": { "max": [0.32, 0.48, 0.32], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 12 },
        "liquid": { "initial": [ { "type": "sphere", "center": [0.16, 0.3, 0.16], "radius": 0.11 } ] },
        "colliders": [ { "type": "vdb", "file": "plate.$F4.vdb", "grid": "rock" } ] })";
    const Scene scene = parseScene(text, dir.path.string());
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    double leaked = 0;
    std::string volumes;
    for (int f = 0; f < 12; ++f) {
        const FrameStats st = sim.advanceFrame();
        leaked = std::max(leaked, volumeBelow(sim.state(), 0.08));
        double solid = 0;
        const double dx = 0.02;
        auto c = sim.state().collider->getConstAccessor();
        for (int i = 0; i < 16; ++i) for (int j = 0; j < 24; ++j) for (int k = 0; k < 16; ++k)
            solid += std::clamp(0.5 - c.getValue(openvdb::Coord(i, j, k)) / dx, 0.0, 1.0) * dx * dx * dx;
        volumes += std::to_string(liquidVolume(sim.state()) / v0).substr(0, 5) + "(" +
                   std::to_string(st.substeps) + "," + std::to_string(st.maxVelocity).substr(0, 5) +
                   ", solid " + std::to_string(solid / (0.32 * 0.32 * 0.03)).substr(0, 5) + ") ";
    }
    SCOPED_TRACE("volume / initial by frame: " + volumes);
    // The drop lands on the plate (it falls 8 cm) and none of it gets below; it spreads into a
    // pool under three cells deep that the plate lifts. (A pool thinner than a cell has no
    // liquid cell centres for the solid's push to act on: the rising plate would cover it.)
    EXPECT_LT(leaked, 0.01 * v0);
    EXPECT_GT(liquidVolume(sim.state()), 0.5 * v0);

    // A missing file is refused before the run, naming it.
    std::filesystem::remove(dir.path / "plate.0007.vdb");
    try {
        estimateScene(parseScene(text, dir.path.string()));
        FAIL() << "a missing sequence file was accepted";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("plate.0007.vdb"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("colliders[0].file"), std::string::npos) << e.what();
    }
}

TEST(OneClock, ColliderFileFAndCacheFrameFHoldTheSameInstant)
{
    // One clock for inputs and outputs (Houdini's): frame F is t = (F - 1) / fps. A plate rising
    // 5 mm a frame, written as plate.0001.vdb (t = 0) ... plate.0007.vdb; a run of 6 frames needs
    // exactly those 7 files, and the cache's frame F holds the plate of file F (a clock one frame
    // apart would put it a quarter of a cell off).
    openvdb::initialize();
    test::TempDir dir("clock");
    auto top = [](int file) { return 0.08 + 0.005 * (file - 1) + 0.03; };
    for (int n = 1; n <= 7; ++n)
        writeRotatedBoxVdb(dir, Vec3d(-0.1, top(n) - 0.03, -0.1), Vec3d(0.42, top(n), 0.42),
                           "plate.000" + std::to_string(n) + ".vdb");
    const Scene scene = parseScene(R"({ "name": "clock",
        "domain": { "max": [0.32, 0.48, 0.32], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 6 },
        "liquid": { "initial": [ { "type": "box", "min": [0, 0.2, 0], "max": [0.1, 0.3, 0.1] } ] },
        "colliders": [ { "type": "vdb", "file": "plate.$F4.vdb", "grid": "rock" } ],
        "output": { "dir": "cache", "channels": ["surface", "collider"] } })",
                                   dir.path.string());
    const RunResult r = runScene(scene, RunOptions());
    ASSERT_EQ(r.lastFrame, 7);
    const double dx = 0.02;
    for (int f = 1; f <= 7; ++f) {
        openvdb::io::File file(framePath(r.outDir, "clock", f));
        file.open();
        EXPECT_NEAR(file.getMetadata()->metaValue<double>("time"), (f - 1) / 24.0, 1e-9);
        auto solid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("collider"));
        file.close();
        // The plate's top along a column in the middle: the zero crossing from inside it.
        auto acc = solid->getConstAccessor();
        double y = -1;
        for (int j = 0; j + 1 < 24 && y < 0; ++j) {
            const float a = acc.getValue(openvdb::Coord(8, j, 8));
            const float b = acc.getValue(openvdb::Coord(8, j + 1, 8));
            if (a < 0 && b >= 0) y = (j + 0.5) * dx + dx * a / (a - b);
        }
        EXPECT_NEAR(y, top(f), 1e-3) << "cache frame " << f << " against plate." << f;
    }
}

TEST(Colliders, ClosedMeshBecomesASolidWhateverItsWinding)
{
    test::TempDir dir("mesh");
    const Vec3d lo(0.08, 0.06, 0.1), hi(0.22, 0.18, 0.24);
    std::vector<openvdb::Vec3s> pts;
    std::vector<openvdb::Vec4I> quads;
    for (bool flip : {false, true}) {
        boxMesh(lo, hi, pts, quads, flip);
        dir.write("box.obj", objText(pts, quads));
        const Scene scene = parseScene(R"({ "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
            "colliders": [ { "type": "mesh", "file": "box.obj" } ] })", dir.path.string());
        const SimState s = makeInitialState(scene);
        ASSERT_TRUE(s.collider);
        EXPECT_LT(worstBoxError(*s.collider, lo, hi, 0.02), 0.1 * 0.02) << "flipped " << flip;
        EXPECT_LT(s.collider->getConstAccessor().getValue(
                      s.xform->worldToIndexCellCentered(0.5 * (lo + hi))), 0.0f);
    }
}

TEST(Colliders, MeshFloorKeepsLiquidAbove)
{
    test::TempDir dir("meshfloor");
    std::vector<openvdb::Vec3s> pts;
    std::vector<openvdb::Vec4I> quads;
    boxMesh(Vec3d(-0.1, 0.08, -0.1), Vec3d(0.42, 0.11, 0.42), pts, quads);
    dir.write("floor.obj", objText(pts, quads));
    const Scene scene = parseScene(R"({ "name": "meshdrop",
        "domain": { "max": [0.32, 0.48, 0.32], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 10 },
        "liquid": { "initial": [ { "type": "sphere", "center": [0.16, 0.3, 0.16], "radius": 0.08 } ] },
        "colliders": [ { "type": "mesh", "file": "floor.obj" } ] })", dir.path.string());
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    double leaked = 0;
    for (int f = 0; f < 10; ++f) {
        sim.advanceFrame();
        leaked = std::max(leaked, volumeBelow(sim.state(), 0.08));
    }
    EXPECT_LT(leaked, 0.01 * v0);
    EXPECT_GT(liquidVolume(sim.state()), 0.5 * v0);
}

TEST(Colliders, OpenMeshIsAShellOrRefused)
{
    test::TempDir dir("open");
    // One square sheet at y = 0.16: no inside at all.
    dir.write("sheet.obj", "v 0.04 0.16 0.04\nv 0.28 0.16 0.04\nv 0.28 0.16 0.28\nv 0.04 0.16 0.28\n"
                           "f 1 2 3\nf 1 3 4\n");
    const Scene scene = parseScene(R"({ "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
        "colliders": [ { "type": "mesh", "file": "sheet.obj", "thickness": 0.03 } ] })",
                                   dir.path.string());
    const SimState s = makeInitialState(scene);
    ASSERT_TRUE(s.collider);
    auto acc = s.collider->getConstAccessor();
    // phi = d - h (h = 15 mm) at the cell centres half a cell (d = 1 cm) and a cell and a half
    // (3 cm) from the sheet on either side; the solid is the shell only: summing each cell's
    // fraction clamp(1/2 - phi/dx) gives the sheet's area times the thickness plus the half
    // cylinders of radius h around its rim.
    const auto at = [&](double y) {
        return acc.getValue(s.xform->worldToIndexCellCentered(Vec3d(0.17, y, 0.17)));
    };
    EXPECT_NEAR(at(0.15), -0.005, 0.002);
    EXPECT_NEAR(at(0.17), -0.005, 0.002);
    EXPECT_NEAR(at(0.19), 0.015, 0.003);
    EXPECT_NEAR(at(0.13), 0.015, 0.003);
    double solid = 0;
    const double dx = s.voxelSize();
    for (auto it = s.collider->cbeginValueOn(); it; ++it)
        solid += std::clamp(0.5 - *it / dx, 0.0, 1.0) * dx * dx * dx;
    const double shell = 0.24 * 0.24 * 0.03 + 4 * 0.24 * M_PI * 0.015 * 0.015 / 2;
    EXPECT_NEAR(solid, shell, 0.15 * shell);

    const Scene refuse = parseScene(R"({ "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
        "colliders": [ { "type": "mesh", "file": "sheet.obj", "open": "refuse" } ] })",
                                    dir.path.string());
    try {
        makeInitialState(refuse);
        FAIL() << "an open mesh was accepted with open: refuse";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("not closed"), std::string::npos) << e.what();
    }
}

TEST(Colliders, UnreadableMeshIsABadInputNamingTheFile)
{
    test::TempDir dir("badmesh");
    dir.write("junk.obj", "this is not a mesh\n");
    const Scene scene = parseScene(R"({ "domain": { "max": [0.32,0.32,0.32], "voxel_size": 0.02 },
        "colliders": [ { "type": "mesh", "file": "junk.obj" } ] })", dir.path.string());
    try {
        makeInitialState(scene);
        FAIL() << "a mesh without triangles was accepted";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("colliders[0].file"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("junk.obj"), std::string::npos) << e.what();
    }
}
