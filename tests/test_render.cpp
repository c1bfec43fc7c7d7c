// SPDX-License-Identifier: Apache-2.0
/// `spindrift render`: pictures checked against an independent pinhole projection, the run's
/// files and contact sheet layout, point splats and their depth test, and bad input.
#include "TestUtil.h"

#include <spindrift/Cache.h>
#include <spindrift/Render.h>

#include "io/PointsIO.h"
#include "io/Png.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace spindrift;
using namespace spindrift::test;

namespace {

constexpr int kW = 320, kH = 180;
constexpr float kDx = 0.02f;

/// The test camera: on the +z axis at height 0.4 looking down -z (y up), 40 degrees across.
RenderCamera axisCamera()
{
    RenderCamera c;
    c.given = true;
    c.eye = {0.0, 0.4, 4.0};
    c.target = {0.0, 0.4, 0.0};
    c.fovDegrees = 40;
    return c;
}

/// Raster position of @a p through axisCamera(), worked out by hand: x right, y down, pixel x
/// covering [x, x + 1).
void project(const openvdb::Vec3d& p, double& x, double& y)
{
    const double tanX = std::tan(20.0 * M_PI / 180.0), tanY = tanX * kH / kW;
    const double depth = 4.0 - p.z();
    x = (p.x() / depth / tanX + 1.0) * 0.5 * kW;
    y = (1.0 - (p.y() - 0.4) / depth / tanY) * 0.5 * kH;
}

openvdb::FloatGrid::Ptr sphere(const openvdb::Vec3f& centre, float radius)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, centre, kDx);
    g->setName("surface");
    return g;
}

/// A points grid `name` of spray particles at @a at, radius (pscale) @a r, as the cache writes.
openvdb::GridBase::Ptr pointsGrid(const std::vector<openvdb::Vec3f>& at, float r,
                                  const std::string& name)
{
    ParticleSet p;
    for (const auto& x : at) p.add(x, openvdb::Vec3f(0.0f), r, ParticleKind::Spray);
    auto xform = openvdb::math::Transform::createLinearTransform(kDx);
    return toPointsGrid(p, *xform, name, [](ParticleKind) { return true; }, false, true);
}

void writeVdb(const std::string& path, const openvdb::GridPtrVec& grids)
{
    openvdb::io::File(path).write(grids);
}

/// Liquid is the only strongly blue thing in a picture: the background and floor are near grey.
bool isLiquid(const uint8_t* p) { return int(p[2]) - int(p[0]) > 50; }
bool isWhite(const uint8_t* p) { return p[0] >= 245 && p[1] >= 245 && p[2] >= 245; }

struct Blob {
    int count = 0;
    double cx = 0, cy = 0;  ///< centroid of the pixel centres
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};

Blob liquid(const Image& im)
{
    Blob b;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            if (!isLiquid(im.at(x, y))) continue;
            ++b.count;
            b.cx += x + 0.5;
            b.cy += y + 0.5;
            b.x0 = std::min(b.x0, x);
            b.y0 = std::min(b.y0, y);
            b.x1 = std::max(b.x1, x);
            b.y1 = std::max(b.y1, y);
        }
    if (b.count) {
        b.cx /= b.count;
        b.cy /= b.count;
    }
    return b;
}

/// A cache `drop` of @a frames frames: a sphere of radius 0.2 moving from x = -0.5 to 0.5, plus
/// a checkpoint and a spray file that are not frames.
void writeCache(const fs::path& dir, int frames)
{
    fs::create_directories(dir);
    for (int f = 1; f <= frames; ++f) {
        const float x = frames > 1 ? -0.5f + float(f - 1) / float(frames - 1) : 0.0f;
        writeVdb(framePath(dir.string(), "drop", f), {sphere({x, 0.3f, 0.0f}, 0.2f)});
    }
    writeVdb(checkpointPath(dir.string()), {sphere({0.0f, 0.3f, 0.0f}, 0.2f)});
    writeVdb(sprayFramePath(dir.string(), "drop", 1),
             {pointsGrid({{0.0f, 0.6f, 0.0f}}, 0.01f, "spray")});
}

} // namespace

TEST(Render, SphereAppearsWhereItProjects)
{
    TempDir dir("render");
    const openvdb::Vec3f centre(0.6f, 0.4f, 0.0f);
    const float radius = 0.25f;
    const std::string file = (dir.path / "ball.0001.vdb").string();
    writeVdb(file, {sphere(centre, radius)});

    const Image im = renderFrameImage(file, axisCamera(), kW, kH);
    ASSERT_EQ(im.width, kW);
    ASSERT_EQ(im.height, kH);
    const Blob b = liquid(im);
    double px, py;
    project(centre, px, py);
    EXPECT_NEAR(b.cx, px, 2.0);
    EXPECT_NEAR(b.cy, py, 2.0);
    // The disc's area: its image-plane radius is tan(asin(r / d)) at distance d = 4.
    const double rPixels = std::tan(std::asin(radius / 4.0)) / std::tan(20.0 * M_PI / 180.0) *
                           0.5 * kW;
    EXPECT_NEAR(b.count, M_PI * rPixels * rPixels, 0.15 * M_PI * rPixels * rPixels);
}

TEST(Render, MovingTheSphereMovesItsImage)
{
    TempDir dir("render");
    const std::string right = (dir.path / "r.0001.vdb").string();
    const std::string left = (dir.path / "l.0001.vdb").string();
    writeVdb(right, {sphere({0.6f, 0.4f, 0.0f}, 0.25f)});
    writeVdb(left, {sphere({-0.6f, 0.4f, 0.0f}, 0.25f)});
    const Blob r = liquid(renderFrameImage(right, axisCamera(), kW, kH));
    const Blob l = liquid(renderFrameImage(left, axisCamera(), kW, kH));
    double px, py;
    project({-0.6, 0.4, 0.0}, px, py);
    EXPECT_NEAR(l.cx, px, 2.0);
    EXPECT_GT(r.cx, 0.5 * kW + 40);
    EXPECT_LT(l.cx, 0.5 * kW - 40);
    EXPECT_NEAR(r.cx - 0.5 * kW, 0.5 * kW - l.cx, 2.0);  // mirror images
    EXPECT_NEAR(r.cy, l.cy, 1.0);
}

TEST(Render, EmptySurfaceShowsNoLiquid)
{
    TempDir dir("render");
    auto empty = openvdb::FloatGrid::create(3 * kDx);
    empty->setTransform(openvdb::math::Transform::createLinearTransform(kDx));
    empty->setGridClass(openvdb::GRID_LEVEL_SET);
    empty->setName("surface");
    const std::string file = (dir.path / "dry.0001.vdb").string();
    writeVdb(file, {empty});
    const Image im = renderFrameImage(file, axisCamera(), kW, kH);
    EXPECT_EQ(liquid(im).count, 0);
}

TEST(Render, SprayInFrontShowsWhiteAndSprayBehindTheSurfaceIsHidden)
{
    TempDir dir("render");
    const openvdb::Vec3f front(-0.6f, 0.9f, 0.0f);     // over the background
    const openvdb::Vec3f behind(0.6f, 0.4f, -1.0f);    // straight behind the sphere
    const openvdb::Vec3f companion(0.0f, 1.0f, 0.0f);  // in spray.0001's own file
    const std::string file = framePath(dir.path.string(), "splash", 1);
    writeVdb(file,
             {sphere({0.6f, 0.4f, 0.0f}, 0.25f), pointsGrid({front, behind}, 0.01f, "spray")});
    writeVdb(sprayFramePath(dir.path.string(), "splash", 1),
             {pointsGrid({companion}, 0.01f, "spray")});

    const Image im = renderFrameImage(file, axisCamera(), kW, kH);
    double x, y;
    project(front, x, y);
    EXPECT_TRUE(isWhite(im.at(int(x), int(y)))) << x << "," << y;
    EXPECT_FALSE(isWhite(im.at(int(x) + 6, int(y))));  // a splat, not a white picture
    project(companion, x, y);
    EXPECT_TRUE(isWhite(im.at(int(x), int(y)))) << x << "," << y;
    project(behind, x, y);
    EXPECT_FALSE(isWhite(im.at(int(x), int(y))));
    EXPECT_TRUE(isLiquid(im.at(int(x), int(y))));
}

TEST(Render, RunWritesOnePngPerFrameAndAContactSheetInAGrid)
{
    TempDir dir("render");
    writeCache(dir.path, 7);
    RenderOptions o;
    o.cacheDir = dir.path.string();
    o.width = kW;
    o.height = kH;
    int calls = 0;
    o.onFrame = [&](int i, int n, const std::string& png) {
        ++calls;
        EXPECT_EQ(i, calls);
        EXPECT_EQ(n, 7);
        EXPECT_TRUE(fs::exists(png));
    };
    const RenderResult r = runRender(o);
    EXPECT_EQ(r.name, "drop");
    EXPECT_EQ(r.frames, 7);
    EXPECT_EQ(calls, 7);
    EXPECT_EQ(r.outDir, (dir.path / "render").string());
    for (int f = 1; f <= 7; ++f) {
        char name[32];
        std::snprintf(name, sizeof(name), "drop.%04d.png", f);
        const Image im = readPng((dir.path / "render" / name).string());
        EXPECT_EQ(im.width, kW);
        EXPECT_EQ(im.height, kH);
    }
    // 7 thumbnails 240 x 135 (the frames' 16:9) in rows of 6: 2 rows, 4 px gaps.
    const Image sheet = readPng(r.contactSheet);
    EXPECT_EQ(r.contactSheet, (dir.path / "render" / "contact_sheet.png").string());
    EXPECT_EQ(sheet.width, 6 * 240 + 7 * 4);
    EXPECT_EQ(sheet.height, 2 * 135 + 3 * 4);
}

TEST(Render, FrameRangeRendersOnlyThoseFrames)
{
    TempDir dir("render");
    writeCache(dir.path, 4);
    RenderOptions o;
    o.cacheDir = dir.path.string();
    o.outDir = (dir.path / "pics").string();
    o.first = 2;
    o.last = 3;
    o.width = kW;
    o.height = kH;
    const RenderResult r = runRender(o);
    EXPECT_EQ(r.frames, 2);
    EXPECT_FALSE(fs::exists(dir.path / "pics" / "drop.0001.png"));
    EXPECT_TRUE(fs::exists(dir.path / "pics" / "drop.0002.png"));
    EXPECT_TRUE(fs::exists(dir.path / "pics" / "drop.0003.png"));
    EXPECT_FALSE(fs::exists(dir.path / "pics" / "drop.0004.png"));
    const Image sheet = readPng(r.contactSheet);
    EXPECT_EQ(sheet.width, 2 * 240 + 3 * 4);
    EXPECT_EQ(sheet.height, 135 + 2 * 4);

    o.first = 8;
    o.last = 9;
    EXPECT_THROW(runRender(o), InputError);
}

TEST(Render, AutoCameraIsOneForTheRunAndFramesAllTheLiquid)
{
    TempDir dir("render");
    writeCache(dir.path, 3);
    RenderOptions o;
    o.cacheDir = dir.path.string();
    o.width = kW;
    o.height = kH;
    const RenderResult r = runRender(o);
    ASSERT_EQ(r.frames, 3);
    double last = -1;
    for (int f = 1; f <= 3; ++f) {
        char name[32];
        std::snprintf(name, sizeof(name), "drop.%04d.png", f);
        const Blob b = liquid(readPng((dir.path / "render" / name).string()));
        ASSERT_GT(b.count, 200) << f;
        // Whole, not cut by the frame, and not a speck.
        EXPECT_GT(b.x0, 2);
        EXPECT_GT(b.y0, 2);
        EXPECT_LT(b.x1, kW - 3);
        EXPECT_LT(b.y1, kH - 3);
        EXPECT_GT(b.y1 - b.y0, kH / 8);
        // The sphere moves +x and the camera does not follow it.
        EXPECT_GT(b.cx, last + 10) << f;
        last = b.cx;
    }
}

TEST(Render, PreviewWritesOnePngOfTheGivenSize)
{
    TempDir dir("render");
    writeCache(dir.path, 1);
    const std::string png = (dir.path / "preview" / "drop.0001.png").string();
    renderFramePreview(framePath(dir.path.string(), "drop", 1), png, RenderCamera(), 64, 36);
    const Image im = readPng(png);
    EXPECT_EQ(im.width, 64);
    EXPECT_EQ(im.height, 36);
    EXPECT_GT(liquid(im).count, 0);
}

TEST(Render, MissingFolderOrNoFramesIsInputError)
{
    TempDir dir("render");
    RenderOptions o;
    o.cacheDir = (dir.path / "nope").string();
    EXPECT_THROW(runRender(o), InputError);
    o.cacheDir = dir.path.string();
    EXPECT_THROW(runRender(o), InputError);
    // A checkpoint and a spray file are not frames.
    writeVdb(checkpointPath(dir.path.string()), {sphere({0.0f, 0.0f, 0.0f}, 0.2f)});
    writeVdb(sprayFramePath(dir.path.string(), "drop", 1),
             {pointsGrid({{0.0f, 0.0f, 0.0f}}, 0.01f, "spray")});
    EXPECT_THROW(runRender(o), InputError);
}

TEST(Render, FrameWithoutSurfaceIsInputErrorNamingTheFile)
{
    TempDir dir("render");
    auto vel = openvdb::Vec3fGrid::create();
    vel->setName("vel");
    const std::string file = framePath(dir.path.string(), "drop", 1);
    writeVdb(file, {vel});
    RenderOptions o;
    o.cacheDir = dir.path.string();
    try {
        runRender(o);
        FAIL() << "no InputError";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
    EXPECT_THROW(renderFrameImage(file, RenderCamera(), kW, kH), InputError);
}

TEST(Render, CameraAndFrameFlagsParseOrNameTheFlag)
{
    const RenderCamera c = parseCamera("1,2,3,0,0.5,-1");
    EXPECT_TRUE(c.given);
    EXPECT_EQ(c.eye[2], 3.0);
    EXPECT_EQ(c.target[1], 0.5);
    EXPECT_EQ(c.fovDegrees, 40.0);
    EXPECT_EQ(parseCamera("1,2,3,0,0,0,25").fovDegrees, 25.0);
    for (const char* bad : {"1,2,3", "1,2,3,4,5,x", "1,2,3,1,2,3", "0,0,1,0,0,0,0",
                            "0,0,1,0,0,0,180", "0,0,1,0,0,0,nan", "1,2,3,4,5,6,7,8"}) {
        try {
            parseCamera(bad);
            ADD_FAILURE() << bad;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("--camera"), std::string::npos) << e.what();
        }
    }
    int first = 0, last = 0;
    parseFrameRange("2-5", first, last);
    EXPECT_EQ(first, 2);
    EXPECT_EQ(last, 5);
    parseFrameRange("7", first, last);
    EXPECT_EQ(first, 7);
    EXPECT_EQ(last, 7);
    for (const char* bad : {"", "5-2", "0-3", "a-b", "2-", "-3", "1-2-3", "2.5-4"}) {
        try {
            parseFrameRange(bad, first, last);
            ADD_FAILURE() << bad;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("--frames"), std::string::npos) << e.what();
        }
    }
}

TEST(Render, CliRendersWithoutASceneAndRefusesBadInputWithExitTwo)
{
    TempDir dir("render");
    writeCache(dir.path / "cache", 2);
    std::string out;
    const std::string cache = (dir.path / "cache").string();
    ASSERT_EQ(runCli({"render", cache, "--width", "64", "--height", "36"}, out, dir.path), 0)
        << out;
    EXPECT_NE(out.find("render frame 2/2 -> "), std::string::npos) << out;
    EXPECT_NE(out.find("contact_sheet.png"), std::string::npos) << out;
    EXPECT_TRUE(fs::exists(dir.path / "cache" / "render" / "drop.0002.png"));

    EXPECT_EQ(runCli({"render", (dir.path / "none").string()}, out, dir.path), 2);
    EXPECT_EQ(out.rfind("spindrift: render: ", 0), 0u) << out;
    EXPECT_EQ(runCli({"render", cache, "--frames", "3-1"}, out, dir.path), 2);
    EXPECT_NE(out.find("--frames"), std::string::npos) << out;
    EXPECT_EQ(runCli({"render", cache, "--camera", "1,2,3"}, out, dir.path), 2);
    EXPECT_NE(out.find("--camera"), std::string::npos) << out;
}

TEST(Render, FarFieldSeaShowsWhereTheWindowMaskIsUnderOneHalf)
{
    // Surface spheres (r 0.15) at x = -0.5 and +0.5; `ocean` spheres (r 0.25) at the same
    // places; `window_mask` 1 over x < 0 (the window), 0 beyond. The picture must show the
    // surface's small disc on the left and the sea's large one on the right; without the mask
    // the sea is not drawn.
    TempDir dir("render");
    auto surface = sphere({-0.5f, 0.4f, 0.0f}, 0.15f);
    openvdb::tools::csgUnion(*surface, *sphere({0.5f, 0.4f, 0.0f}, 0.15f));
    auto ocean = sphere({-0.5f, 0.4f, 0.0f}, 0.25f);
    openvdb::tools::csgUnion(*ocean, *sphere({0.5f, 0.4f, 0.0f}, 0.25f));
    ocean->setName("ocean");
    auto mask = openvdb::FloatGrid::create(0.0f);
    mask->setTransform(openvdb::math::Transform::createLinearTransform(kDx));
    mask->tree().sparseFill(openvdb::CoordBBox(openvdb::Coord(-60, -10, -30),
                                               openvdb::Coord(-1, 50, 30)), 1.0f, true);
    mask->setName("window_mask");
    mask->setGridClass(openvdb::GRID_FOG_VOLUME);
    const std::string with = (dir.path / "sea.0001.vdb").string();
    const std::string without = (dir.path / "nomask.0001.vdb").string();
    writeVdb(with, {surface, ocean, mask});
    writeVdb(without, {surface, ocean});

    // Liquid pixels across the row through the spheres' centres, left and right of the middle.
    auto widths = [&](const Image& im) {
        double x, y;
        project({0.0, 0.4, 0.0}, x, y);
        const int row = int(y);
        std::pair<int, int> w{0, 0};
        for (int i = 0; i < kW; ++i)
            if (isLiquid(im.at(i, row))) (i < kW / 2 ? w.first : w.second)++;
        return w;
    };
    const double pixelsPerRadius = 1.0 / 4.0 / std::tan(20.0 * M_PI / 180.0) * 0.5 * kW;
    const auto [left, right] = widths(renderFrameImage(with, axisCamera(), kW, kH));
    EXPECT_NEAR(left, 2 * 0.15 * pixelsPerRadius, 3.0);
    EXPECT_NEAR(right, 2 * 0.25 * pixelsPerRadius, 3.0);
    const auto [left0, right0] = widths(renderFrameImage(without, axisCamera(), kW, kH));
    EXPECT_NEAR(left0, 2 * 0.15 * pixelsPerRadius, 3.0);
    EXPECT_NEAR(right0, 2 * 0.15 * pixelsPerRadius, 3.0);
}
