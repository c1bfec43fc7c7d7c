// SPDX-License-Identifier: Apache-2.0
/// @file SweepCases.h
/// @brief The validation cases `spindrift sweep` runs: each builds its set-up at a resolution
/// with one setting applied, runs it, and measures its errors against an independent reference
/// (private to the library).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace spindrift::sweepcases {

struct CaseInfo {
    std::string name;
    std::vector<int> defaultResolutions;
    std::vector<std::string> errorNames;  ///< in the order rows report them
    std::vector<std::string> errorLabels; ///< panel titles, with units
    std::string resolutionMeaning;        ///< what N counts
    std::string description;              ///< set-up and reference, one sentence
    bool sceneBased = true;               ///< false: runVerify (prescribed velocity, no scene)
};

/// The cases in the order `--help` lists them.
const std::vector<CaseInfo>& allCases();
/// The case named @a name; InputError listing the cases otherwise.
const CaseInfo& findCase(const std::string& name);

/// One rung: the case at one resolution with the setting @a key = @a value ("" = none).
struct Rung {
    std::string caseName;
    int resolution = 0;
    std::string key, value;
    std::string dataFile;   ///< the case's reference file (dam_break), resolved by findDataFile
    std::string scratchDir; ///< a folder the rung may write into (verify's VDBs)
    std::vector<std::pair<std::string, std::string>> fixed; ///< --set: applied before key
};

/// What a rung measured.
struct Measures {
    std::vector<std::pair<std::string, double>> errors, values;
    int substeps = 0;
    int64_t cgIterations = 0;
};

/// A --param value as JSON: a number, bool, null, array or object when it parses as one, else
/// the text as a string ("pls", "jacobi").
nlohmann::json paramValue(const std::string& text);

/// The reference file the case reads ("" if none): $SPINDRIFT_DATA, @a dataDir, then
/// ../tests/data beside the executable's folder. InputError when it is needed and missing.
std::string findDataFile(const std::string& caseName, const std::string& dataDir);

/// Check the rung without running it (cheap, single-threaded, no OpenVDB): the resolution's
/// range, the key and value (a scene case builds and parses its scene, so parseScene names an
/// unknown key or a bad value). Throws InputError.
void checkRung(const Rung& rung);

/// The scene a scene-based rung runs, as JSON ("null" for the verify cases).
nlohmann::json rungScene(const Rung& rung);

/// Run the rung in this process and measure it. Throws on failure (SimulationError, ...).
Measures runRung(const Rung& rung);

} // namespace spindrift::sweepcases
