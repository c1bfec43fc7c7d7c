// SPDX-License-Identifier: Apache-2.0
/// @file StressCases.h
/// @brief The scenes `spindrift stress` runs, each with its stated bounds (private to the
/// library).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace spindrift::stresscases {

struct StressCase {
    std::string name, description;
    bool quick = false;          ///< in the --quick tier (CI)
    nlohmann::json scene;        ///< the whole scene; time.frames is the full tier's
    int quickFrames = 0;         ///< frames in the --quick tier
    /// Liquid (+ SPH) volume at t = 0 (m^3), from the shapes; the reference of the volume check.
    /// With sources the reference is report.json's volume target, which counts what they add.
    double initialVolume = 0;
    bool volumeFromTarget = false;
    double volumeLo = -0.05, volumeHi = 0.05;  ///< stated bounds on V / V_ref - 1, every frame
    /// ... and at the last frame (volume control returns a loss over its time constant).
    double endLo = -1e30, endHi = 1e30;
    /// Energy at t = 0 (J): kinetic, and potential rho |g| V (y_centroid - floor).
    double initialKinetic = 0, initialPotential = 0;
    /// Energy sources and colliders may put in (J), beyond gravity's: per m^3 that a source adds
    /// (J/m^3: rho (v^2 / 2 + |g| height)), and a fixed amount (moving colliders, density
    /// targeting).
    double sourceEnergyPerVolume = 0, extraEnergy = 0;
    /// Kinetic energy allowed above the budget: this fraction of it, plus 1e-3 of the initial
    /// potential energy (spurious currents in still water).
    double energyTolerance = 0.05;
    /// The input may be refused (exit 2 with one line) instead of run: a scene with no room
    /// for liquid is a user's error, not a solver's.
    bool mayRefuse = false;
    /// A limit the solver has today (README "Stress"): a finished run outside its bounds is
    /// flagged "known" and does not fail the suite; a crash, a hang or a NaN still does.
    std::string knownLimit;
};

/// Every case, the quick tier's marked, in the order they run.
const std::vector<StressCase>& allStressCases();

} // namespace spindrift::stresscases
