// SPDX-License-Identifier: Apache-2.0
/// @file Sweep.h
/// @brief `spindrift sweep`: one validation case over a ladder of resolutions and, optionally,
/// of one setting, each error against an independent reference, with the fitted convergence
/// order; writes sweep.csv, sweep.json and sweep.png (error against wall time, gnuplot).
///
/// Every rung runs in a forked child process, so its peak memory is its own and a crash costs
/// one failed row, not the sweep. This header is free of OpenVDB.
#pragma once

#include <spindrift/Scene.h> // InputError

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace spindrift {

/// Where a sweep is, for a progress line: called when a rung starts, about once a second while
/// it runs, and when it ends.
struct SweepProgress {
    int rung = 0, rungs = 0;   ///< 1-based
    std::string caseName;
    std::string setting;       ///< "key=value", or "" without --param
    int resolution = 0;
    double rungSeconds = 0;    ///< wall time of this rung so far
    double totalSeconds = 0;   ///< wall time of the sweep so far
    bool finished = false;     ///< the rung has ended (ok or failed)
    bool ok = false;           ///< with finished: it produced its measures
};

struct SweepOptions {
    /// zalesak | deformation | hydrostatic | standing_wave | dam_break | sph_targeting
    std::string caseName;
    std::vector<int> resolutions;         ///< empty: the case's default ladder
    std::string paramKey;                 ///< a scene key by its JSON path; "" = no setting ladder
    std::vector<std::string> paramValues; ///< each parsed as JSON (number, bool), else a string
    /// `--set key=value`: scene keys (or the verify cases' settings) held fixed on every rung,
    /// applied before the swept one (e.g. time.fps=30 under a time.cfl ladder).
    std::vector<std::pair<std::string, std::string>> fixed;
    std::string outDir;                   ///< default out/sweep/<case>
    /// Folder with tests/data's reference files (dam_break); $SPINDRIFT_DATA is looked in first,
    /// then this, then ../tests/data beside the executable's folder.
    std::string dataDir;
    int threads = 0;                      ///< TBB threads in each rung's child (0 = all cores)
    std::function<void(const SweepProgress&)> progress;
};

/// One run: one setting value at one resolution.
struct SweepRow {
    std::string value;       ///< the setting's value as given ("" without --param)
    int resolution = 0;      ///< the case's N (cells across its reference length)
    bool ok = false;
    std::string failure;     ///< why the rung failed (exception text, signal), "" when ok
    /// Error measures in the case's order (relative or in the units of the case's README entry).
    std::vector<std::pair<std::string, double>> errors;
    /// Quantities behind the errors, not errors themselves (e.g. the measured period).
    std::vector<std::pair<std::string, double>> values;
    double wallSeconds = 0;  ///< the case in the child, set-up included
    double peakMemoryMB = 0; ///< the child's peak resident set size
    int substeps = 0;        ///< simulation substeps (verify cases: steps)
    int64_t cgIterations = 0;///< pressure CG iterations summed over substeps (SPH: see README)
    /// The named error (NaN if absent).
    double error(const std::string& name) const;
};

/// The fitted convergence order of one setting value: p in error ~ dx^p, the least-squares slope
/// of log(error) against log(N), negated; NaN with fewer than two rungs of positive error.
struct SweepFit {
    std::string value;
    std::vector<std::pair<std::string, double>> orders; ///< per error measure
    double order(const std::string& error) const;       ///< NaN if absent
};

struct SweepResult {
    std::string caseName, paramKey;
    std::vector<std::string> paramValues;   ///< {""} without --param
    std::vector<std::pair<std::string, std::string>> fixed; ///< --set, on every rung
    std::vector<int> resolutions;
    std::string resolutionMeaning;          ///< what N counts, e.g. "cells across the domain"
    std::string description;                ///< the set-up and its reference, one sentence
    std::vector<std::string> errorNames;
    std::vector<std::string> errorLabels;   ///< the same, as the plot's panel titles (with units)
    std::vector<SweepRow> rows;             ///< value-major, resolutions inner
    std::vector<SweepFit> fits;             ///< one per value
    std::string outDir, csvPath, jsonPath, plotPath; ///< plotPath "" when nothing was plotted
    std::string warning;                    ///< one line (e.g. gnuplot missing), or ""
    std::string json;                       ///< the text of sweep.json
    int failures() const;                   ///< rows that failed
};

/// Run the sweep and write DIR/sweep.csv, sweep.json, sweep.dat, sweep.gp and (with gnuplot)
/// sweep.png. Every rung's setting is checked before the first runs: an unknown case, a key the
/// case cannot take, a bad value or a resolution out of range throw InputError naming it. Does
/// no parallel work in the calling process (the rungs are forked from it).
SweepResult runSweep(const SweepOptions& options);

/// Print one row per run and a line per setting with the fitted orders.
void printSweepTable(const SweepResult& result, std::FILE* out = stdout);

/// "32,64,128" -> {32, 64, 128}; InputError naming --resolutions on anything else.
std::vector<int> parseResolutionList(const std::string& text);
/// "key=v1,v2,..." -> key and values; commas inside [...], {...} or "..." do not split, so
/// `physics.gravity=[0,-9.81,0],[0,-4.9,0]` gives two values. InputError naming --param.
void parseParamOption(const std::string& text, std::string& key, std::vector<std::string>& values);
/// "key=value" -> {key, value} (one value: commas inside brackets or quotes are its own);
/// InputError naming --set.
std::pair<std::string, std::string> parseSetOption(const std::string& text);

} // namespace spindrift
