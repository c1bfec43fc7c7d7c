// SPDX-License-Identifier: Apache-2.0
/// The `spindrift` command line as a user meets it: exit codes, one-line errors, interruption.
#include "TestUtil.h"

#include <spindrift/Simulation.h>

#include <openvdb/io/File.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <thread>

using namespace spindrift::test;

namespace {

/// Every line of @a text that is not empty.
int lineCount(const std::string& text)
{
    int n = 0;
    for (size_t i = 0; i < text.size(); ++i)
        if (text[i] == '\n' && i > 0 && text[i - 1] != '\n') ++n;
    return n;
}

/// A VDB file with a level set "surface", a fog volume "density", a Vec3 grid "vel" and a float
/// grid of unknown class "raw".
std::string writeAssetFile(const TempDir& dir)
{
    openvdb::initialize();
    auto sphere = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.05f,
                                                                           {0.1f, 0.1f, 0.1f}, 0.01f);
    sphere->setName("surface");
    auto fog = sphere->deepCopy();
    fog->setName("density");
    fog->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto raw = sphere->deepCopy();
    raw->setName("raw");
    raw->setGridClass(openvdb::GRID_UNKNOWN);
    auto vel = openvdb::Vec3fGrid::create();
    vel->setName("vel");
    const std::string path = (dir.path / "assets.vdb").string();
    openvdb::io::File(path).write({sphere, fog, raw, vel});
    return path;
}

std::string sceneWithCollider(const std::string& grid)
{
    return tinyScene("asset", 1, R"(, "colliders": [ { "type": "vdb", "file": "assets.vdb",
        "grid": ")" + grid + R"(" } ])");
}

bool waitFor(const fs::path& p, double seconds)
{
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
        if (fs::exists(p)) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
}

/// Every `*.vdb` in @a dir opens and reads in full.
void expectAllFramesReadable(const fs::path& dir)
{
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        if (e.path().extension() != ".vdb") continue;
        openvdb::io::File f(e.path().string());
        EXPECT_NO_THROW({
            f.open(false);
            f.getGrids();
            f.close();
        }) << e.path();
        ++n;
    }
    EXPECT_GT(n, 0);
}

/// A scene slow enough to interrupt mid-frame (about a second per frame).
std::string slowScene()
{
    return R"({ "name": "slow",
      "domain": { "min": [0,0,0], "max": [1,0.5,0.5], "voxel_size": 0.0125 },
      "time": { "fps": 24, "frames": 200 },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.5] } ] },
      "output": { "dir": "cache" } })";
}

} // namespace

TEST(Cli, HelpAndVersionExitZero)
{
    TempDir dir("cli");
    std::string out;
    EXPECT_EQ(runCli({"--help"}, out, dir.path), 0);
    EXPECT_NE(out.find("run"), std::string::npos);
    EXPECT_NE(out.find("check"), std::string::npos);
    EXPECT_EQ(runCli({"--version"}, out, dir.path), 0);
    EXPECT_EQ(out.rfind("spindrift ", 0), 0u) << out;
}

TEST(Cli, UnknownFlagIsBadInputInOneLine)
{
    TempDir dir("cli");
    std::string out;
    EXPECT_EQ(runCli({"run", "--frmes", "3"}, out, dir.path), 2);
    EXPECT_EQ(lineCount(out), 1) << out;
    EXPECT_EQ(runCli({"run", "x.json", "--frames", "-3"}, out, dir.path), 2);
    EXPECT_EQ(runCli({}, out, dir.path), 2);
}

TEST(Cli, BadSceneValueIsReportedWithItsJsonPath)
{
    TempDir dir("cli");
    const std::string scene = dir.write("bad.json", R"({"domain": {"voxel_size": -0.01}})");
    std::string out;
    EXPECT_EQ(runCli({"check", scene}, out, dir.path), 2);
    EXPECT_EQ(out, "spindrift: domain.voxel_size: must be > 0, got -0.01\n");
    EXPECT_EQ(runCli({"run", scene}, out, dir.path), 2);
    EXPECT_EQ(out, "spindrift: domain.voxel_size: must be > 0, got -0.01\n");
}

TEST(Cli, MissingSceneFileIsBadInput)
{
    TempDir dir("cli");
    std::string out;
    EXPECT_EQ(runCli({"run", (dir.path / "nope.json").string()}, out, dir.path), 2);
    EXPECT_NE(out.find("nope.json: cannot read scene file"), std::string::npos) << out;
}

TEST(Cli, CheckPrintsResolvedSceneCellsAndMemory)
{
    TempDir dir("cli");
    const std::string scene = dir.write("tiny.json", tinyScene("tiny", 2));
    std::string out;
    ASSERT_EQ(runCli({"check", scene}, out, dir.path), 0) << out;
    EXPECT_NE(out.find("\"voxel_size\": 0.04"), std::string::npos) << out;
    EXPECT_NE(out.find("\"max_substeps\": 20"), std::string::npos);  // defaults are shown
    // 0.16 x 0.16 x 0.32 m of liquid at 4 cm = 4 x 4 x 8 = 128 liquid cells.
    EXPECT_NE(out.find("liquid 128,"), std::string::npos) << out;
    EXPECT_NE(out.find("memory estimate:"), std::string::npos);
    EXPECT_NE(out.find("scene OK"), std::string::npos);
}

TEST(Cli, EstimateFollowsLiquidNotTheDomainBox)
{
    // A 10 km wide empty domain with a small splash is fine; a huge liquid body is refused.
    TempDir dir("cli");
    const std::string sparse = dir.write("sparse.json", R"({ "name": "sparse",
        "domain": { "min": [0,0,0], "max": [10000, 100, 10000], "voxel_size": 0.05 },
        "liquid": { "initial": [ { "type": "sphere", "center": [5000, 50, 5000], "radius": 1 } ] } })");
    std::string out;
    EXPECT_EQ(runCli({"check", sparse}, out, dir.path), 0) << out;
    const std::string dense = dir.write("dense.json", R"({ "name": "dense",
        "domain": { "min": [0,0,0], "max": [10000, 100, 10000], "voxel_size": 0.05 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [10000, 10, 10000] } ] } })");
    EXPECT_EQ(runCli({"run", dense}, out, dir.path), 2);
    EXPECT_EQ(out.rfind("spindrift: scene: estimated ", 0), 0u) << out;
    EXPECT_NE(out.find("--max-cells"), std::string::npos) << out;
    EXPECT_EQ(lineCount(out), 1) << out;
    EXPECT_EQ(runCli({"check", sparse, "--max-cells", "10"}, out, dir.path), 2);
}

TEST(Cli, VdbAssetErrorsNameFieldAndFile)
{
    TempDir dir("cli");
    writeAssetFile(dir);
    std::string out;
    const std::string missingGrid = dir.write("a.json", sceneWithCollider("rock"));
    EXPECT_EQ(runCli({"check", missingGrid}, out, dir.path), 2);
    EXPECT_NE(out.find("colliders[0].grid: no grid named \"rock\" in "), std::string::npos) << out;
    EXPECT_NE(out.find("\"surface\""), std::string::npos) << out;  // lists what the file has

    const std::string vec = dir.write("b.json", sceneWithCollider("vel"));
    EXPECT_EQ(runCli({"check", vec}, out, dir.path), 2);
    EXPECT_NE(out.find("holds vec3s values; expected a float level set"), std::string::npos) << out;

    const std::string raw = dir.write("c.json", sceneWithCollider("raw"));
    EXPECT_EQ(runCli({"check", raw}, out, dir.path), 2);
    EXPECT_NE(out.find("has class \"unknown\""), std::string::npos) << out;

    const std::string noFile = dir.write("d.json", tinyScene("x", 1, R"(, "colliders": [
        { "type": "vdb", "file": "missing.vdb" } ])"));
    EXPECT_EQ(runCli({"run", noFile}, out, dir.path), 2);
    EXPECT_NE(out.find("colliders[0].file: no such file " + (dir.path / "missing.vdb").string()),
              std::string::npos) << out;

    const std::string garbage = dir.write("garbage.vdb", "this is not a vdb file");
    const std::string notVdb = dir.write("e.json", tinyScene("x", 1, R"(, "colliders": [
        { "type": "vdb", "file": "garbage.vdb" } ])"));
    EXPECT_EQ(runCli({"check", notVdb}, out, dir.path), 2);
    EXPECT_NE(out.find("colliders[0].file: cannot read VDB file"), std::string::npos) << out;
    EXPECT_EQ(lineCount(out), 1) << out;

    for (const char* ok : {"surface", "density"}) {  // level sets load, fog volumes convert
        const std::string good = dir.write("f.json", sceneWithCollider(ok));
        EXPECT_EQ(runCli({"run", good}, out, dir.path), 0) << ok << ": " << out;
    }
}

TEST(Cli, MovingColliderRunsAndAMissingSequenceFileIsBadInput)
{
    TempDir dir("cli");
    const std::string scene = dir.write("m.json", tinyScene("m", 1, R"(, "colliders": [
        { "type": "box", "min": [0.2,0,0], "max": [0.3,0.1,0.3], "velocity": [1,0,0] } ])"));
    std::string out;
    EXPECT_EQ(runCli({"run", scene}, out, dir.path), 0) << out;
    const std::string seq = dir.write("s.json", tinyScene("s", 1, R"(, "colliders": [
        { "type": "vdb", "file": "rock.$F4.vdb", "grid": "rock" } ])"));
    EXPECT_EQ(runCli({"check", seq}, out, dir.path), 2);
    EXPECT_NE(out.find("colliders[0].file: no such file"), std::string::npos) << out;
    EXPECT_NE(out.find("rock.0001.vdb"), std::string::npos) << out;
    EXPECT_EQ(lineCount(out), 1) << out;
}

TEST(Cli, RunWritesCacheAndSaysWhere)
{
    TempDir dir("cli");
    const std::string scene = dir.write("tiny.json", tinyScene("tiny", 2));
    std::string out;
    ASSERT_EQ(runCli({"run", scene, "--out", (dir.path / "elsewhere").string(), "--threads", "1"},
                     out, dir.path), 0) << out;
    EXPECT_TRUE(fs::exists(dir.path / "elsewhere/tiny.0003.vdb")); // the start and 2 frames
    EXPECT_TRUE(fs::exists(dir.path / "elsewhere/report.json"));
    EXPECT_NE(out.find((dir.path / "elsewhere").string()), std::string::npos) << out;
    EXPECT_NE(out.find("frame 3/3"), std::string::npos) << out;  // log lines off a terminal
}

TEST(Cli, ResolutionScaleHalvesTheVoxelSize)
{
    TempDir dir("cli");
    const std::string scene = dir.write("tiny.json", tinyScene("tiny", 1));
    std::string out;
    ASSERT_EQ(runCli({"run", scene, "--resolution-scale", "2"}, out, dir.path), 0) << out;
    openvdb::io::File file((dir.path / "cache/tiny.0001.vdb").string());
    file.open();
    const auto grid = file.readGrid("surface");
    EXPECT_DOUBLE_EQ(grid->voxelSize()[0], 0.02);  // the scene's 0.04 m halved
    file.close();
    EXPECT_EQ(runCli({"run", scene, "--resolution-scale", "0"}, out, dir.path), 2) << out;
}

TEST(Cli, SolverBlowUpExitsOneAndKeepsNoNaNFrame)
{
    // Gravity beyond float range overflows the velocity on the first substep.
    TempDir dir("cli");
    const std::string scene = dir.write("nan.json",
        tinyScene("nan", 3, R"(, "physics": { "gravity": [0, -1e39, 0] })"));
    std::string out;
    EXPECT_EQ(runCli({"run", scene}, out, dir.path), 1) << out;
    EXPECT_NE(out.find("NaN"), std::string::npos) << out;
    // Frame 1 is the start, finite; the frame that blew up is not written.
    EXPECT_TRUE(fs::exists(dir.path / "cache/nan.0001.vdb"));
    EXPECT_FALSE(fs::exists(dir.path / "cache/nan.0002.vdb"));
}

TEST(Cli, InterruptExits130AndResumeFinishes)
{
    TempDir dir("cli");
    const std::string scene = dir.write("slow.json", slowScene());
    {
        Child c({"run", scene, "--frames", "6"}, dir.path / "run.log");
        ASSERT_TRUE(waitFor(dir.path / "cache/slow.0002.vdb", 300)) << c.output();
        kill(c.pid, SIGINT);
        EXPECT_EQ(c.wait(), 130) << c.output();
        EXPECT_NE(c.output().find("--resume"), std::string::npos);
    }
    expectAllFramesReadable(dir.path / "cache");
    for (const auto& e : fs::directory_iterator(dir.path / "cache"))
        EXPECT_NE(e.path().extension(), ".tmp") << e.path();  // nothing half-written remains
    std::string out;
    ASSERT_EQ(runCli({"run", scene, "--frames", "6", "--resume"}, out, dir.path), 0) << out;
    // The start (frame 1) and the 6 frames simulated.
    for (int f = 1; f <= 7; ++f)
        EXPECT_TRUE(fs::exists(dir.path / ("cache/slow.000" + std::to_string(f) + ".vdb")));
    EXPECT_FALSE(fs::exists(dir.path / "cache/slow.0008.vdb"));
}

TEST(Cli, KilledRunLeavesOnlyCompleteFrames)
{
    TempDir dir("cli");
    const std::string scene = dir.write("slow.json", slowScene());
    for (int attempt = 0; attempt < 3; ++attempt) {
        Child c({"run", scene, "--frames", "4"}, dir.path / "run.log");
        ASSERT_TRUE(waitFor(dir.path / "cache/slow.0001.vdb", 300)) << c.output();
        // Kill at varying moments, some of them while a frame is being written.
        std::this_thread::sleep_for(std::chrono::milliseconds(150 * attempt));
        kill(c.pid, SIGKILL);
        c.wait();
        expectAllFramesReadable(dir.path / "cache");
    }
}

TEST(Cli, DefaultSceneIsValid)
{
    TempDir dir("cli");
    std::string out;
    EXPECT_EQ(runCli({"check", std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/dam_break.json"}, out,
                     dir.path), 0) << out;
    EXPECT_NE(out.find("\"name\": \"dam_break\""), std::string::npos);
}

TEST(Cli, VerifyWritesBothShapesAndReportsJson)
{
    TempDir dir("cli_verify");
    std::string out;
    const std::string outDir = (dir.path / "v").string();
    ASSERT_EQ(runCli({"verify", "deformation", "--resolution", "16", "--method", "ls", "--out",
                      outDir, "--json"},
                     out, dir.path),
              0)
        << out;
    const nlohmann::json j = nlohmann::json::parse(out.substr(out.find('{')));
    EXPECT_EQ(j["case"], "deformation");
    EXPECT_EQ(j["method"], "ls");
    EXPECT_EQ(j["resolution"], 16);
    EXPECT_TRUE(std::isfinite(j["volume_change"].get<double>()));
    EXPECT_GE(j["shape_error"].get<double>(), 0.0);
    EXPECT_TRUE(fs::exists(outDir + "/initial.vdb"));
    EXPECT_TRUE(fs::exists(outDir + "/final.vdb"));
}

TEST(Cli, VerifyRejectsAnUnknownCaseAndATinyGrid)
{
    TempDir dir("cli_verify_bad");
    std::string out;
    EXPECT_EQ(runCli({"verify", "teapot"}, out, dir.path), 2) << out;
    EXPECT_NE(out.find("teapot"), std::string::npos) << out;
    EXPECT_EQ(runCli({"verify", "zalesak", "--resolution", "4"}, out, dir.path), 2) << out;
    EXPECT_NE(out.find("--resolution"), std::string::npos) << out;
}
