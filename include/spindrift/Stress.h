// SPDX-License-Identifier: Apache-2.0
/// @file Stress.h
/// @brief `spindrift stress`: scenes built to break solvers, each run through the real command
/// line (`spindrift run`) in its own process and judged from the outside: its exit code, its
/// last line, and every cached frame read back.
///
/// A case passes one of three ways: it finished, every cached value is finite, its kinetic
/// energy never exceeded what gravity released plus what sources and colliders put in (with the
/// case's stated tolerance) and its volume stayed within the case's stated bounds; or it stopped
/// cleanly (exit 1, its last line "spindrift: run failed: ...", every earlier frame intact); or
/// its input was refused (exit 2, one line). Anything else (a signal, a hang, a NaN in a cache, a
/// finished run that lost its liquid or gained energy) fails. This header is free of OpenVDB.
#pragma once

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace spindrift {

struct StressOptions {
    std::string outDir = "out/stress";  ///< one folder per case: scene, cache, log
    bool quick = false;                 ///< the fast subset (CI), fewer frames
    std::string cli;                    ///< the spindrift executable to run the cases with
    std::vector<std::string> only;      ///< case names to run (empty: all of the tier)
    int threads = 0;                    ///< --threads for each run (0: all cores)
    double timeoutSeconds = 900;        ///< a run still going after this is a hang
    std::function<void(const std::string&)> progress;  ///< one line as each case starts / ends
};

struct StressRow {
    std::string name, description;
    std::string outcome;       ///< "finished" | "stopped" | "refused" | "crashed" | "hung"
    bool passed = false;
    std::string knownLimit;    ///< failed its bounds where the solver has a stated limit
    std::string reason;        ///< why it failed (or the clean stop's line), "" when all is well
    int exitCode = 0;          ///< -signal if killed
    int frames = 0;            ///< cached frames read back
    int expectedFrames = 0;
    double maxSpeed = 0;       ///< m/s, largest cell-centred liquid speed in the cache
    double maxKineticEnergy = 0;   ///< J, over the cached frames
    double worstEnergyMargin = 0;  ///< max over frames of KE - allowed KE (J; <= 0 passes)
    double volumeChange = 0;   ///< final (liquid + spray) / reference - 1
    double worstVolumeChange = 0;  ///< the largest |change| over the frames, signed
    double volumeLo = 0, volumeHi = 0;  ///< the case's stated bounds on the change
    double wallSeconds = 0;
    int maxSubsteps = 0;       ///< most substeps in a frame (report.json)
};

struct StressResult {
    std::vector<StressRow> rows;
    bool allPassed = true;
    std::string outDir;
};

/// Names of the cases of a tier, in the order they run.
std::vector<std::string> stressCaseNames(bool quick);

/// Run the cases; writes DIR/stress.json and DIR/<case>/. Throws InputError for an unknown
/// case name in @a options.only or an unusable CLI path.
StressResult runStress(const StressOptions& options);

void printStressTable(const StressResult& result, std::FILE* out = stdout);

} // namespace spindrift
