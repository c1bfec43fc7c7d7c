// SPDX-License-Identifier: Apache-2.0
/// @file test_scene.cpp
/// @brief Scene-file parsing, validation, path resolution and serialisation.

#include <spindrift/Scene.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

using namespace spindrift;
namespace fs = std::filesystem;

namespace {

const char* const kDamBreak = R"({ "name": "dam_break",
  "domain": { "min": [0,0,0], "max": [1.6,0.6,0.6], "voxel_size": 0.01,
              "boundary": { "x-": "wall", "x+": "wall", "y-": "wall", "y+": "open",
                            "z-": "wall", "z+": "wall" } },
  "time": { "fps": 24, "frames": 48, "cfl": 1.0, "max_substeps": 20 },
  "physics": { "gravity": [0, -9.81, 0], "density": 1000, "vorticity": 0 },
  "solver": { "velocity_advection": "maccormack", "maccormack_band": 3, "pressure_tolerance": 1e-6,
              "pressure_max_iterations": 500, "preconditioner": "ic", "extrapolation_cells": 0 },
  "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.6],
                             "velocity": [0,0,0] },
                           { "type": "sphere", "center": [1,0.3,0.3], "radius": 0.1 },
                           { "type": "vdb", "file": "shape.vdb", "grid": "surface" } ] },
  "colliders": [ { "type": "vdb", "file": "rock.vdb", "grid": "surface" },
                 { "type": "box", "min": [0.5,0,0], "max": [0.6,0.1,0.6] } ],
  "spray": { "coupling": "off" },
  "output": { "dir": "out/dam_break", "channels": ["surface", "vel"], "compression": "blosc" } })";

/// The SceneError message parseScene(@a json) throws, or "(no error)".
std::string errorOf(const std::string& json)
{
    try {
        parseScene(json, "/base");
    } catch (const SceneError& e) {
        return e.what();
    }
    return "(no error)";
}

void expectSameShape(const ShapeSpec& a, const ShapeSpec& b)
{
    SCOPED_TRACE(a.jsonPath);
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.min, b.min);
    EXPECT_EQ(a.max, b.max);
    EXPECT_EQ(a.center, b.center);
    EXPECT_EQ(a.radius, b.radius);
    EXPECT_EQ(a.file, b.file);
    EXPECT_EQ(a.grid, b.grid);
    EXPECT_EQ(a.velocity, b.velocity);
    EXPECT_EQ(a.jsonPath, b.jsonPath);
}

void expectSameShapes(const std::vector<ShapeSpec>& a, const std::vector<ShapeSpec>& b)
{
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) expectSameShape(a[i], b[i]);
}

/// Every field that sceneToJson writes (not sourceFile / baseDir, which describe the origin).
void expectSameScene(const Scene& a, const Scene& b)
{
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.domain.min, b.domain.min);
    EXPECT_EQ(a.domain.max, b.domain.max);
    EXPECT_EQ(a.domain.voxelSize, b.domain.voxelSize);
    EXPECT_EQ(a.domain.boundary, b.domain.boundary);
    EXPECT_EQ(a.time.fps, b.time.fps);
    EXPECT_EQ(a.time.frames, b.time.frames);
    EXPECT_EQ(a.time.cfl, b.time.cfl);
    EXPECT_EQ(a.time.maxSubsteps, b.time.maxSubsteps);
    EXPECT_EQ(a.physics.gravity, b.physics.gravity);
    EXPECT_EQ(a.physics.density, b.physics.density);
    EXPECT_EQ(a.physics.vorticity, b.physics.vorticity);
    EXPECT_EQ(a.solver.velocityAdvection, b.solver.velocityAdvection);
    EXPECT_EQ(a.solver.maccormackBand, b.solver.maccormackBand);
    EXPECT_EQ(a.solver.pressureTolerance, b.solver.pressureTolerance);
    EXPECT_EQ(a.solver.pressureMaxIterations, b.solver.pressureMaxIterations);
    EXPECT_EQ(a.solver.preconditioner, b.solver.preconditioner);
    EXPECT_EQ(a.solver.extrapolationCells, b.solver.extrapolationCells);
    EXPECT_EQ(a.solver.traceStepCells, b.solver.traceStepCells);
    expectSameShapes(a.liquid.initial, b.liquid.initial);
    expectSameShapes(a.colliders, b.colliders);
    EXPECT_EQ(a.spray.coupling, b.spray.coupling);
    EXPECT_EQ(a.output.dir, b.output.dir);
    EXPECT_EQ(a.output.channels, b.output.channels);
    EXPECT_EQ(a.output.compression, b.output.compression);
}

/// A fresh folder under the system temp dir, removed after the test.
class SceneFiles : public ::testing::Test
{
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        mDir = fs::temp_directory_path() /
               ("spindrift_test_scene_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(mDir);
        fs::create_directories(mDir / "scenes");
    }
    void TearDown() override { fs::remove_all(mDir); }

    std::string write(const std::string& relPath, const std::string& text)
    {
        const fs::path p = mDir / relPath;
        std::ofstream(p) << text;
        return p.string();
    }

    fs::path mDir;
};

} // namespace

// ---------------------------------------------------------------------------------------------
// Parsing valid scenes

TEST(SceneParse, FullExampleParsesWithEveryValue)
{
    const Scene s = parseScene(kDamBreak, "/scenes/dam");
    EXPECT_EQ(s.name, "dam_break");
    EXPECT_EQ(s.sourceFile, "");
    EXPECT_EQ(s.baseDir, "/scenes/dam");

    EXPECT_EQ(s.domain.min, (Vec3{0, 0, 0}));
    EXPECT_EQ(s.domain.max, (Vec3{1.6, 0.6, 0.6}));
    EXPECT_EQ(s.domain.voxelSize, 0.01);
    EXPECT_EQ(s.domain.boundary[XMin], BoundaryType::Wall);
    EXPECT_EQ(s.domain.boundary[XMax], BoundaryType::Wall);
    EXPECT_EQ(s.domain.boundary[YMin], BoundaryType::Wall);
    EXPECT_EQ(s.domain.boundary[YMax], BoundaryType::Open);
    EXPECT_EQ(s.domain.boundary[ZMin], BoundaryType::Wall);
    EXPECT_EQ(s.domain.boundary[ZMax], BoundaryType::Wall);

    EXPECT_EQ(s.time.fps, 24);
    EXPECT_EQ(s.time.frames, 48);
    EXPECT_EQ(s.time.cfl, 1.0);
    EXPECT_EQ(s.time.maxSubsteps, 20);

    EXPECT_EQ(s.physics.gravity, (Vec3{0, -9.81, 0}));
    EXPECT_EQ(s.physics.density, 1000);
    EXPECT_EQ(s.physics.vorticity, 0);

    EXPECT_EQ(s.solver.velocityAdvection, SolverSpec::Advection::MacCormack);
    EXPECT_EQ(s.solver.maccormackBand, 3);
    EXPECT_EQ(s.solver.pressureTolerance, 1e-6);
    EXPECT_EQ(s.solver.pressureMaxIterations, 500);
    EXPECT_EQ(s.solver.preconditioner, SolverSpec::Preconditioner::IncompleteCholesky);
    EXPECT_EQ(s.solver.extrapolationCells, 0);
    EXPECT_EQ(s.solver.traceStepCells, 2.0);

    ASSERT_EQ(s.liquid.initial.size(), 3u);
    const ShapeSpec& box = s.liquid.initial[0];
    EXPECT_EQ(box.type, ShapeSpec::Type::Box);
    EXPECT_EQ(box.min, (Vec3{0, 0, 0}));
    EXPECT_EQ(box.max, (Vec3{0.4, 0.4, 0.6}));
    EXPECT_EQ(box.velocity, (Vec3{0, 0, 0}));
    EXPECT_EQ(box.jsonPath, "liquid.initial[0]");
    const ShapeSpec& sphere = s.liquid.initial[1];
    EXPECT_EQ(sphere.type, ShapeSpec::Type::Sphere);
    EXPECT_EQ(sphere.center, (Vec3{1, 0.3, 0.3}));
    EXPECT_EQ(sphere.radius, 0.1);
    EXPECT_EQ(sphere.jsonPath, "liquid.initial[1]");
    const ShapeSpec& vdb = s.liquid.initial[2];
    EXPECT_EQ(vdb.type, ShapeSpec::Type::Vdb);
    EXPECT_EQ(vdb.file, "/scenes/dam/shape.vdb");
    EXPECT_EQ(vdb.grid, "surface");
    EXPECT_EQ(vdb.jsonPath, "liquid.initial[2]");

    ASSERT_EQ(s.colliders.size(), 2u);
    EXPECT_EQ(s.colliders[0].type, ShapeSpec::Type::Vdb);
    EXPECT_EQ(s.colliders[0].file, "/scenes/dam/rock.vdb");
    EXPECT_EQ(s.colliders[0].jsonPath, "colliders[0]");
    EXPECT_EQ(s.colliders[1].type, ShapeSpec::Type::Box);
    EXPECT_EQ(s.colliders[1].min, (Vec3{0.5, 0, 0}));
    EXPECT_EQ(s.colliders[1].max, (Vec3{0.6, 0.1, 0.6}));

    EXPECT_EQ(s.spray.coupling, SpraySpec::Coupling::Off);
    EXPECT_EQ(s.output.dir, "/scenes/dam/out/dam_break");
    EXPECT_EQ(s.output.channels, (std::vector<std::string>{"surface", "vel"}));
    EXPECT_EQ(s.output.compression, OutputSpec::Compression::Blosc);
}

TEST(SceneParse, DefaultsFillEveryMissingKey)
{
    const Scene s = parseScene("{}", "/base");
    const Scene d; // member initialisers are the documented defaults
    EXPECT_EQ(s.name, "scene");
    EXPECT_EQ(s.baseDir, "/base");
    // The default cache folder is relative to the working directory, not the scene's folder.
    const std::string cwdOut = (std::filesystem::current_path() / "out/scene").string();
    EXPECT_EQ(s.output.dir, cwdOut);
    Scene expected = d;
    expected.output.dir = cwdOut;
    expectSameScene(s, expected);
    EXPECT_TRUE(s.liquid.initial.empty());
    EXPECT_TRUE(s.colliders.empty());
}

TEST(SceneParse, EmptySectionsAreTheSameAsMissingOnes)
{
    const Scene s = parseScene(R"({"domain": {"boundary": {}}, "time": {}, "physics": {},
        "solver": {}, "liquid": {}, "colliders": [], "spray": {}, "output": {}})",
                               "/base");
    expectSameScene(s, parseScene("{}", "/base"));
}

TEST(SceneParse, DefaultOutputDirFollowsName)
{
    EXPECT_EQ(parseScene(R"({"name": "wave-2.v1"})", "/proj").output.dir,
              (std::filesystem::current_path() / "out/wave-2.v1").string());
    EXPECT_EQ(parseScene(R"({"output": {"dir": "cache"}})", "/proj").output.dir, "/proj/cache");
}

TEST(SceneParse, PartialBoundaryKeepsDefaultSides)
{
    const Scene s = parseScene(R"({"domain": {"boundary": {"y+": "wall", "x-": "open"}}})", "/");
    EXPECT_EQ(s.domain.boundary[XMin], BoundaryType::Open);
    EXPECT_EQ(s.domain.boundary[XMax], BoundaryType::Wall);
    EXPECT_EQ(s.domain.boundary[YMax], BoundaryType::Wall);
}

TEST(SceneParse, ShapeVelocityIsOptionalAndReadWhenGiven)
{
    const Scene s = parseScene(R"({"liquid": {"initial": [
        {"type": "sphere", "center": [0.5,0.5,0.5], "radius": 0.2, "velocity": [1,-2,0.5]},
        {"type": "box", "min": [0,0,0], "max": [1,0.1,1]}]},
        "colliders": [{"type": "sphere", "center": [0.5,0.5,0.5], "radius": 0.1,
                       "velocity": [0,0,3]}]})",
                               "/");
    EXPECT_EQ(s.liquid.initial[0].velocity, (Vec3{1, -2, 0.5}));
    EXPECT_EQ(s.liquid.initial[1].velocity, (Vec3{0, 0, 0}));
    EXPECT_EQ(s.colliders[0].velocity, (Vec3{0, 0, 3}));
}

TEST(SceneParse, VdbGridDefaultsToSurface)
{
    const Scene s = parseScene(R"({"colliders": [{"type": "vdb", "file": "a.vdb"},
                                  {"type": "vdb", "file": "b.vdb", "grid": "sdf"}]})",
                               "/assets");
    EXPECT_EQ(s.colliders[0].grid, "surface");
    EXPECT_EQ(s.colliders[1].grid, "sdf");
}

TEST(SceneParse, IntegralFloatIsAcceptedForIntegerKey)
{
    EXPECT_EQ(parseScene(R"({"time": {"frames": 48.0}})", "/").time.frames, 48);
}

TEST(SceneParse, NonDefaultEnumsAreRead)
{
    const Scene s = parseScene(R"({
        "solver": {"velocity_advection": "semi_lagrangian", "preconditioner": "ic"},
        "spray": {"coupling": "two_way"},
        "output": {"compression": "zip", "channels": []}})",
                               "/");
    EXPECT_EQ(s.solver.velocityAdvection, SolverSpec::Advection::SemiLagrangian);
    EXPECT_EQ(s.solver.preconditioner, SolverSpec::Preconditioner::IncompleteCholesky);
    EXPECT_EQ(s.spray.coupling, SpraySpec::Coupling::TwoWay);
    EXPECT_EQ(s.output.compression, OutputSpec::Compression::Zip);
    EXPECT_TRUE(s.output.channels.empty());
    EXPECT_EQ(parseScene(R"({"output": {"compression": "none"}})", "/").output.compression,
              OutputSpec::Compression::None);
}

TEST(SceneParse, WantsChannelReflectsOutputChannels)
{
    const Scene s = parseScene(R"({"output": {"channels": ["surface", "pressure"]}})", "/");
    EXPECT_TRUE(s.wantsChannel("surface"));
    EXPECT_TRUE(s.wantsChannel("pressure"));
    EXPECT_FALSE(s.wantsChannel("vel"));
    EXPECT_FALSE(s.wantsChannel("nonsense"));
    EXPECT_TRUE(Scene{}.wantsChannel("vel")); // default channels: surface, vel
}

TEST(SceneParse, KnownChannelsAreAllAccepted)
{
    const std::vector<std::string> expected{"surface", "vel",   "pressure", "collider",
                                            "vel_mac", "spray", "bubbles", "sph_density",
                                            "foam",    "mist"};
    EXPECT_EQ(knownChannels(), expected);
    const Scene s = parseScene(R"({"output": {"channels":
        ["surface", "vel", "pressure", "collider", "vel_mac", "spray", "bubbles", "sph_density",
         "foam", "mist"]}})",
                               "/");
    EXPECT_EQ(s.output.channels, expected);
}

TEST(SceneParse, ToStringReturnsJsonNames)
{
    EXPECT_STREQ(toString(BoundaryType::Wall), "wall");
    EXPECT_STREQ(toString(BoundaryType::Open), "open");
    EXPECT_STREQ(toString(ShapeSpec::Type::Box), "box");
    EXPECT_STREQ(toString(ShapeSpec::Type::Sphere), "sphere");
    EXPECT_STREQ(toString(ShapeSpec::Type::Vdb), "vdb");
    EXPECT_STREQ(toString(SpraySpec::Coupling::Off), "off");
    EXPECT_STREQ(toString(SpraySpec::Coupling::OneWay), "one_way");
    EXPECT_STREQ(toString(SpraySpec::Coupling::TwoWay), "two_way");
}

// ---------------------------------------------------------------------------------------------
// Path resolution

TEST(SceneParse, RelativePathsAreNormalisedAgainstBaseDir)
{
    const Scene s = parseScene(R"({"output": {"dir": "./renders/../cache/"},
        "colliders": [{"type": "vdb", "file": "../assets/./rock.vdb"}]})",
                               "/proj/scenes/");
    EXPECT_EQ(s.baseDir, "/proj/scenes");
    EXPECT_EQ(s.output.dir, "/proj/scenes/cache");
    EXPECT_EQ(s.colliders[0].file, "/proj/assets/rock.vdb");
}

TEST(SceneParse, AbsolutePathsAreKeptButNormalised)
{
    const Scene s = parseScene(R"({"output": {"dir": "/data//sim/./out"},
        "colliders": [{"type": "vdb", "file": "/lib/rocks/../rock.vdb"}]})",
                               "/proj");
    EXPECT_EQ(s.output.dir, "/data/sim/out");
    EXPECT_EQ(s.colliders[0].file, "/lib/rock.vdb");
}

TEST(SceneParse, RelativeBaseDirIsMadeAbsolute)
{
    const Scene s = parseScene("{}", "some/dir");
    EXPECT_EQ(s.baseDir, (fs::current_path() / "some/dir").lexically_normal().string());
    EXPECT_TRUE(fs::path(s.output.dir).is_absolute());
}

TEST_F(SceneFiles, RelativeAssetPathResolvesAgainstSceneFolder)
{
    const std::string file = write("scenes/pour.json", R"({"name": "pour",
        "liquid": {"initial": [{"type": "vdb", "file": "../assets/jug.vdb"}]}})");
    const Scene s = loadScene(file);
    const fs::path dir = (mDir / "scenes").lexically_normal();
    EXPECT_EQ(s.sourceFile, (dir / "pour.json").string());
    EXPECT_EQ(s.baseDir, dir.string());
    EXPECT_EQ(s.liquid.initial[0].file, (mDir / "assets/jug.vdb").lexically_normal().string());
    EXPECT_EQ(s.output.dir, (fs::current_path() / "out/pour").string()); // default: cwd
}

TEST_F(SceneFiles, MissingVdbAssetIsNotCheckedHere)
{
    const std::string file =
        write("scenes/s.json", R"({"colliders": [{"type": "vdb", "file": "nowhere.vdb"}]})");
    EXPECT_NO_THROW(loadScene(file));
}

// ---------------------------------------------------------------------------------------------
// Serialisation

TEST(SceneRoundTrip, SceneToJsonReproducesEqualScene)
{
    const Scene s = parseScene(R"({ "name": "round.trip",
        "domain": { "min": [-1, 0.1, 0], "max": [1, 2.3, 0.7], "voxel_size": 0.013,
                    "boundary": { "x-": "open", "z+": "open" } },
        "time": { "fps": 29.97, "frames": 7, "cfl": 2.5, "max_substeps": 3 },
        "physics": { "gravity": [0.5, -1.62, 0], "density": 917.3, "vorticity": 0.25 },
        "solver": { "velocity_advection": "semi_lagrangian", "maccormack_band": 0,
                    "pressure_tolerance": 3.3e-9, "pressure_max_iterations": 12,
                    "preconditioner": "jacobi", "extrapolation_cells": 6,
                    "trace_step_cells": 1.5 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0.1,0], "max": [0.4,0.4,0.6],
                                   "velocity": [1,0,0] },
                                 { "type": "sphere", "center": [0.1,1,0.3], "radius": 0.15 },
                                 { "type": "vdb", "file": "in/shape.vdb", "grid": "sdf" } ] },
        "colliders": [ { "type": "vdb", "file": "/abs/rock.vdb", "velocity": [0,0,-1] } ],
        "spray": { "coupling": "one_way" },
        "output": { "dir": "cache", "channels": ["vel_mac", "surface", "bubbles"],
                    "compression": "none" } })",
                               "/work/scenes");
    const std::string text = sceneToJson(s);
    const Scene back = parseScene(text, "/");
    expectSameScene(s, back);
    EXPECT_EQ(sceneToJson(back), text);
}

TEST(SceneRoundTrip, FullExampleSurvivesRoundTrip)
{
    const Scene s = parseScene(kDamBreak, "/scenes/dam");
    expectSameScene(s, parseScene(sceneToJson(s), "/elsewhere"));
}

TEST(SceneRoundTrip, SceneToJsonFillsInDefaultsAndAbsolutePaths)
{
    const std::string text = sceneToJson(parseScene("{}", "/base"));
    EXPECT_EQ(text.rfind("{\n  \"name\": \"scene\",\n  \"domain\": {\n    \"min\": [", 0), 0u)
        << text;
    for (const char* key : {"\"voxel_size\": 0.02", "\"y+\": \"open\"", "\"fps\": 24",
                            "\"frames\": 48", "\"max_substeps\": 20", "\"density\": 1000",
                            "\"velocity_advection\": \"maccormack\"", "\"maccormack_band\": 3",
                            "\"pressure_tolerance\": 1e-06", "\"pressure_max_iterations\": 2000",
                            "\"preconditioner\": \"mg\"", "\"cfl\": 3", "\"cfl\": 1", "\"extrapolation_cells\": 0",
                            "\"trace_step_cells\": 2",
                            "\"initial\": []", "\"colliders\": []", "\"coupling\": \"off\"",
                            "\"compression\": \"blosc\""}) {
        EXPECT_NE(text.find(key), std::string::npos) << key << " missing in\n" << text;
    }
}

TEST(SceneRoundTrip, SerialisedShapesCarryOnlyTheirOwnKeys)
{
    const std::string text = sceneToJson(parseScene(
        R"({"liquid": {"initial": [{"type": "box", "min": [0,0,0], "max": [1,1,1]}]}})", "/"));
    EXPECT_EQ(text.find("\"radius\""), std::string::npos);
    EXPECT_EQ(text.find("\"file\""), std::string::npos);
    EXPECT_NE(text.find("\"velocity\""), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Errors: every message is one line starting with the JSON path

TEST(SceneErrors, NegativeVoxelSizeNamesFieldAndValue)
{
    EXPECT_EQ(errorOf(R"({"domain": {"voxel_size": -0.01}})"),
              "domain.voxel_size: must be > 0, got -0.01");
}

TEST(SceneErrors, BadBoundaryListsAllowedValues)
{
    EXPECT_EQ(errorOf(R"({"domain": {"boundary": {"x+": "lava"}}})"),
              R"(domain.boundary.x+: expected one of "wall", "open", got "lava")");
}

TEST(SceneErrors, ZeroSphereRadiusNamesShapeIndex)
{
    EXPECT_EQ(errorOf(R"({"liquid": {"initial": [
                  {"type": "box", "min": [0,0,0], "max": [1,1,1]},
                  {"type": "sphere", "center": [0,0,0], "radius": 0}]}})"),
              "liquid.initial[1].radius: must be > 0, got 0");
}

TEST(SceneErrors, StringWhereNumberExpectedIsQuoted)
{
    EXPECT_EQ(errorOf(R"({"time": {"fps": "24"}})"), R"(time.fps: expected a number, got "24")");
}

TEST(SceneErrors, BooleanWhereNumberExpected)
{
    EXPECT_EQ(errorOf(R"({"physics": {"density": true}})"),
              "physics.density: expected a number, got true");
    EXPECT_EQ(errorOf(R"({"time": {"frames": false}})"),
              "time.frames: expected an integer, got false");
}

TEST(SceneErrors, WrongTypeForStringSectionOrList)
{
    EXPECT_EQ(errorOf(R"({"name": 7})"), "name: expected a non-empty string, got 7");
    EXPECT_EQ(errorOf(R"({"time": 24})"), "time: expected an object, got 24");
    EXPECT_EQ(errorOf(R"({"liquid": {"initial": {"type": "box"}}})"),
              R"(liquid.initial: expected an array of shapes, got {"type":"box"})");
    EXPECT_EQ(errorOf(R"({"colliders": [3]})"), "colliders[0]: expected an object, got 3");
    EXPECT_EQ(errorOf(R"({"output": {"channels": "vel"}})"),
              R"(output.channels: expected an array of channel names, got "vel")");
    EXPECT_EQ(errorOf(R"({"output": {"dir": ""}})"),
              R"(output.dir: expected a non-empty string, got "")");
}

TEST(SceneErrors, TopLevelMustBeAnObject)
{
    EXPECT_EQ(errorOf("[1,2]"), "(scene): expected an object, got [1,2]");
}

TEST(SceneErrors, UnknownTopLevelKeyNamesScene)
{
    EXPECT_EQ(errorOf(R"({"name": "a", "foo": 1})"), R"((scene): unknown key "foo")");
}

TEST(SceneErrors, UnknownNestedKeyNamesSection)
{
    EXPECT_EQ(errorOf(R"({"domain": {"voxelsize": 0.01}})"), R"(domain: unknown key "voxelsize")");
    EXPECT_EQ(errorOf(R"({"domain": {"boundary": {"w+": "wall"}}})"),
              R"(domain.boundary: unknown key "w+")");
}

TEST(SceneErrors, KeyOfAnotherShapeTypeIsUnknown)
{
    EXPECT_EQ(errorOf(R"({"liquid": {"initial": [
                  {"type": "box", "min": [0,0,0], "max": [1,1,1], "radius": 0.1}]}})"),
              R"(liquid.initial[0]: unknown key "radius")");
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "sphere", "center": [0,0,0], "radius": 1},
                                        {"type": "box", "file": "a.vdb"}]})"),
              R"(colliders[1]: unknown key "file")");
}

TEST(SceneErrors, DuplicateKeyNamesObject)
{
    EXPECT_EQ(errorOf(R"({"domain": {"voxel_size": 0.01, "voxel_size": 0.02}})"),
              R"(domain: duplicate key "voxel_size")");
    EXPECT_EQ(errorOf(R"({"name": "a", "name": "b"})"), R"((scene): duplicate key "name")");
}

TEST(SceneErrors, OverflowingNumberIsNotFinite)
{
    EXPECT_EQ(errorOf(R"({"time": {"fps": 1e999}})"),
              "time.fps: must be a finite number, got 1e999");
    EXPECT_EQ(errorOf(R"({"domain": {"max": [1, -1e999, 1]}})"),
              "domain.max[1]: must be a finite number, got -1e999");
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "sphere", "center": [0,0,0], "radius": 2e400}]})"),
              "colliders[0].radius: must be a finite number, got 2e400");
}

TEST(SceneErrors, InvertedBoxShowsBothCorners)
{
    EXPECT_EQ(errorOf(R"({"liquid": {"initial": [
                  {"type": "box", "min": [0.4,0,0], "max": [0.1,0.4,0.6]}]}})"),
              "liquid.initial[0]: box is empty or inverted "
              "(min [0.4,0,0] must be < max [0.1,0.4,0.6] on every axis)");
}

TEST(SceneErrors, FlatBoxIsEmpty)
{
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "box", "min": [0,0.2,0], "max": [1,0.2,1]}]})"),
              "colliders[0]: box is empty or inverted "
              "(min [0,0.2,0] must be < max [1,0.2,1] on every axis)");
}

TEST(SceneErrors, InvertedDomainIsRejected)
{
    EXPECT_EQ(errorOf(R"({"domain": {"min": [0,0,0], "max": [1,-1,1]}})"),
              "domain: box is empty or inverted "
              "(min [0,0,0] must be < max [1,-1,1] on every axis)");
}

TEST(SceneErrors, DomainNeedsFourCellsPerAxis)
{
    EXPECT_EQ(errorOf(R"({"domain": {"max": [1, 0.03, 1], "voxel_size": 0.01}})"),
              "domain: fewer than 4 cells along y (extent 0.03 / voxel_size 0.01 = 3 cells)");
    EXPECT_EQ(errorOf(R"({"domain": {"min": [0.6,0,0], "max": [0.66, 1, 1], "voxel_size": 0.02}})"),
              "domain: fewer than 4 cells along x (extent 0.06 / voxel_size 0.02 = 3 cells)");
    EXPECT_EQ(errorOf(R"({"domain": {"max": [1, 0.04, 1], "voxel_size": 0.01}})"), "(no error)");
}

TEST(SceneErrors, ShortVectorIsRejected)
{
    EXPECT_EQ(errorOf(R"({"domain": {"max": [1,2]}})"),
              "domain.max: expected an array of 3 numbers, got [1,2]");
    EXPECT_EQ(errorOf(R"({"physics": {"gravity": [0,"down",0]}})"),
              R"(physics.gravity: expected an array of 3 numbers, got [0,"down",0])");
    EXPECT_EQ(errorOf(R"({"physics": {"gravity": -9.81}})"),
              "physics.gravity: expected an array of 3 numbers, got -9.81");
}

TEST(SceneErrors, BadEnumValueListsChoices)
{
    EXPECT_EQ(errorOf(R"({"solver": {"velocity_advection": "rk4"}})"),
              R"(solver.velocity_advection: expected one of "maccormack", "semi_lagrangian", )"
              R"(got "rk4")");
    EXPECT_EQ(errorOf(R"({"solver": {"preconditioner": 1}})"),
              R"(solver.preconditioner: expected one of "ic", "mg", "jacobi", got 1)");
    EXPECT_EQ(errorOf(R"({"spray": {"coupling": "oneway"}})"),
              R"(spray.coupling: expected one of "off", "sph_only", "one_way", "two_way", got "oneway")");
    EXPECT_EQ(errorOf(R"({"output": {"compression": "gzip"}})"),
              R"(output.compression: expected one of "blosc", "zip", "none", got "gzip")");
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "cone"}]})"),
              R"(colliders[0].type: expected one of "box", "sphere", "vdb", "mesh", got "cone")");
}

TEST(SceneErrors, UnknownChannelListsKnownChannels)
{
    EXPECT_EQ(errorOf(R"({"output": {"channels": ["surface", "velocity"]}})"),
              R"(output.channels[1]: expected one of "surface", "vel", "pressure", "collider", )"
              R"("vel_mac", "spray", "bubbles", "sph_density", "foam", "mist", got "velocity")");
}

TEST(SceneErrors, DuplicateChannelIsRejected)
{
    EXPECT_EQ(errorOf(R"({"output": {"channels": ["vel", "surface", "vel"]}})"),
              R"(output.channels[2]: duplicate channel "vel")");
}

TEST(SceneErrors, MissingRequiredShapeKeyNamesShapeType)
{
    EXPECT_EQ(errorOf(R"({"liquid": {"initial": [{"type": "sphere", "center": [1,2,3]}]}})"),
              R"(liquid.initial[0]: missing key "radius" (required for a sphere))");
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "vdb", "grid": "surface"}]})"),
              R"(colliders[0]: missing key "file" (required for a vdb))");
    EXPECT_EQ(errorOf(R"({"colliders": [{"type": "box", "min": [0,0,0]}]})"),
              R"(colliders[0]: missing key "max" (required for a box))");
    EXPECT_EQ(errorOf(R"({"colliders": [{"min": [0,0,0], "max": [1,1,1]}]})"),
              R"(colliders[0]: missing key "type" (expected one of "box", "sphere", "vdb", "mesh"))");
}

TEST(SceneErrors, NonIntegerFramesIsRejected)
{
    EXPECT_EQ(errorOf(R"({"time": {"frames": 2.5}})"), "time.frames: expected an integer, got 2.5");
}

TEST(SceneErrors, IntegerRangesAreEnforced)
{
    EXPECT_EQ(errorOf(R"({"time": {"frames": 0}})"), "time.frames: must be >= 1, got 0");
    EXPECT_EQ(errorOf(R"({"time": {"max_substeps": -3}})"),
              "time.max_substeps: must be >= 1, got -3");
    EXPECT_EQ(errorOf(R"({"solver": {"maccormack_band": -1}})"),
              "solver.maccormack_band: must be >= 0, got -1");
    EXPECT_EQ(errorOf(R"({"solver": {"pressure_max_iterations": 0}})"),
              "solver.pressure_max_iterations: must be >= 1, got 0");
    EXPECT_EQ(errorOf(R"({"solver": {"extrapolation_cells": -2}})"),
              "solver.extrapolation_cells: must be >= 0, got -2");
    EXPECT_EQ(errorOf(R"({"solver": {"trace_step_cells": 0}})"),
              "solver.trace_step_cells: must be in (0, 8], got 0");
    EXPECT_EQ(errorOf(R"({"solver": {"trace_step_cells": 9}})"),
              "solver.trace_step_cells: must be in (0, 8], got 9");
    EXPECT_EQ(errorOf(R"({"time": {"frames": 10000000000}})"),
              "time.frames: must fit in a 32-bit integer, got 10000000000");
}

TEST(SceneErrors, RealRangesAreEnforced)
{
    EXPECT_EQ(errorOf(R"({"time": {"fps": 0}})"), "time.fps: must be > 0, got 0");
    EXPECT_EQ(errorOf(R"({"time": {"cfl": -1.5}})"), "time.cfl: must be > 0, got -1.5");
    EXPECT_EQ(errorOf(R"({"physics": {"density": 0}})"), "physics.density: must be > 0, got 0");
    EXPECT_EQ(errorOf(R"({"physics": {"vorticity": -0.5}})"),
              "physics.vorticity: must be >= 0, got -0.5");
    EXPECT_EQ(errorOf(R"({"solver": {"pressure_tolerance": 1}})"),
              "solver.pressure_tolerance: must be in (0, 1), got 1");
    EXPECT_EQ(errorOf(R"({"solver": {"pressure_tolerance": 0}})"),
              "solver.pressure_tolerance: must be in (0, 1), got 0");
}

TEST(SceneErrors, NameMustBeAFileNameSafeString)
{
    const std::string rule = R"(name: expected only letters, digits, "_", "." and "-" )"
                             R"((it names files), got )";
    EXPECT_EQ(errorOf(R"({"name": "my scene"})"), rule + R"("my scene")");
    EXPECT_EQ(errorOf(R"({"name": "../up"})"), rule + R"("../up")");
    EXPECT_EQ(errorOf(R"({"name": ".."})"), rule + R"("..")");
    EXPECT_EQ(errorOf(R"({"name": ""})"), R"(name: expected a non-empty string, got "")");
}

TEST(SceneErrors, LongValuesAreShortenedToOneLine)
{
    const std::string msg = errorOf(R"({"name": "a\nb)" + std::string(200, 'x') + "\"}");
    EXPECT_EQ(msg.find('\n'), std::string::npos);
    EXPECT_EQ(msg.substr(msg.size() - 3), "...");
    EXPECT_LT(msg.size(), 200u);
}

TEST(SceneErrors, InvalidJsonNamesSceneAndParserMessage)
{
    EXPECT_EQ(errorOf("{a}"),
              "(scene): invalid JSON: parse error at line 1, column 2: syntax error while parsing "
              "object key - invalid literal; last read: '{a'; expected string literal");
    EXPECT_EQ(errorOf("{\"time\": {\"fps\": 24,}\n}"),
              "(scene): invalid JSON: parse error at line 1, column 21: syntax error while parsing "
              "object key - unexpected '}'; expected string literal");
    EXPECT_EQ(errorOf(""),
              "(scene): invalid JSON: parse error at line 1, column 1: syntax error while parsing "
              "value - unexpected end of input; expected '[', '{', or a literal");
}

TEST_F(SceneFiles, InvalidJsonInFileNamesFile)
{
    const std::string file = write("scenes/bad.json", "{\n  \"name\": \"x\"\n  \"time\": {}\n}\n");
    try {
        loadScene(file);
        FAIL() << "no error";
    } catch (const SceneError& e) {
        EXPECT_EQ(std::string(e.what()),
                  file + ": invalid JSON: parse error at line 3, column 8: syntax error while "
                         "parsing object - unexpected string literal; expected '}'");
    }
}

TEST_F(SceneFiles, ContentErrorFromFileStartsWithJsonPath)
{
    const std::string file = write("scenes/neg.json", R"({"domain": {"voxel_size": -0.01}})");
    try {
        loadScene(file);
        FAIL() << "no error";
    } catch (const SceneError& e) {
        EXPECT_EQ(std::string(e.what()), "domain.voxel_size: must be > 0, got -0.01");
    }
}

TEST_F(SceneFiles, MissingFileIsInputErrorNotSceneError)
{
    const std::string file = (mDir / "scenes/none.json").string();
    try {
        loadScene(file);
        FAIL() << "no error";
    } catch (const SceneError& e) {
        FAIL() << "expected a plain InputError, got SceneError: " << e.what();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), file + ": cannot read scene file");
    }
}

TEST_F(SceneFiles, DirectoryIsNotAReadableSceneFile)
{
    const std::string dir = (mDir / "scenes").string();
    try {
        loadScene(dir);
        FAIL() << "no error";
    } catch (const SceneError& e) {
        FAIL() << "expected a plain InputError, got SceneError: " << e.what();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), dir + ": cannot read scene file");
    }
}

TEST(SceneParse, ParticleLevelSetKeysAreRead)
{
    const Scene d = parseScene("{}", "/");
    EXPECT_TRUE(d.pls.enabled);
    EXPECT_EQ(d.pls.particlesPerCell, 32);
    EXPECT_EQ(d.pls.reseedFrames, 20);
    EXPECT_TRUE(d.pls.removedParticles);
    const Scene s = parseScene(R"({"particle_level_set": {"enabled": false,
        "particles_per_cell": 16, "reseed_frames": 0, "removed_particles": false}})",
                               "/");
    EXPECT_FALSE(s.pls.enabled);
    EXPECT_EQ(s.pls.particlesPerCell, 16);
    EXPECT_EQ(s.pls.reseedFrames, 0);
    EXPECT_FALSE(s.pls.removedParticles);
}

TEST(SceneErrors, ParticleLevelSetValuesAreChecked)
{
    EXPECT_EQ(errorOf(R"({"particle_level_set": {"particles_per_cell": 0}})"),
              "particle_level_set.particles_per_cell: must be >= 1, got 0");
    EXPECT_EQ(errorOf(R"({"particle_level_set": {"reseed_frames": -1}})"),
              "particle_level_set.reseed_frames: must be >= 0, got -1");
    EXPECT_EQ(errorOf(R"({"particle_level_set": {"enabled": 1}})"),
              "particle_level_set.enabled: expected true or false, got 1");
    EXPECT_EQ(errorOf(R"({"particle_level_set": {"particles": 8}})"),
              R"(particle_level_set: unknown key "particles")");
}

TEST(SceneParse, PreviewCameraIsReadAndABadOneIsRefused)
{
    const Scene s = parseScene(R"({"output": {"preview": true, "preview_camera":
        {"eye": [1, 2, 3], "target": [0, 0.5, 0], "fov": 55}}})", "/");
    EXPECT_TRUE(s.output.previewCameraGiven);
    EXPECT_EQ(s.output.previewEye, (Vec3{1, 2, 3}));
    EXPECT_EQ(s.output.previewTarget, (Vec3{0, 0.5, 0}));
    EXPECT_EQ(s.output.previewFov, 55);
    EXPECT_FALSE(parseScene("{}", "/").output.previewCameraGiven);
    EXPECT_EQ(errorOf(R"({"output": {"preview_camera": {"eye": [1, 2, 3]}}})"),
              R"(output.preview_camera: missing key "target")");
    EXPECT_NE(errorOf(R"({"output": {"preview_camera": {"eye": [1, 2, 3], "target": [1, 2, 3]}}})")
                  .find("output.preview_camera.target: must differ from the eye"),
              std::string::npos);
}
