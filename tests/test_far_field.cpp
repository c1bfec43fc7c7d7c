// SPDX-License-Identifier: Apache-2.0
/// output.far_field: the analytic sea around the window (`ocean`) and the mask a renderer blends
/// with (`window_mask`). The far field's surface against the sea's formula, its sides and
/// interior; the window's simulated surface against it at the layers' outer edges while a wave
/// runs through; the mask's values; the sea's mesh; and the scene key's errors.
#include "TestUtil.h"

#include "core/Measures.h"
#include "core/Ocean.h"
#include "io/FarField.h"

#include <spindrift/Cache.h>
#include <spindrift/Run.h>
#include <spindrift/Simulation.h>

#include <openvdb/io/File.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

using namespace spindrift;
using namespace spindrift::test;
using openvdb::Coord;

namespace {

/// World height of the zero crossing of @a grid's column (i, k), linear between voxel centres;
/// NaN if the column has none.
double crossing(const openvdb::FloatGrid& grid, int i, int k, int jFrom, int jTo)
{
    auto acc = grid.getConstAccessor();
    for (int j = jFrom; j < jTo; ++j) {
        const float lo = acc.getValue(Coord(i, j, k)), hi = acc.getValue(Coord(i, j + 1, k));
        if (lo < 0 && hi >= 0)
            return grid.transform().indexToWorld(openvdb::Vec3d(i, j + lo / (lo - hi), k))[1];
    }
    return std::nan("");
}

/// A 4 x 1.2 x 3 m window on a 1.5 m sea, a layer @a layer m wide on x- and z+, with waves.
std::string seaScene(const std::string& waves, double layer, const std::string& farField)
{
    return R"({ "name": "far",
      "domain": { "min": [-1,0,2], "max": [3,1.2,5], "voxel_size": 0.1,
                  "boundary": { "y+": "open" } },
      "liquid": { "initial": [ { "type": "ocean", "level": 0.5, "waves": [)" + waves +
           R"(] } ],
        "boundary_layer": { "width": )" + std::to_string(layer) + R"(, "sides": ["x-", "z+"] } },
      "output": { "far_field": )" + farField + " } }";
}

} // namespace

TEST(FarField, SeaSurfaceFollowsTheFormulaOverTheWindowGrownByTheExtent)
{
    // A linear wave and a choppy JONSWAP sea at an odd time; far-field cells of 0.07 m, not the
    // window's.
    const std::string waves =
        R"({ "type": "linear", "height": 0.08, "wavelength": 2.3, "direction": [1, 0, 0.4] },
           { "type": "spectrum", "wind_speed": 6, "significant_height": 0.1, "patch_size": 16,
             "resolution": 32, "chop": 0.6, "seed": 7, "peak_period": 2.5 })";
    const Scene scene =
        parseScene(seaScene(waves, 0.6, R"({ "extent": 2.5, "voxel_size": 0.07 })"), "/");
    const Window window{scene.domain.min, scene.domain.max};
    const double t = 1.37, vs = 0.07;
    const OceanField sea(firstOcean(scene.liquid));
    const openvdb::FloatGrid::Ptr ocean = farFieldOcean(scene, window, t);
    ASSERT_EQ(ocean->getName(), "ocean");
    ASSERT_EQ(ocean->getGridClass(), openvdb::GRID_LEVEL_SET);

    const auto& xf = ocean->transform();
    double worst = 0;
    int columns = 0, outside = 0, layer = 0, zone = 0, rounded = 0;
    // Every third column of the grown window: the crossing at the formula's height.
    for (int i = -43; i < 100; i += 3)
        for (int k = -43; k < 84; k += 3) {
            const openvdb::Vec3d w = xf.indexToWorld(openvdb::Vec3d(i, 0, k));
            const double x = w[0], z = w[2];
            const bool inX = x >= -1 && x <= 3, inZ = z >= 2 && z <= 5;
            // The extent, rounded out to whole leaves of 8 far-field cells: -3.5 m -> cell -36
            // -> -40, 5.5 -> 92 -> 96 (x); -0.5 -> -36 -> -40, 7.5 -> 78 -> 80 (z).
            const bool grown = i >= -40 && i < 96 && k >= -40 && k < 80;
            const bool past = x < -3.5 || x > 5.5 || z < -0.5 || z > 7.5;
            rounded += grown && past;
            const bool inLayer = inX && inZ && (x < -1 + 0.6 || z > 5 - 0.6);
            const double y = crossing(*ocean, i, k, -10, 30);
            if (!grown) {
                EXPECT_TRUE(std::isnan(y)) << "beyond the extent at " << x << ", " << z;
                continue;
            }
            zone += inX && inZ && !inLayer;
            ASSERT_FALSE(std::isnan(y)) << "no surface at " << x << ", " << z;
            worst = std::max(worst, std::abs(y - (0.5 + sea.elevation(x, z, t))));
            ++columns;
            outside += !(inX && inZ);
            layer += inLayer;
            // Water under the band down to the floor (y = 0), none under the floor or above.
            const auto acc = ocean->getConstAccessor();
            auto sign = [&](double y) {
                return acc.getValue(xf.worldToIndexCellCentered(openvdb::Vec3d(x, y, z)));
            };
            EXPECT_LT(sign(0.05), 0);
            EXPECT_GT(sign(-1), 0);
            EXPECT_GT(sign(3), 0);
        }
    std::printf("far field: %d columns (%d beyond the window, %d in its layers, %d in its working "
                "zone), worst height error %.2e m (%.1e cells)\n",
                columns, outside, layer, zone, worst, worst / vs);
    EXPECT_GT(outside, 100);
    EXPECT_GT(rounded, 10);
    EXPECT_GT(layer, 20);
    EXPECT_GT(zone, 20);
    // phi is linear in y along a column: the crossing is the formula's height to float rounding.
    EXPECT_LT(worst, 1e-4 * vs);
}

TEST(FarField, WindowMaskIsOneInTheWorkingZoneAndFallsToZeroAcrossTheLayer)
{
    const Scene scene = parseScene(seaScene("", 0.6, R"({ "extent": 1 })"), "/");
    const Window window{scene.domain.min, scene.domain.max};
    const openvdb::FloatGrid::Ptr mask = windowMask(scene, window);
    ASSERT_EQ(mask->getName(), "window_mask");
    ASSERT_EQ(mask->getGridClass(), openvdb::GRID_FOG_VOLUME);
    ASSERT_NEAR(mask->voxelSize()[0], 0.1, 1e-12); // the domain's voxel size by default
    auto acc = mask->getConstAccessor();
    const auto& xf = mask->transform();
    auto at = [&](double x, double y, double z) {
        return acc.getValue(xf.worldToIndexCellCentered(openvdb::Vec3d(x, y, z)));
    };
    for (double y : {0.05, 0.55, 1.15}) {
        EXPECT_EQ(at(1.0, y, 3.0), 1.0f);   // working zone
        EXPECT_EQ(at(2.95, y, 3.0), 1.0f);  // x+: no layer, the zone reaches the side
        EXPECT_EQ(at(-1.2, y, 3.0), 0.0f);  // beyond the window
        EXPECT_EQ(at(1.0, y, 5.3), 0.0f);
    }
    // Across the x- layer, 1 - w(chi) with Jacobsen's weight: falls monotonically toward the side.
    float last = 1.0f;
    for (double x = -0.45; x > -1; x -= 0.1) {
        const float m = at(x, 0.55, 3.05);
        const double chi = (-0.4 - x) / 0.6;
        EXPECT_NEAR(m, 1 - (std::exp(chi * chi) - 1) / (M_E - 1), 1e-6) << x;
        EXPECT_LE(m, last);
        last = m;
    }
    EXPECT_LT(last, 0.3f); // 0.23 in the last cell, half a cell from the side
}

TEST(FarField, MeetsTheWindowsSurfaceAtTheLayersOuterEdgesWithinATenthOfACell)
{
    // The boundary-layer tank's regular wave (kh 1, H/L 1/50, 2 cm): generated at x-, absorbed
    // at x+, one wavelength of layer each. The simulated surface in the side columns against the
    // far field's at the same columns, every half second while the wave runs through.
    const double h = 0.3, L = 2 * M_PI * 0.3, H = L / 50, dx = 0.02;
    const int cells = int(std::lround(4 * L / dx));
    const std::string text = R"({ "name": "tank",
      "domain": { "min": [0,0,0], "max": [)" + std::to_string(cells * dx) + "," +
                             std::to_string(23 * dx) + "," + std::to_string(4 * dx) +
                             R"(], "voxel_size": 0.02, "boundary": { "y+": "open" } },
      "time": { "fps": 24, "frames": 72 },
      "liquid": { "initial": [ { "type": "ocean", "level": )" + std::to_string(h) +
                             R"(, "waves": [ { "type": "linear", "height": )" + std::to_string(H) +
                             R"(, "wavelength": )" + std::to_string(L) + R"( } ] } ],
        "boundary_layer": { "width": )" + std::to_string(L) +
                             R"(, "sides": ["x-", "x+"] } },
      "output": { "far_field": { "extent": 0.5 } } })";
    const Scene scene = parseScene(text, "/");
    Simulation sim(scene);
    const Window window{scene.domain.min, scene.domain.max};
    double worst = 0;
    for (int f = 1; f <= 72; ++f) {
        sim.advanceFrame();
        if (f % 12) continue;
        const SimState& s = sim.state();
        const openvdb::FloatGrid::Ptr ocean = farFieldOcean(scene, window, s.time);
        for (int i : {0, cells - 1})
            for (int k = 0; k < 4; ++k) {
                const double far = crossing(*ocean, i, k, 0, 22);
                ASSERT_FALSE(std::isnan(far));
                const double gap = std::abs(surfaceHeight(s, i, k) - far);
                worst = std::max(worst, gap);
            }
        // And just outside the window, the sea continues from there.
        EXPECT_FALSE(std::isnan(crossing(*ocean, -1, 1, 0, 22)));
        EXPECT_FALSE(std::isnan(crossing(*ocean, cells, 1, 0, 22)));
    }
    std::printf("far field against the window's surface at the layers' outer edges: worst gap "
                "%.4f cells (wave height %.2f cells)\n", worst / dx, H / dx);
    EXPECT_LT(worst, 0.1 * dx);
}

TEST(FarField, FramesCarryTheSeaAndItsMaskAndTheSeaMeshBesideTheSurfaces)
{
    TempDir dir("farfield");
    const std::string text = R"({ "name": "farcache",
      "domain": { "min": [0,0,0], "max": [1,0.6,0.6], "voxel_size": 0.05,
                  "boundary": { "y+": "open" } },
      "time": { "fps": 24, "frames": 2 },
      "liquid": { "initial": [ { "type": "ocean", "level": 0.3, "waves": [
          { "type": "linear", "height": 0.02, "wavelength": 0.8 } ] } ],
        "boundary_layer": { "width": 0.3, "sides": ["x-", "x+"] } },
      "output": { "dir": ")" + dir.path.string() + R"(", "mesh": "ply",
                  "far_field": { "extent": 2, "voxel_size": 0.1 } } })";
    const Scene scene = parseScene(text, "/");
    runScene(scene, RunOptions());
    openvdb::initialize();
    for (int f : {1, 2, 3}) {
        openvdb::io::File file(framePath(dir.path.string(), "farcache", f));
        file.open();
        ASSERT_TRUE(file.hasGrid("surface"));
        ASSERT_TRUE(file.hasGrid("ocean"));
        ASSERT_TRUE(file.hasGrid("window_mask"));
        auto ocean = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("ocean"));
        EXPECT_NEAR(ocean->voxelSize()[0], 0.1, 1e-9);
        file.close();
        const openvdb::CoordBBox box = ocean->evalActiveVoxelBoundingBox();
        const openvdb::Vec3d lo = ocean->indexToWorld(box.min()), hi = ocean->indexToWorld(box.max());
        // The sea's mesh: every vertex on the formula's surface at the frame's time, within a
        // hundredth of a far-field cell, but for the ring of cells at the extent's edge (each
        // vertex is the mean of its cell's crossings, and there the sheet's edge is one of them).
        const std::string mesh = meshFramePath(dir.path.string(), "farcache_ocean", f,
                                               OutputSpec::Mesh::Ply);
        std::ifstream in(mesh, std::ios::binary);
        ASSERT_TRUE(in) << mesh;
        std::string line;
        long vertices = 0;
        while (std::getline(in, line) && line != "end_header")
            std::sscanf(line.c_str(), "element vertex %ld", &vertices);
        ASSERT_GT(vertices, 1000);
        const OceanField sea(firstOcean(scene.liquid));
        const double t = (f - 1) / 24.0; // frame F is t = (F - 1) / fps
        double worst = 0;
        long inner = 0;
        for (long v = 0; v < vertices; ++v) {
            float row[6];
            in.read(reinterpret_cast<char*>(row), sizeof row);
            if (row[0] < lo[0] + 0.15 || row[0] > hi[0] - 0.15 || row[2] < lo[2] + 0.15 ||
                row[2] > hi[2] - 0.15)
                continue;
            ++inner;
            EXPECT_FALSE(row[0] > 0.35 && row[0] < 0.65 && row[2] > 0.1 && row[2] < 0.5)
                << "a vertex in the working zone, left to the surface's mesh";
            worst = std::max(worst, std::abs(row[1] - (0.3 + sea.elevation(row[0], row[2], t))));
        }
        EXPECT_GT(inner, vertices / 2);
        EXPECT_LT(worst, 0.01 * 0.1) << "frame " << f;
    }
}

TEST(FarFieldScene, BadFarFieldIsRefusedNamingTheField)
{
    const std::string sea = R"({ "domain": { "min": [0,0,0], "max": [1,1,1], "voxel_size": 0.1 },
        "liquid": { "initial": [ { "type": "ocean", "level": 0.5 } ] }, "output": { "far_field": )";
    auto has = [&](const std::string& text, const std::string& what) {
        const std::string e = sceneErrorOf(text);
        EXPECT_NE(e.find(what), std::string::npos) << e;
    };
    has(sea + R"({ "voxel_size": 0.1 } } })", "output.far_field");
    has(sea + R"({ "extent": 0 } } })", "output.far_field.extent");
    has(sea + R"({ "extent": -2 } } })", "output.far_field.extent");
    has(sea + R"({ "extent": 2, "voxel_size": -1 } } })", "output.far_field.voxel_size");
    has(sea + R"({ "extent": 2, "size": 1 } } })", "size");
    has(R"({ "output": { "far_field": { "extent": 2 } } })", "output.far_field");
    EXPECT_EQ(sceneErrorOf(sea + R"({ "extent": 2 } } })"), "accepted");
}
