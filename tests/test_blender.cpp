// SPDX-License-Identifier: Apache-2.0
/// The Blender add-on (tools/spindrift_blender.py) in Blender itself, headless: a short cache
/// of a falling ball of liquid (10 cells across its radius) beside a block of two-way spray, exported with `spindrift
/// export`, imported by the add-on (tests/blender/check_import.py reports what Blender holds).
/// Against the cache read here: the surface mesh is closed, holds report.json's liquid volume
/// within 1 %, lies where OpenVDB's own mesh of the frame lies (1e-3 m), and every point group
/// has the cache's count and its lowest-id particle at the cache's position.
#include "TestUtil.h"

#include "io/PointsIO.h"

#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <limits>

using namespace spindrift;
using namespace spindrift::test;

namespace {

/// Blender from SPINDRIFT_BLENDER or PATH; "" if there is none.
std::string findBlender()
{
    if (const char* b = std::getenv("SPINDRIFT_BLENDER")) return b;
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "";
    size_t start = 0;
    while (start <= dirs.size()) {
        const size_t end = std::min(dirs.find(':', start), dirs.size());
        const fs::path candidate = fs::path(dirs.substr(start, end - start)) / "blender";
        if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
        start = end + 1;
    }
    return "";
}

/// Run @a args (argv[0] the program) to completion; the exit code (127: it did not start).
int runProgram(const std::vector<std::string>& args, const fs::path& log)
{
    const pid_t pid = spawnLogged(args, log);
    if (pid < 0) return 127;
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string readText(const fs::path& p)
{
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

constexpr const char* kScene = R"({ "name": "ball",
  "domain": { "min": [0,0,0], "max": [0.8,0.8,0.8], "voxel_size": 0.02 },
  "time": { "fps": 24, "frames": 4 },
  "liquid": { "initial": [ { "type": "sphere", "center": [0.37,0.5,0.41], "radius": 0.21 } ] },
  "spray": { "coupling": "two_way",
             "initial": [ { "type": "box", "min": [0.62,0.3,0.1], "max": [0.74,0.42,0.3] } ] },
  "output": { "dir": "cache", "channels": ["surface", "vel", "spray"] } })";

} // namespace

TEST(Blender, AddonImportsTheCacheClosedInPlaceWithItsPoints)
{
    const std::string blender = findBlender();
    if (blender.empty()) {
        if (std::getenv("CI")) FAIL() << "CI needs Blender (apt-get install blender)";
        GTEST_SKIP() << "no blender on PATH (set SPINDRIFT_BLENDER)";
    }
    TempDir dir("blender");
    const std::string scene = dir.write("ball.json", kScene);
    const fs::path cache = dir.path / "cache";
    std::string out;
    ASSERT_EQ(runCli({"run", scene, "--out", cache.string()}, out, dir.path), 0) << out;
    ASSERT_EQ(runCli({"export", cache.string(), "--points", "ply"}, out, dir.path), 0) << out;
    const int frame = 3;
    const fs::path json = dir.path / "blender.json";
    const int rc = runProgram({blender, "-b", "--factory-startup", "--python",
                               std::string(SPINDRIFT_SOURCE_DIR) + "/tests/blender/check_import.py",
                               "--", cache.string(), json.string(), std::to_string(frame)},
                              dir.path / "blender.log");
    ASSERT_EQ(rc, 0) << readText(dir.path / "blender.log");
    const auto seen = nlohmann::json::parse(readText(json));
    ASSERT_TRUE(seen["ok"].get<bool>()) << seen.dump(1);

    // The cache, read here.
    openvdb::initialize();
    openvdb::io::File file((cache / "ball.0003.vdb").string());
    file.open(false);
    auto surface = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("surface"));
    auto sprayGrid = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(file.readGrid("spray"));
    file.close();
    ASSERT_TRUE(surface && sprayGrid);
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*surface, points, triangles, quads, 0.0, 0.0);
    openvdb::Vec3s lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (const auto& p : points) {
        lo = openvdb::math::minComponent(lo, p);
        hi = openvdb::math::maxComponent(hi, p);
    }
    const auto report = nlohmann::json::parse(readText(cache / "report.json"));
    const double volume = report["frames"][frame - 1]["liquid_volume"].get<double>();
    const ParticleSet spray = fromPointsGrid(*sprayGrid);
    ASSERT_GT(spray.size(), 0u);
    const size_t first = size_t(std::min_element(spray.id.begin(), spray.id.end()) - spray.id.begin());

    const auto& mesh = seen["surface"];
    std::printf("Blender %s: surface %d vertices, closed %d (%d open edges), volume %.6f m^3 "
                "(report %.6f, %+.3f %%), bbox min (%.5f %.5f %.5f) vs OpenVDB (%.5f %.5f %.5f); "
                "spray %d points (cache %zu)\n",
                seen["blender_version"].dump().c_str(), mesh["vertices"].get<int>(),
                int(mesh["closed"].get<bool>()), mesh["open_edges"].get<int>(),
                mesh["volume"].get<double>(), volume,
                100 * (mesh["volume"].get<double>() / volume - 1), mesh["bbox_min"][0].get<double>(),
                mesh["bbox_min"][1].get<double>(), mesh["bbox_min"][2].get<double>(), lo[0], lo[1],
                lo[2], seen["points"]["spray"]["count"].get<int>(), spray.size());
    EXPECT_TRUE(mesh["closed"].get<bool>());
    EXPECT_EQ(mesh["open_edges"].get<int>(), 0);
    EXPECT_NEAR(mesh["volume"].get<double>(), volume, 0.01 * volume);
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(mesh["bbox_min"][a].get<double>(), lo[a], 1e-3) << "axis " << a;
        EXPECT_NEAR(mesh["bbox_max"][a].get<double>(), hi[a], 1e-3) << "axis " << a;
    }
    const auto& group = seen["points"]["spray"];
    EXPECT_EQ(group["count"].get<size_t>(), spray.size());
    EXPECT_EQ(group["evaluated_count"].get<size_t>(), spray.size()); // rendered as points
    const auto& names = group["attributes"];
    for (const char* a : {"pscale", "v", "id"})
        EXPECT_NE(std::find(names.begin(), names.end(), a), names.end()) << a;
    const auto& p = group["min_id"];
    EXPECT_EQ(p["id"].get<int64_t>(), spray.id[first]);
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(p["position"][a].get<double>(), spray.position[first][a], 1e-6);
        EXPECT_NEAR(p["v"][a].get<double>(), spray.velocity[first][a], 1e-6);
    }
    EXPECT_NEAR(p["pscale"].get<double>(), spray.radius[first], 1e-7);
}
