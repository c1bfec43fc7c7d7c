// SPDX-License-Identifier: Apache-2.0
/// @file Verify.h
/// @brief `spindrift verify`: kinematic interface-tracking tests with prescribed velocity fields
/// (Enright, Fedkiw, Ferziger, Mitchell 2002), particle level set against plain level set.
#pragma once

#include <functional>
#include <string>

namespace spindrift {

struct VerifyOptions {
    std::string caseName = "zalesak";  ///< "zalesak" | "deformation"
    int resolution = 100;              ///< cells across the domain
    std::string outDir;                ///< default out/verify/<case>
    bool particleLevelSet = true;      ///< false: --method ls
    int particlesPerCell = 32;
    int reseedSteps = 20;              ///< reseed the markers every N steps (0 = never)
    /// Called after each step with (step, steps, seconds so far), e.g. for a progress line.
    std::function<void(int, int, double)> progress;
};

struct VerifyResult {
    double initialVolume = 0, finalVolume = 0;
    double volumeChange = 0;  ///< (final - initial) / initial
    double shapeError = 0;    ///< L1 of the Heaviside difference to the exact final shape (m^3)
    double shapeErrorRelative = 0; ///< shapeError / exact volume
    double seconds = 0;
    int steps = 0;
    size_t particles = 0;     ///< markers at the end
    std::string outDir;       ///< where initial.vdb and final.vdb went
};

/// Run a case, write DIR/initial.vdb and DIR/final.vdb (grid "surface"). Throws InputError for
/// an unknown case or a resolution below 8.
VerifyResult runVerify(const VerifyOptions& options);

} // namespace spindrift
