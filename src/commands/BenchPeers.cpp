// SPDX-License-Identifier: Apache-2.0
#include "commands/BenchPeers.h"

#include "commands/BenchChild.h"
#include "commands/BenchScenes.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace spindrift::bench {

namespace fs = std::filesystem;

namespace {

constexpr int kRounds = 2; ///< runs of each program per case, alternating

/// Where Mantaflow is: MANTA (its executable) and its scene script.
struct Mantaflow {
    std::string executable, script;
    std::string problem; ///< why it cannot run, or empty
};

Mantaflow findMantaflow()
{
    Mantaflow m;
    const char* exe = std::getenv("MANTA");
    if (!exe || !*exe) {
        m.problem = "needs MANTA";
        return m;
    }
    m.executable = exe;
    if (const char* script = std::getenv("MANTA_SCENE"); script && *script) {
        m.script = script;
    } else {
        // The source tree's copy, beside the build folder holding this executable.
        std::error_code ec;
        const fs::path self = fs::canonical("/proc/self/exe", ec);
        if (!ec) m.script = (self.parent_path().parent_path() / "tools" /
                             "mantaflow_dam_break.py").string();
    }
    std::error_code ec;
    if (!fs::is_regular_file(m.executable, ec)) m.problem = "MANTA " + m.executable + " not found";
    else if (!fs::is_regular_file(m.script, ec))
        m.problem = "MANTA_SCENE " + (m.script.empty() ? std::string("?") : m.script) +
                    " not found";
    return m;
}

/// One Mantaflow run of the peer scene script, its figures from its RESULT line.
struct MantaRun {
    bool ok = false;
    double secondsPerFrame = 0, stepsPerFrame = 0; ///< the frames' loop only
    double wallSeconds = 0, peakMB = 0;            ///< the whole process
};

/// The value after "key=" in @a line, or NaN.
double field(const std::string& line, const std::string& key)
{
    const auto at = line.find(" " + key + "=");
    if (at == std::string::npos) return std::nan("");
    return std::strtod(line.c_str() + at + key.size() + 2, nullptr);
}

MantaRun runMantaflow(const Mantaflow& m, const PeerCase& c)
{
    MantaRun r;
    TempDir dir;
    if (dir.path.empty()) return r;
    const std::string log = (dir.path / "manta.log").string();
    const ProcessRun p = runProcess(
        {m.executable, m.script},
        {{"RES", std::to_string(c.cells)}, {"FRAMES", std::to_string(c.frames)}}, log);
    r.wallSeconds = p.wallSeconds;
    r.peakMB = p.peakMB;
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("RESULT ", 0) != 0) continue;
        r.secondsPerFrame = field(line, "s_per_frame");
        r.stepsPerFrame = field(line, "steps_per_frame");
        r.ok = p.exitCode == 0 && std::isfinite(r.secondsPerFrame);
    }
    return r;
}

/// The smaller of each figure over a case's runs: the least disturbed on a shared machine.
struct Best {
    double secondsPerFrame = 1e30, substepsPerFrame = 0, wallSeconds = 1e30, peakMB = 1e30;
    bool ok = false;
    void add(bool runOk, double perFrame, double substeps, double wall, double peak)
    {
        if (!runOk) return;
        ok = true;
        if (perFrame < secondsPerFrame) {
            secondsPerFrame = perFrame;
            substepsPerFrame = substeps;
        }
        wallSeconds = std::min(wallSeconds, wall);
        peakMB = std::min(peakMB, peak);
    }
};

Cell ratio(const Best& a, const Best& b, double Best::*figure)
{
    if (!a.ok || !b.ok) return Cell("");
    return num(a.*figure / b.*figure, "%.2f");
}

} // namespace

void benchSideBySide(Report& report, const BenchOptions& options)
{
    const Mantaflow manta = findMantaflow();
    const bool withManta = manta.problem.empty();
    std::vector<PeerCase> cases(std::begin(kPeerCases), std::end(kPeerCases));
    if (options.quick) cases = {{"peer64", 64, 8}};
    const int rounds = withManta ? kRounds : 1;
    std::string title =
        "Side by side with Mantaflow: the peer tank (1 m, walled on all six sides, a 0.25 x 0.5 "
        "x 1 m dam, 30 fps) as whole processes, `spindrift run` at its defaults against "
        "Mantaflow's narrow-band FLIP at Blender's defaults (CFL 4, 1-4 steps a frame, 8 "
        "particles a cell)";
    title += withManta ? ", in turn, " + std::to_string(rounds) +
                             " runs each, each figure the smaller of its runs"
                       : " (Mantaflow: " + manta.problem + ")";
    if (options.threads > 0)
        title += "; Spindrift on " + std::to_string(options.threads) +
                 " threads, Mantaflow on every core (it has no thread setting)";
    Table& t = report.table(
        title, {"scene", "frames", "Spindrift s/frame", "substeps/frame", "Mantaflow s/frame",
                "steps/frame", "s/frame ratio (goal <= 0.5)", "Spindrift whole s",
                "Mantaflow whole s", "whole ratio (goal <= 1)", "Spindrift peak MB",
                "Mantaflow peak MB", "peak ratio (goal <= 1)"});
    std::vector<std::string> extra;
    if (options.threads > 0) extra = {"--threads", std::to_string(options.threads)};
    nlohmann::json json = nlohmann::json::object();
    for (const PeerCase& c : cases) {
        Best ours, theirs;
        for (int round = 0; round < rounds; ++round) {
            report.progress(std::string(c.name) + ": spindrift run, run " +
                            std::to_string(round + 1));
            const ChildRun s = runInChild(peerTankJson(c.cells, c.frames), extra);
            ours.add(s.ok, s.secondsPerFrame, double(s.substeps) / std::max(1, s.frames),
                     s.wallSeconds, s.peakMB);
            if (!withManta) continue;
            report.progress(std::string(c.name) + ": Mantaflow, run " + std::to_string(round + 1));
            const MantaRun m = runMantaflow(manta, c);
            theirs.add(m.ok, m.secondsPerFrame, m.stepsPerFrame, m.wallSeconds, m.peakMB);
        }
        const auto figure = [](const Best& b, double Best::*f, const char* format) {
            return b.ok ? num(b.*f, format) : Cell("failed");
        };
        const auto mantaCell = [&](double Best::*f, const char* format) {
            return withManta ? figure(theirs, f, format) : Cell(manta.problem);
        };
        t.add({c.name, integer(uint64_t(c.frames)),
               figure(ours, &Best::secondsPerFrame, "%.3f"),
               figure(ours, &Best::substepsPerFrame, "%.2f"),
               mantaCell(&Best::secondsPerFrame, "%.3f"),
               mantaCell(&Best::substepsPerFrame, "%.2f"),
               ratio(ours, theirs, &Best::secondsPerFrame),
               figure(ours, &Best::wallSeconds, "%.1f"), mantaCell(&Best::wallSeconds, "%.1f"),
               ratio(ours, theirs, &Best::wallSeconds), figure(ours, &Best::peakMB, "%.0f"),
               mantaCell(&Best::peakMB, "%.0f"), ratio(ours, theirs, &Best::peakMB)});
        nlohmann::json row = {{"frames", c.frames}};
        if (ours.ok)
            row["spindrift"] = {{"seconds_per_frame", ours.secondsPerFrame},
                                {"substeps_per_frame", ours.substepsPerFrame},
                                {"whole_seconds", ours.wallSeconds},
                                {"peak_mb", ours.peakMB}};
        if (theirs.ok)
            row["mantaflow"] = {{"seconds_per_frame", theirs.secondsPerFrame},
                                {"steps_per_frame", theirs.substepsPerFrame},
                                {"whole_seconds", theirs.wallSeconds},
                                {"peak_mb", theirs.peakMB}};
        json[c.name] = row;
    }
    report.extra["side_by_side"] = json;
}

} // namespace spindrift::bench
