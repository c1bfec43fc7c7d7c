// SPDX-License-Identifier: Apache-2.0
/// @file Report.h
/// @brief `DIR/report.json`: per-frame stage timings and solver diagnostics of a run.
#pragma once

#include <spindrift/Simulation.h>

#include <memory>
#include <string>

namespace spindrift {

class RunReport {
public:
    /// A new report for @a scene; with @a resumeAfterFrame >= 0 the frames 1..resumeAfterFrame
    /// of an existing `DIR/report.json` are kept (later ones are dropped: they will be redone).
    RunReport(const Scene& scene, const std::string& dir, int resumeAfterFrame = -1);
    ~RunReport();
    void addFrame(const FrameStats& stats);
    void addWarning(const std::string& message);
    /// Rewrite the file atomically (after every frame, so a killed run keeps its report).
    void write() const;
    std::string path() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace spindrift
