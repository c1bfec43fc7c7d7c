// SPDX-License-Identifier: Apache-2.0
/// The cached `surface` is a closed level set that a signed-distance consumer can trust: negative
/// only inside the domain, meshing to a closed surface on the walls, holding the reported volume.
#include "TestUtil.h"

#include "core/Fields.h"

#include <spindrift/Cache.h>
#include <spindrift/Run.h>

#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <gtest/gtest.h>

#include <map>

using namespace spindrift;
using namespace spindrift::test;

namespace {

openvdb::FloatGrid::Ptr readSurface(const std::string& path)
{
    openvdb::io::File f(path);
    f.open(false);
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(f.readGrid("surface"));
    f.close();
    return g;
}

/// Negative values (active or not, voxels and tiles) whose box reaches outside [lo, hi] (world).
int negativeOutside(const openvdb::FloatGrid& g, const openvdb::Vec3d& lo, const openvdb::Vec3d& hi)
{
    int bad = 0;
    const double dx = g.voxelSize()[0];
    for (auto it = g.tree().cbeginValueAll(); it; ++it) {
        if (*it >= 0) continue;
        openvdb::CoordBBox b;
        it.getBoundingBox(b);
        // A cell covers its centre +- dx/2.
        const openvdb::Vec3d wmin = g.indexToWorld(b.min()) - dx / 2,
                             wmax = g.indexToWorld(b.max()) + dx / 2;
        for (int a = 0; a < 3; ++a)
            if (wmin[a] < lo[a] - 1e-9 || wmax[a] > hi[a] + 1e-9) {
                ++bad;
                break;
            }
    }
    return bad;
}

struct Mesh {
    int boundaryEdges = 0;
    int faces = 0;
    double volume = 0;      ///< by the divergence theorem (m^3)
    double farthestOut = 0; ///< largest distance of a vertex outside [lo, hi] (m)
};

/// OpenVDB's volume-to-mesh at iso 0, its boundary edges (used by one face only) and volume.
Mesh meshOf(const openvdb::FloatGrid& g, const openvdb::Vec3d& lo, const openvdb::Vec3d& hi)
{
    std::vector<openvdb::Vec3s> p;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(g, p, tris, quads, 0.0, 0.0);
    std::map<std::pair<unsigned, unsigned>, int> uses;
    Mesh m;
    auto polygon = [&](const unsigned* v, int n) {
        for (int i = 0; i < n; ++i) ++uses[std::minmax(v[i], v[(i + 1) % n])];
        for (int i = 1; i + 1 < n; ++i)
            m.volume += double(p[v[0]].dot(p[v[i]].cross(p[v[i + 1]]))) / 6.0;
        ++m.faces;
    };
    for (const auto& q : quads) {
        const unsigned v[4] = {q[0], q[1], q[2], q[3]};
        polygon(v, 4);
    }
    for (const auto& t : tris) {
        const unsigned v[3] = {t[0], t[1], t[2]};
        polygon(v, 3);
    }
    for (const auto& [edge, n] : uses) m.boundaryEdges += n == 1;
    for (const auto& v : p)
        for (int a = 0; a < 3; ++a)
            m.farthestOut = std::max({m.farthestOut, lo[a] - v[a], v[a] - hi[a]});
    m.volume = std::abs(m.volume);
    return m;
}

/// Liquid volume of the grid alone (no domain, no collider known): every active voxel's
/// sub-sampled liquid fraction plus every inactive voxel and tile inside (negative).
double gridVolume(const openvdb::FloatGrid& g)
{
    const double dx = g.voxelSize()[0];
    auto acc = g.getConstAccessor();
    double cells = 0;
    for (auto it = g.cbeginValueOn(); it; ++it) cells += cellLiquidFraction(acc, it.getCoord(), dx);
    for (auto it = g.tree().cbeginValueOff(); it; ++it)
        if (*it < 0) cells += double(it.getVoxelCount());
    return cells * dx * dx * dx;
}

} // namespace

TEST(ClosedSurface, DamBreakFramesAreClosedInsideTheDomainAndHoldTheReportedVolume)
{
    // The default dam break for its first second: water against three walls, then running up
    // the far one.
    TempDir dir("closed");
    Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/dam_break.json");
    scene.time.frames = 24;
    scene.output.channels = {"surface"};
    RunOptions options;
    options.outDir = (dir.path / "cache").string();
    const RunResult r = runScene(scene, options);
    std::ifstream in(fs::path(r.outDir) / "report.json");
    const nlohmann::json report = nlohmann::json::parse(in);
    const openvdb::Vec3d lo(0.0), hi(1.6, 0.8, 0.4);
    const double dx = 0.02;
    for (int f = 1; f <= 24; ++f) {
        SCOPED_TRACE("frame " + std::to_string(f));
        const auto g = readSurface(framePath(r.outDir, "dam_break", f));
        EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
        EXPECT_EQ(negativeOutside(*g, lo, hi), 0);
        const Mesh m = meshOf(*g, lo, hi);
        EXPECT_GT(m.faces, 1000);
        EXPECT_EQ(m.boundaryEdges, 0);
        EXPECT_LE(m.farthestOut, 0.5 * dx);
        // The report measures the solver's phi, whose ghost cells run on through the walls.
        // A level set that stops at a wall rounds the liquid's edges along walls and its contact
        // lines by trilinear interpolation: measured -0.26 % (frame 1) to -1.05 % (frame 21)
        // here, as an exact box's signed distance at 2 cm reads -0.29 %. Before the clip the
        // grid's inside ran on through the walls to the end of the tree (millions of m^3).
        const double reported = report["frames"][f - 1]["liquid_volume"].get<double>();
        EXPECT_NEAR(gridVolume(*g), reported, 0.015 * reported);
        // Dual contouring cuts corners and edges further (-0.7 % to -2.0 % here): a looser bound,
        // but on a measure that shares nothing with the solver's.
        EXPECT_NEAR(m.volume, reported, 0.03 * reported);
    }
}

TEST(ClosedSurface, DeepWaterAroundASubmergedColliderClosesAroundIt)
{
    // A block 10 cells below the surface sits in the water's interior (inactive tiles of the
    // solver's level set): the cache must still carry its faces as liquid surface.
    TempDir dir("submerged");
    const Scene scene = loadScene(dir.write("pool.json", R"({ "name": "pool",
        "domain": { "min": [0,0,0], "max": [0.64,0.64,0.32], "voxel_size": 0.02 },
        "time": { "fps": 24, "frames": 1 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.64,0.56,0.32] } ] },
        "colliders": [ { "type": "box", "min": [0.24,0.1,0.1], "max": [0.4,0.26,0.22] } ],
        "output": { "channels": ["surface"] } })"));
    RunOptions options;
    options.outDir = (dir.path / "cache").string();
    const RunResult r = runScene(scene, options);
    const auto g = readSurface(framePath(r.outDir, "pool", 1));
    const Mesh m = meshOf(*g, openvdb::Vec3d(0.0), openvdb::Vec3d(0.64, 0.64, 0.32));
    EXPECT_EQ(m.boundaryEdges, 0);
    // Water box minus the block: the block's faces are part of the surface.
    const double exact = 0.64 * 0.56 * 0.32 - 0.16 * 0.16 * 0.12;
    EXPECT_NEAR(gridVolume(*g), exact, 0.005 * exact);
    auto acc = g->getConstAccessor();
    const openvdb::Coord blockCentre = g->transform().worldToIndexCellCentered(openvdb::Vec3d(0.32, 0.18, 0.16));
    EXPECT_GT(acc.getValue(blockCentre), 0.0f) << "the block's inside is no liquid";
}
