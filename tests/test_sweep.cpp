// SPDX-License-Identifier: Apache-2.0
/// `spindrift sweep` (issue 14): a two-rung sweep in process through runSweep (each rung still
/// forked) whose error falls with resolution and whose files carry the expected columns, and
/// settings the case cannot take refused before anything runs.
#include "TestUtil.h"

#include <spindrift/Sweep.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

using namespace spindrift;
using namespace spindrift::test;

namespace {

std::vector<std::string> splitCsvLine(const std::string& line)
{
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    return cells;
}

/// The InputError message runSweep throws for @a options ("" if none).
std::string refusal(const SweepOptions& options)
{
    try {
        runSweep(options);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

} // namespace

TEST(Sweep, ErrorFallsAsResolutionRises)
{
    // Zalesak's sphere at 24 and 48 cells across: the slot is 1.2 and 2.4 cells wide, so the
    // shape error must fall clearly (about 1 s and 9 s on 2 cores at 78 s for 100^3).
    const TempDir dir("sweep");
    SweepOptions o;
    o.caseName = "zalesak";
    o.resolutions = {48, 24}; // given unsorted: the sweep runs them coarse to fine
    o.outDir = (dir.path / "zalesak").string();
    int started = 0, finished = 0;
    o.progress = [&](const SweepProgress& p) {
        EXPECT_EQ(p.rungs, 2);
        EXPECT_EQ(p.caseName, "zalesak");
        started += p.rungSeconds == 0 && !p.finished;
        finished += p.finished;
    };
    const SweepResult r = runSweep(o);
    EXPECT_EQ(started, 2);
    EXPECT_EQ(finished, 2);
    ASSERT_EQ(r.rows.size(), 2u);
    for (const SweepRow& row : r.rows) {
        ASSERT_TRUE(row.ok) << "N = " << row.resolution << ": " << row.failure;
        EXPECT_GT(row.wallSeconds, 0);
        EXPECT_GT(row.peakMemoryMB, 0);
        EXPECT_GT(row.substeps, 0);
    }
    EXPECT_EQ(r.rows[0].resolution, 24);
    EXPECT_EQ(r.rows[1].resolution, 48);
    const double coarse = r.rows[0].error("shape_error"), fine = r.rows[1].error("shape_error");
    std::printf("zalesak shape error: %.4f at 24, %.4f at 48; volume change %.4f, %.4f\n", coarse,
                fine, r.rows[0].error("volume_change"), r.rows[1].error("volume_change"));
    EXPECT_LT(fine, coarse);
    // Two rungs: the least-squares order is the two-point slope.
    ASSERT_EQ(r.fits.size(), 1u);
    EXPECT_NEAR(r.fits[0].order("shape_error"), std::log(coarse / fine) / std::log(2.0), 1e-9);
    EXPECT_GT(r.fits[0].order("shape_error"), 0);

    // sweep.csv: a header with every column, one row per rung.
    std::ifstream csv(r.csvPath);
    ASSERT_TRUE(csv) << r.csvPath;
    std::string header, line;
    std::getline(csv, header);
    const std::vector<std::string> columns = splitCsvLine(header);
    for (const char* c : {"case", "param", "value", "resolution", "ok", "volume_change",
                          "shape_error", "wall_seconds", "peak_memory_mb", "substeps",
                          "cg_iterations", "failure"})
        EXPECT_NE(std::find(columns.begin(), columns.end(), c), columns.end()) << c;
    int rows = 0;
    while (std::getline(csv, line))
        if (!line.empty()) {
            EXPECT_EQ(line.rfind("zalesak,", 0), 0u) << line;
            ++rows;
        }
    EXPECT_EQ(rows, 2);

    // sweep.json: the case, each run's errors and costs, the fitted orders.
    std::ifstream in(r.jsonPath);
    ASSERT_TRUE(in) << r.jsonPath;
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("case"), "zalesak");
    EXPECT_EQ(j.at("resolutions"), nlohmann::json({24, 48}));
    ASSERT_EQ(j.at("runs").size(), 2u);
    for (const auto& run : j.at("runs")) {
        EXPECT_TRUE(run.at("ok").get<bool>());
        for (const char* k : {"resolution", "wall_seconds", "peak_memory_mb", "substeps",
                              "cg_iterations"})
            EXPECT_TRUE(run.contains(k)) << k;
        EXPECT_TRUE(run.at("errors").at("shape_error").is_number());
        EXPECT_TRUE(run.at("errors").at("volume_change").is_number());
    }
    EXPECT_NEAR(j.at("orders").at(0).at("order").at("shape_error").get<double>(),
                r.fits[0].order("shape_error"), 1e-6);
    EXPECT_EQ(nlohmann::json::parse(r.json), j);

    // The plot's inputs are always written; the picture only where gnuplot is installed.
    EXPECT_TRUE(fs::is_regular_file(dir.path / "zalesak" / "sweep.gp"));
    EXPECT_TRUE(fs::is_regular_file(dir.path / "zalesak" / "sweep.dat"));
    if (!r.plotPath.empty()) EXPECT_TRUE(fs::is_regular_file(r.plotPath));
    else EXPECT_FALSE(r.warning.empty());
}

TEST(Sweep, SettingsTheCaseCannotTakeAreRefusedNamingTheKey)
{
    const TempDir dir("sweep_refuse");
    SweepOptions o;
    o.outDir = (dir.path / "out").string();

    // A verify case takes only its own options.
    o.caseName = "zalesak";
    o.paramKey = "solver.pressure_tolerance";
    o.paramValues = {"1e-4", "1e-6"};
    EXPECT_NE(refusal(o).find("solver.pressure_tolerance"), std::string::npos) << refusal(o);
    o.paramKey = "method";
    o.paramValues = {"pls", "level_set"};
    EXPECT_NE(refusal(o).find("level_set"), std::string::npos) << refusal(o);

    // A scene case: parseScene names the unknown key, the sweep names the --param.
    o.caseName = "hydrostatic";
    o.paramKey = "time.cfll";
    o.paramValues = {"0.5", "1"};
    const std::string unknown = refusal(o);
    EXPECT_NE(unknown.find("time.cfll"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("\"cfll\""), std::string::npos) << unknown;
    // A known key with a bad value, in the last value only: still refused before any rung.
    o.paramKey = "time.cfl";
    o.paramValues = {"1", "-2"};
    EXPECT_NE(refusal(o).find("time.cfl"), std::string::npos) << refusal(o);
    o.paramKey = "";
    o.paramValues = {};
    o.caseName = "waterfall";
    EXPECT_NE(refusal(o).find("waterfall"), std::string::npos);
    o.caseName = "standing_wave";
    o.resolutions = {2};
    EXPECT_NE(refusal(o).find("--resolutions"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir.path / "out")) << "nothing may run or be written when refused";

    // The option parsers.
    std::string key;
    std::vector<std::string> values;
    parseParamOption("physics.gravity=[0,-9.81,0], [0,-4.9,0]", key, values);
    EXPECT_EQ(key, "physics.gravity");
    EXPECT_EQ(values, (std::vector<std::string>{"[0,-9.81,0]", "[0,-4.9,0]"}));
    parseParamOption("particle_level_set.particles_per_cell=8,16,32", key, values);
    EXPECT_EQ(values.size(), 3u);
    EXPECT_THROW(parseParamOption("time.cfl", key, values), InputError);
    EXPECT_THROW(parseParamOption("time.cfl=1,,2", key, values), InputError);
    EXPECT_EQ(parseResolutionList("64, 32,128"), (std::vector<int>{32, 64, 128}));
    EXPECT_THROW(parseResolutionList("32,x"), InputError);
    EXPECT_THROW(parseResolutionList("0"), InputError);
    EXPECT_EQ(parseSetOption("physics.gravity=[0,-9.81,0]"),
              (std::pair<std::string, std::string>{"physics.gravity", "[0,-9.81,0]"}));
    EXPECT_THROW(parseSetOption("time.fps=24,30"), InputError); // a ladder is --param's
    EXPECT_THROW(parseSetOption("=30"), InputError);
}

TEST(Sweep, HeldSettingsReachEveryRungAndAreRecorded)
{
    // Still water at 8 cells across takes one substep a frame (the step rule allows
    // 2 dx / sqrt(g dx) = 0.14 s > 1/24 s), 48 frames by default: --set time.frames=3 must
    // bring every rung below 48 substeps, whatever the swept value.
    const TempDir dir("sweep_set");
    SweepOptions o;
    o.caseName = "hydrostatic";
    o.resolutions = {8};
    o.paramKey = "time.cfl";
    o.paramValues = {"1", "2"};
    o.fixed = {{"time.frames", "3"}};
    o.outDir = (dir.path / "out").string();
    const SweepResult r = runSweep(o);
    ASSERT_EQ(r.rows.size(), 2u);
    for (const SweepRow& row : r.rows) {
        ASSERT_TRUE(row.ok) << row.failure;
        EXPECT_GE(row.substeps, 3);
        EXPECT_LT(row.substeps, 48);
    }
    const nlohmann::json j = nlohmann::json::parse(r.json);
    EXPECT_EQ(j.at("fixed"), nlohmann::json({{"time.frames", 3}}));

    // A held key that the scene does not have, or that is also the swept one, is refused
    // before anything runs, naming --set.
    o.fixed = {{"time.framez", "3"}};
    std::string why = refusal(o);
    EXPECT_NE(why.find("--set time.framez"), std::string::npos) << why;
    o.fixed = {{"time.cfl", "3"}};
    why = refusal(o);
    EXPECT_NE(why.find("--set time.cfl"), std::string::npos) << why;
}
