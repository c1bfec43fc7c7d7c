// SPDX-License-Identifier: Apache-2.0
/// The liquid off its target gets one warning, on the progress output and in report.json,
/// saying by how much, where and what helps; a run that holds its liquid says nothing.
#include "core/VolumeWatch.h"
#include "core/Fields.h"
#include "TestUtil.h"

#include <spindrift/Run.h>
#include <spindrift/Simulation.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

using namespace spindrift;
using spindrift::test::TempDir;

namespace {

/// The issue's case: a 0.1 x 0.2 x 0.1 m column collapsing in a corner of a 40 x 30 x 10 m
/// domain at 1 cm, coupling off, spreads into a sheet under a cell thick by 0.4 s.
Scene collapsingColumn()
{
    return parseScene(R"({ "name": "column",
        "domain": { "min": [0,0,0], "max": [40,30,10], "voxel_size": 0.01,
          "boundary": { "x-": "wall", "x+": "wall", "y-": "wall", "y+": "open",
                        "z-": "wall", "z+": "wall" } },
        "time": { "fps": 24, "frames": 12 },
        "physics": { "gravity": [0, -9.81, 0] },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.1,0.2,0.1] } ] },
        "spray": { "coupling": "off" },
        "output": { "channels": ["surface"] } })",
                      "/");
}

nlohmann::json runReport(const Scene& scene, const TempDir& dir)
{
    RunOptions options;
    options.outDir = (dir.path / "cache").string();
    const RunResult r = runScene(scene, options);
    std::ifstream in(std::filesystem::path(r.outDir) / "report.json");
    return nlohmann::json::parse(in);
}

/// The first frame whose liquid is off its target by more than @a fraction, from the report's
/// own volumes; 0 if none.
int firstFrameOff(const nlohmann::json& report, double fraction)
{
    for (const auto& f : report["frames"]) {
        const double held = f["liquid_volume"].get<double>();
        const double target = f["volume_control"]["target"].get<double>();
        if (std::abs(held / target - 1) > fraction) return f["frame"].get<int>();
    }
    return 0;
}

} // namespace

TEST(VolumeWatch, ASheetSpreadThinnerThanACellIsToldOnceAtTheFirstFrameOffTarget)
{
    TempDir dir("watch_sheet");
    const nlohmann::json report = runReport(collapsingColumn(), dir);
    const int off = firstFrameOff(report, 0.03);
    ASSERT_GT(off, 0) << "the sheet no longer loses its liquid: the case tests nothing";
    int told = 0;
    for (const auto& w : report["warnings"]) {
        const std::string text = w.get<std::string>();
        if (text.find("its target") == std::string::npos) continue;
        ++told;
        EXPECT_EQ(text.rfind("frame " + std::to_string(off) + ":", 0), 0u) << text;
        EXPECT_NE(text.find("below its target"), std::string::npos) << text;
        EXPECT_NE(text.find("spread thin"), std::string::npos) << text;
        EXPECT_NE(text.find("domain.voxel_size"), std::string::npos) << text;
        EXPECT_NE(text.find("two_way"), std::string::npos) << text;
    }
    EXPECT_EQ(told, 1) << "one warning a run; report.json lists every frame's volumes";
}

TEST(VolumeWatch, WarnErrorZeroKeepsTheRunQuietAndANegativeOneIsBadInput)
{
    TempDir dir("watch_off");
    Scene scene = collapsingColumn();
    scene.liquid.volumeControl.warnError = 0;
    const nlohmann::json report = runReport(scene, dir);
    ASSERT_GT(firstFrameOff(report, 0.03), 0);
    for (const auto& w : report["warnings"])
        EXPECT_EQ(w.get<std::string>().find("its target"), std::string::npos);
    try {
        parseScene(R"({ "domain": { "min": [0,0,0], "max": [1,1,1], "voxel_size": 0.1 },
                        "liquid": { "volume_control": { "warn_error": -0.1 } } })",
                   "/");
        FAIL() << "a negative warn_error parsed";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("liquid.volume_control.warn_error"), std::string::npos)
            << e.what();
    }
}

TEST(VolumeWatch, TheDefaultDamBreakHoldsItsLiquidAndSaysNothing)
{
    TempDir dir("watch_dam");
    Scene scene = loadScene(std::string(SPINDRIFT_SOURCE_DIR) + "/scenes/dam_break.json");
    scene.output.channels = {"surface"};
    const nlohmann::json report = runReport(scene, dir);
    EXPECT_EQ(firstFrameOff(report, 0.03), 0);
    for (const auto& w : report["warnings"])
        EXPECT_EQ(w.get<std::string>().find("its target"), std::string::npos) << w;
}

TEST(VolumeWatch, ContactCountsTheFacesOfABoxAgainstAirAndAgainstACollider)
{
    // A box of liquid 10 x 4 x 6 cells (centres inside it are liquid) away from every wall:
    // its free faces are 2 (10*4 + 4*6 + 10*6) = 248. A collider over its last two columns
    // leaves 8 x 4 x 6 cells: 2 (8*4 + 4*6 + 8*6) - 24 = 184 free faces, 24 against the solid.
    const char* json = R"({ "name": "box",
        "domain": { "min": [0,0,0], "max": [0.2,0.2,0.2], "voxel_size": 0.01 },
        "liquid": { "initial": [ { "type": "box", "min": [0.04,0.04,0.04],
                                   "max": [0.14,0.08,0.10] } ] },
        "colliders": [ %s ] })";
    const double face = 1e-4;
    {
        char buf[1024];
        std::snprintf(buf, sizeof(buf), json, "");
        const SimState s = makeInitialState(parseScene(buf, "/"));
        const LiquidContact c = liquidContact(s);
        EXPECT_NEAR(c.freeArea, 248 * face, 1e-9);
        EXPECT_EQ(c.colliderArea, 0);
    }
    {
        char buf[1024];
        std::snprintf(buf, sizeof(buf), json,
                      R"({ "type": "box", "min": [0.12,0,0], "max": [0.3,0.3,0.3] })");
        const SimState s = makeInitialState(parseScene(buf, "/"));
        const LiquidContact c = liquidContact(s);
        EXPECT_NEAR(c.freeArea, 184 * face, 1e-9);
        EXPECT_NEAR(c.colliderArea, 24 * face, 1e-9);
    }
}

TEST(VolumeWatch, StageVolumeChangesAddUpToEachFramesChange)
{
    // output.stage_volumes: the changes each stage made, summed, are the frame's change (the
    // same measure before and after), and volume comes only from the stages that move liquid.
    Scene scene = collapsingColumn();
    scene.output.stageVolumes = true;
    Simulation sim(scene);
    double before = liquidVolume(sim.state());
    for (int f = 0; f < 4; ++f) {
        const FrameStats s = sim.advanceFrame();
        ASSERT_EQ(s.stageVolumes.size(), sim.stageNames().size());
        double sum = 0;
        for (size_t i = 0; i < s.stageVolumes.size(); ++i) {
            EXPECT_EQ(s.stageVolumes[i].stage, sim.stageNames()[i]);
            sum += s.stageVolumes[i].liquid;
            if (s.stageVolumes[i].stage == "applyForces" || s.stageVolumes[i].stage == "project")
                EXPECT_EQ(s.stageVolumes[i].liquid, 0.0) << s.stageVolumes[i].stage;
        }
        EXPECT_NEAR(sum, s.liquidVolume - before, 1e-12);
        before = s.liquidVolume;
    }
}
