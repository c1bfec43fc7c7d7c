// SPDX-License-Identifier: Apache-2.0
/// @file Progress.h
/// @brief A live progress line on a terminal, plain log lines otherwise.
#pragma once

#include <spindrift/Simulation.h>

#include <string>

namespace spindrift::cli {

class Progress {
public:
    Progress();  ///< detects whether stderr is a terminal
    void update(int frame, int frames, int substep, double secondsPerFrame);
    void frameDone(const FrameStats& stats, int frames, const std::string& file);
    void finish();

private:
    bool mTerminal;
    bool mLineOpen = false;
    int mFramesDone = 0;
    bool mWarnedRaised = false;
};

} // namespace spindrift::cli
