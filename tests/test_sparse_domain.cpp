// SPDX-License-Identifier: Apache-2.0
/// Cost follows the liquid: the same water in a huge, empty domain allocates what it does in a
/// tight tank (voxels, tiles, nodes and the process's peak memory).
#include "commands/BenchScenes.h"
#include "TestUtil.h"

#include <spindrift/Simulation.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cstdio>

using namespace spindrift;
using namespace spindrift::test;

namespace {

struct Footprint {
    uint64_t activeVoxels = 0, nodes = 0, tiles = 0;  ///< tiles: all but inactive background
    size_t bytes = 0;
};

template<typename GridT>
void add(Footprint& f, const GridT& grid)
{
    const auto& tree = grid.tree();
    f.activeVoxels += tree.activeVoxelCount();
    for (openvdb::Index32 n : tree.nodeCount()) f.nodes += n;
    auto it = tree.cbeginValueAll();
    it.setMaxDepth(std::decay_t<decltype(tree)>::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it)
        if (it.isValueOn() || !openvdb::math::isExactlyEqual(*it, tree.background())) ++f.tiles;
    f.bytes += tree.memUsage();
}

Footprint footprint(const SimState& s)
{
    Footprint f;
    add(f, *s.surface);
    add(f, *s.velocity);
    add(f, *s.pressure);
    return f;
}

/// Inside (negative) tiles of the level set that lie wholly beyond the domain's cells.
int insideTilesBeyondDomain(const SimState& s)
{
    const openvdb::CoordBBox domain = s.cellBox();
    int n = 0;
    auto it = s.surface->tree().cbeginValueOff();
    it.setMaxDepth(openvdb::FloatTree::ValueOffCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        n += *it < 0 && !domain.hasOverlap(box);
    }
    return n;
}

} // namespace

TEST(SparseDomain, HugeEmptyDomainHoldsNoMoreVoxelsTilesOrNodesThanATightTank)
{
    // 1.2e10 cells in the huge box. For the first frames the water is the same in both (it
    // reaches no far wall), so their grids must match but for a bounded margin.
    Simulation tight(parseScene(cornerColumnScene("0.6,0.6,0.3", 3), "/"));
    Simulation huge(parseScene(cornerColumnScene("40,30,10", 3), "/"));
    for (int f = 0; f < 3; ++f) {
        tight.advanceFrame();
        huge.advanceFrame();
        SCOPED_TRACE("frame " + std::to_string(f + 1));
        const Footprint a = footprint(tight.state()), b = footprint(huge.state());
        EXPECT_LE(b.activeVoxels, a.activeVoxels + a.activeVoxels / 100);
        EXPECT_LE(b.nodes, a.nodes + 16);  // a few more upper nodes at most
        EXPECT_LE(b.tiles, a.tiles + 4096);  // one upper node's table of tiles at most
        EXPECT_LE(b.bytes, a.bytes + a.bytes / 10 + (1u << 20));
        // Behind the walls nothing is liquid: the flood fill used to call the whole space behind
        // a wet wall inside, and each clip against the kept region then filled it with leaves.
        EXPECT_EQ(insideTilesBeyondDomain(tight.state()), 0);
        EXPECT_EQ(insideTilesBeyondDomain(huge.state()), 0);
    }
}

TEST(SparseDomain, HugeEmptyDomainPeaksAtTheTightTanksMemory)
{
    // What the grids hold between substeps is not all: a stage's scratch counts too (a clip
    // against the domain box once took 1.3 GB here, against 60 MB). Each run in its own process.
    TempDir dir("sparse");
    auto peak = [&](const char* name, const char* size) {
        const std::string scene = dir.write(std::string(name) + ".json", cornerColumnScene(size, 2));
        std::string out;
        EXPECT_EQ(runCli({"run", scene, "--out", (dir.path / name).string()}, out, dir.path), 0)
            << out;
        std::ifstream in(dir.path / name / "report.json");
        const nlohmann::json report = nlohmann::json::parse(in);
        return report["frames"].back()["peak_memory_mb"].get<double>();
    };
    const double tightMB = peak("tight", "0.6,0.6,0.3"), hugeMB = peak("huge", "40,30,10");
    EXPECT_LE(hugeMB, 1.2 * tightMB + 10.0) << "tight " << tightMB << " MB";
}

/// A pool over the whole floor of a 50 x 30 x 20-cell tank: the x+ and y+ sides fall inside
/// VDB leaves (50 and 30 are not multiples of 8). The flood fill once signed the tiles above the
/// band in the x+ wall's leaves from the liquid's ghost cells behind the wall: a slab of false
/// liquid two cells thick rose up the wall to the top, 0.007 m^3 on a 0.032 m^3 pool, from the
/// first reinitialisation. Still water must stay the pool, with and without markers.
TEST(SparseDomain, PoolAgainstWallsInsideLeavesGrowsNoFalseLiquid)
{
    for (const char* pls : {"true", "false"}) {
        const Scene scene = parseScene(std::string(R"({ "name": "pool", "domain": { "min": [0,0,0],
            "max": [1.0, 0.6, 0.4], "voxel_size": 0.02, "boundary": {"y+": "open"} },
            "time": { "fps": 24, "frames": 3 }, "physics": { "gravity": [0, -9.81, 0] },
            "particle_level_set": { "enabled": )") + pls + R"( },
            "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [1.0, 0.08, 0.4] } ],
                        "volume_control": {"enabled": false} } })", "/");
        Simulation sim(scene);
        for (int f = 0; f < 3; ++f) sim.advanceFrame();
        EXPECT_NEAR(liquidVolume(sim.state()), 0.032, 0.032 * 0.01) << "markers " << pls;
        // No liquid anywhere above the pool's surface band.
        size_t above = 0;
        for (auto it = sim.state().surface->cbeginValueAll(); it; ++it) {
            openvdb::CoordBBox box;
            it.getBoundingBox(box);
            if (*it < 0 && box.max().y() > 8 && sim.state().cellBox().hasOverlap(box)) ++above;
        }
        EXPECT_EQ(above, 0u) << "markers " << pls;
    }
}
