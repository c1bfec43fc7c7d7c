// SPDX-License-Identifier: Apache-2.0
// The bench's side-by-side table: what it reads from each program and how it divides it.
#include "TestUtil.h"

#include "commands/BenchChild.h"
#include "commands/BenchPeers.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace {

using spindrift::test::TempDir;

/// The bench's JSON object after benchSideBySide in quick mode (peer64's first 8 frames).
nlohmann::json sideBySide()
{
    spindrift::bench::spindriftExecutable() = SPINDRIFT_CLI;
    std::FILE* out = std::tmpfile();
    spindrift::BenchOptions options;
    options.quick = true;
    options.json = true;
    spindrift::bench::Report report(out, true);
    spindrift::bench::benchSideBySide(report, options);
    report.finish();
    std::rewind(out);
    std::string text;
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof buf, out)) > 0;) text.append(buf, n);
    std::fclose(out);
    return nlohmann::json::parse(text);
}

} // namespace

TEST(BenchSideBySide, ReadsMantaflowsResultLineAndRatiosTheFramesAlone)
{
    // A stand-in for Mantaflow that prints its RESULT line from the environment the bench
    // gives it: s_per_frame 0.<RES>, steps_per_frame <FRAMES>.
    TempDir dir("bench_manta");
    const std::string manta = (dir.path / "manta").string();
    std::ofstream(manta) << "#!/bin/sh\necho \"RESULT res=$RES frames=$FRAMES steps=1 "
                            "loop_wall_s=1 s_per_frame=0.$RES steps_per_frame=$FRAMES\"\n";
    std::filesystem::permissions(manta, std::filesystem::perms::owner_all);
    const std::string script = (dir.path / "scene.py").string();
    std::ofstream(script) << "# read by the stand-in's shell, never\n";
    setenv("MANTA", manta.c_str(), 1);
    setenv("MANTA_SCENE", script.c_str(), 1);
    const nlohmann::json j = sideBySide();
    unsetenv("MANTA");
    unsetenv("MANTA_SCENE");

    const auto& row = j["side_by_side"]["peer64"];
    ASSERT_TRUE(row.contains("mantaflow")) << j.dump();
    ASSERT_TRUE(row.contains("spindrift")) << j.dump();
    EXPECT_DOUBLE_EQ(row["mantaflow"]["seconds_per_frame"].get<double>(), 0.64); // RES=64
    EXPECT_DOUBLE_EQ(row["mantaflow"]["steps_per_frame"].get<double>(), 8.0);    // FRAMES=8
    EXPECT_GT(row["mantaflow"]["peak_mb"].get<double>(), 0.0);
    // Spindrift's frames: 8 simulated (the start frame, with no substep, not counted), each
    // at least one substep; the whole process holds them and more.
    const auto& s = row["spindrift"];
    EXPECT_GE(s["substeps_per_frame"].get<double>(), 1.0);
    EXPECT_GT(s["whole_seconds"].get<double>(), 8 * s["seconds_per_frame"].get<double>());
    EXPECT_GT(s["peak_mb"].get<double>(), 0.0);
    // The table's ratio is Spindrift's time per frame over the stand-in's.
    const auto& table = j["tables"][0];
    const auto& cells = table["rows"][0];
    const auto& columns = table["columns"];
    for (size_t c = 0; c < columns.size(); ++c)
        if (columns[c] == "s/frame ratio (goal <= 0.5)")
            EXPECT_NEAR(cells[c].get<double>(), s["seconds_per_frame"].get<double>() / 0.64,
                        1e-12);
}

TEST(BenchSideBySide, WithoutMantaTheRowsSayWhatTheRatioNeeds)
{
    unsetenv("MANTA");
    const nlohmann::json j = sideBySide();
    EXPECT_TRUE(j["side_by_side"]["peer64"].contains("spindrift"));
    EXPECT_FALSE(j["side_by_side"]["peer64"].contains("mantaflow"));
    const auto& cells = j["tables"][0]["rows"][0];
    EXPECT_EQ(cells[4].get<std::string>(), "needs MANTA");
}
