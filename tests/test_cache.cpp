// SPDX-License-Identifier: Apache-2.0
/// Cache layout, metadata, run report and resume equivalence, through the library's runScene.
#include "TestUtil.h"

#include <spindrift/Cache.h>
#include <spindrift/Run.h>

#include "io/FrameWriter.h"

#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/tools/Composite.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <thread>
#include <vector>

using namespace spindrift;
using namespace spindrift::test;

namespace {

openvdb::GridPtrVecPtr readAll(const std::string& path, openvdb::MetaMap::Ptr* meta = nullptr)
{
    openvdb::io::File f(path);
    f.open(false);
    auto grids = f.getGrids();
    if (meta) *meta = f.getMetadata();
    f.close();
    return grids;
}

template<typename GridT>
typename GridT::Ptr gridNamed(const openvdb::GridPtrVec& grids, const std::string& name)
{
    for (auto& g : grids)
        if (g->getName() == name) return openvdb::gridPtrCast<GridT>(g);
    return nullptr;
}

/// Largest |a - b| over the union of both grids' active voxels.
template<typename GridT>
double maxDifference(const GridT& a, const GridT& b)
{
    double m = 0;
    auto acc = b.getConstAccessor();
    for (auto it = a.cbeginValueOn(); it; ++it)
        m = std::max(m, double(openvdb::math::Abs(*it - acc.getValue(it.getCoord())).length()));
    auto accA = a.getConstAccessor();
    for (auto it = b.cbeginValueOn(); it; ++it)
        m = std::max(m, double(openvdb::math::Abs(*it - accA.getValue(it.getCoord())).length()));
    return m;
}
template<>
double maxDifference(const openvdb::FloatGrid& a, const openvdb::FloatGrid& b)
{
    double m = 0;
    auto accB = b.getConstAccessor(), accA = a.getConstAccessor();
    for (auto it = a.cbeginValueOn(); it; ++it)
        m = std::max(m, double(std::abs(*it - accB.getValue(it.getCoord()))));
    for (auto it = b.cbeginValueOn(); it; ++it)
        m = std::max(m, double(std::abs(*it - accA.getValue(it.getCoord()))));
    return m;
}

} // namespace

TEST(Cache, FramesCarryNamedGridsClassesTransformAndMetadata)
{
    TempDir dir("cache");
    const Scene scene = loadScene(dir.write("tiny.json", tinyScene("tiny", 2)));
    const RunResult r = runScene(scene, {});
    // Two frames simulated: frame 1 is the start (t = 0), frames 2 and 3 follow.
    ASSERT_EQ(r.lastFrame, 3);
    EXPECT_EQ(r.outDir, (dir.path / "cache").string());

    for (int frame = 1; frame <= 3; ++frame) {
        const std::string path = framePath(r.outDir, "tiny", frame);
        ASSERT_TRUE(fs::exists(path)) << path;
        openvdb::MetaMap::Ptr meta;
        auto grids = readAll(path, &meta);
        auto surface = gridNamed<openvdb::FloatGrid>(*grids, "surface");
        auto vel = gridNamed<openvdb::Vec3fGrid>(*grids, "vel");
        auto mac = gridNamed<openvdb::Vec3fGrid>(*grids, "vel_mac");
        auto pressure = gridNamed<openvdb::FloatGrid>(*grids, "pressure");
        ASSERT_TRUE(surface && vel && mac && pressure);
        // On the liquid cells, once a step has solved for it (frame 1 is the start).
        EXPECT_EQ(pressure->activeVoxelCount() > 0, frame > 1);
        EXPECT_EQ(gridNamed<openvdb::FloatGrid>(*grids, "collider"), nullptr); // not requested
        EXPECT_EQ(surface->getGridClass(), openvdb::GRID_LEVEL_SET);
        EXPECT_EQ(mac->getGridClass(), openvdb::GRID_STAGGERED);
        EXPECT_NE(vel->getGridClass(), openvdb::GRID_STAGGERED);
        // Voxel size matches the scene; cell (0,0,0) is centred half a voxel inside the domain.
        EXPECT_NEAR(surface->voxelSize()[0], 0.04, 1e-12);
        const openvdb::Vec3d c = surface->transform().indexToWorld(openvdb::Coord(0));
        EXPECT_NEAR(c.x(), 0.02, 1e-12);
        EXPECT_NEAR(c.y(), 0.02, 1e-12);
        EXPECT_TRUE(surface->transform() == vel->transform());
        EXPECT_EQ(meta->metaValue<int32_t>("frame"), frame);
        EXPECT_NEAR(meta->metaValue<double>("time"), (frame - 1) / 24.0, 1e-9);
        EXPECT_EQ(meta->metaValue<double>("fps"), 24.0);
        EXPECT_EQ(meta->metaValue<double>("voxel_size"), 0.04);
        EXPECT_EQ(meta->metaValue<std::string>("scene_name"), "tiny");
        EXPECT_EQ(meta->metaValue<std::string>("solver_version").rfind("spindrift ", 0), 0u);
    }
    // Framing: 4-digit padding starting at 0001, and nothing else that looks like a frame.
    EXPECT_TRUE(fs::exists(dir.path / "cache/tiny.0001.vdb"));
    EXPECT_FALSE(fs::exists(dir.path / "cache/tiny.0000.vdb"));
    EXPECT_FALSE(fs::exists(dir.path / "cache/tiny.0004.vdb"));
}

TEST(Cache, CellCentredVelocityIsTheMeanOfTheTwoFaces)
{
    TempDir dir("vel");
    const Scene scene = loadScene(dir.write("tiny.json", tinyScene("tiny", 1)));
    const RunResult r = runScene(scene, {});
    auto grids = readAll(framePath(r.outDir, "tiny", 1));
    auto vel = gridNamed<openvdb::Vec3fGrid>(*grids, "vel");
    auto mac = gridNamed<openvdb::Vec3fGrid>(*grids, "vel_mac");
    auto m = mac->getConstAccessor();
    int checked = 0;
    for (auto it = vel->cbeginValueOn(); it; ++it, ++checked) {
        const openvdb::Coord ijk = it.getCoord();
        for (int a = 0; a < 3; ++a) {
            openvdb::Coord up = ijk;
            up[a] += 1;
            EXPECT_NEAR((*it)[a], 0.5f * (m.getValue(ijk)[a] + m.getValue(up)[a]), 1e-6);
        }
    }
    EXPECT_GT(checked, 0);
}

TEST(Report, ListsEveryFrameWithStageTimesAndDiagnostics)
{
    TempDir dir("report");
    const Scene scene = loadScene(dir.write("tiny.json", tinyScene("tiny", 3)));
    const RunResult r = runScene(scene, {});
    std::ifstream in(fs::path(r.outDir) / "report.json");
    const nlohmann::json report = nlohmann::json::parse(in);
    // The start (frame 1, t = 0, no substep) and the three frames simulated.
    ASSERT_EQ(report["frames"].size(), 4u);
    EXPECT_EQ(report["scene"], "tiny");
    for (int i = 0; i < 4; ++i) {
        const auto& f = report["frames"][i];
        EXPECT_EQ(f["frame"], i + 1);
        EXPECT_NEAR(f["time"].get<double>(), i / 24.0, 1e-9);
        EXPECT_EQ(f["substeps"].get<int>() >= 1, i > 0);
        EXPECT_EQ(f["stage_seconds"].contains("advect"), i > 0);
        EXPECT_GT(f["liquid_volume"].get<double>(), 0.0);
        EXPECT_GT(f["peak_memory_mb"].get<double>(), 0.0);
        EXPECT_TRUE(f.contains("pressure") && f["pressure"].contains("iterations"));
        EXPECT_TRUE(f["particles"].contains("spray"));
    }
    // Initial column is 0.16 x 0.16 x 0.32 m; the reported volume at frames 1 (the start) and 2
    // is that volume to within a few percent (level-set discretisation on 4 cm voxels).
    for (int i : {0, 1})
        EXPECT_NEAR(report["frames"][i]["liquid_volume"].get<double>(), 0.16 * 0.16 * 0.32,
                    0.1 * 0.16 * 0.16 * 0.32);
}

TEST(Resume, ResumedRunReproducesUninterruptedFrames)
{
    TempDir a("resumeA"), b("resumeB");
    const Scene sa = loadScene(a.write("tiny.json", tinyScene("tiny", 4)));
    const Scene sb = loadScene(b.write("tiny.json", tinyScene("tiny", 4)));
    runScene(sa, {});

    RunOptions firstHalf;
    firstHalf.frames = 2;
    runScene(sb, firstHalf);
    ASSERT_FALSE(fs::exists(framePath(sb.output.dir, "tiny", 4)));
    RunOptions rest;
    rest.resume = true;
    const RunResult r = runScene(sb, rest);
    EXPECT_EQ(r.firstFrame, 4);
    EXPECT_EQ(r.lastFrame, 5);

    for (int frame = 4; frame <= 5; ++frame) {
        auto ga = readAll(framePath(sa.output.dir, "tiny", frame));
        auto gb = readAll(framePath(sb.output.dir, "tiny", frame));
        auto phiA = gridNamed<openvdb::FloatGrid>(*ga, "surface");
        auto phiB = gridNamed<openvdb::FloatGrid>(*gb, "surface");
        auto uA = gridNamed<openvdb::Vec3fGrid>(*ga, "vel_mac");
        auto uB = gridNamed<openvdb::Vec3fGrid>(*gb, "vel_mac");
        EXPECT_EQ(phiA->activeVoxelCount(), phiB->activeVoxelCount());
        // Same frames to within floating-point reordering of parallel sums.
        EXPECT_LT(maxDifference(*phiA, *phiB), 1e-5) << "frame " << frame;
        EXPECT_LT(maxDifference(*uA, *uB), 1e-4) << "frame " << frame;
    }
    std::ifstream in(fs::path(sb.output.dir) / "report.json");
    EXPECT_EQ(nlohmann::json::parse(in)["frames"].size(), 5u);
}

TEST(Resume, CheckpointOfAnotherSceneIsRefused)
{
    TempDir dir("resumeOther");
    const Scene s = loadScene(dir.write("tiny.json", tinyScene("tiny", 1)));
    runScene(s, {});
    Scene changed = s;
    changed.physics.gravity = {0, -1.62, 0};
    RunOptions resume;
    resume.resume = true;
    try {
        runScene(changed, resume);
        FAIL() << "expected InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("different scene"), std::string::npos) << e.what();
    }
}

TEST(Resume, NothingToResumeIsBadInput)
{
    TempDir dir("resumeNone");
    const Scene s = loadScene(dir.write("tiny.json", tinyScene("tiny", 1)));
    RunOptions resume;
    resume.resume = true;
    EXPECT_THROW(runScene(s, resume), InputError);
}

TEST(FrameWriter, JobsRunInOrderOneAtATimeAndAllBeforeFinishReturns)
{
    std::vector<int> order;
    std::atomic<int> running{0}, overlap{0};
    FrameWriter writer;
    for (int i = 0; i < 5; ++i)
        writer.submit([&, i] {
            if (running.fetch_add(1) != 0) overlap.fetch_add(1);
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
            order.push_back(i);
            running.fetch_sub(1);
        });
    writer.finish();
    EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
    EXPECT_EQ(overlap.load(), 0);
}

namespace {
/// A job that takes @a ms milliseconds, then sets @a done.
std::function<void()> slowJob(std::atomic<bool>& done, int ms)
{
    return [&done, ms] {
        std::this_thread::sleep_for(std::chrono::milliseconds(ms));
        done = true;
    };
}
} // namespace

TEST(FrameWriter, SubmitWaitsForThePreviousJobSoOneFramesCopiesAreHeldAtMost)
{
    std::atomic<bool> firstDone{false};
    FrameWriter writer;
    writer.submit(slowJob(firstDone, 50));
    writer.submit([] {});
    // The second submit returned: the first job had finished (and released what it held).
    EXPECT_TRUE(firstDone.load());
    writer.finish();
}

TEST(FrameWriter, AFailedJobStopsTheJobsAfterItAndIsRethrown)
{
    FrameWriter writer;
    bool later = false;
    writer.submit([] { throw std::runtime_error("cannot write frame 3"); });
    try {
        writer.submit([&] { later = true; });
        FAIL() << "expected the first job's error";
    } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "cannot write frame 3");
    }
    EXPECT_THROW(writer.finish(), std::runtime_error);
    EXPECT_FALSE(later);
}

TEST(FrameWriter, DestroyingItPublishesTheJobInHand)
{
    std::atomic<bool> done{false};
    {
        FrameWriter writer;
        writer.submit(slowJob(done, 30));
    }
    EXPECT_TRUE(done.load());
}

TEST(Cache, EachFrameIsReportedOnlyOnceItsFileAndCheckpointAreInPlace)
{
    TempDir dir("cacheReported");
    const Scene scene = loadScene(dir.write("tiny.json", tinyScene("tiny", 3)));
    std::vector<int> reported;
    RunOptions options;
    options.onFrame = [&](const FrameStats& stats, const std::string& file) {
        reported.push_back(stats.frame);
        EXPECT_EQ(file, framePath(scene.output.dir, "tiny", stats.frame));
        openvdb::MetaMap::Ptr meta, checkpointMeta;
        readAll(file, &meta);
        EXPECT_EQ(meta->metaValue<int32_t>("frame"), stats.frame);
        readAll(checkpointPath(scene.output.dir), &checkpointMeta);
        EXPECT_EQ(checkpointMeta->metaValue<int32_t>("frame"), stats.frame);
        std::ifstream in(fs::path(scene.output.dir) / "report.json");
        EXPECT_EQ(nlohmann::json::parse(in)["frames"].size(), size_t(stats.frame));
    };
    const RunResult r = runScene(scene, options);
    EXPECT_EQ(r.lastFrame, 4);
    EXPECT_EQ(reported, (std::vector<int>{1, 2, 3, 4}));
}
