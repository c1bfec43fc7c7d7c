// SPDX-License-Identifier: Apache-2.0
#include "Progress.h"

#include <string>

#include <unistd.h>

#include <cstdio>

namespace spindrift::cli {

namespace {
std::string clock(double seconds)
{
    const long s = long(seconds + 0.5);
    char buf[32];
    if (s >= 3600) std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
    else std::snprintf(buf, sizeof(buf), "%ld:%02ld", s / 60, s % 60);
    return buf;
}
} // namespace

Progress::Progress() : mTerminal(isatty(STDERR_FILENO) == 1) {}

void Progress::update(int frame, int frames, int substep, double secondsPerFrame)
{
    if (!mTerminal) return;
    const std::string eta = secondsPerFrame > 0
                                ? clock(secondsPerFrame * (frames - frame + 1))
                                : std::string("--:--");
    std::fprintf(stderr, "\r\033[Kframe %d/%d  substep %d  %.2f s/frame  ETA %s", frame, frames,
                 substep, secondsPerFrame, eta.c_str());
    std::fflush(stderr);
    mLineOpen = true;
}

void Progress::frameDone(const FrameStats& s, int frames, const std::string& file)
{
    ++mFramesDone;
    if (s.substepsRaised && !mWarnedRaised) {  // once a run: report.json lists every frame
        mWarnedRaised = true;
        if (mLineOpen) std::fprintf(stderr, "\n");
        mLineOpen = false;
        std::fprintf(stderr, "spindrift: warning: %s (listed in report.json)\n",
                     substepsRaisedReason(s).c_str());
    }
    if (!s.volumeWarning.empty()) {  // once a run (Simulation): the volumes are in report.json
        if (mLineOpen) std::fprintf(stderr, "\n");
        mLineOpen = false;
        std::fprintf(stderr, "spindrift: warning: %s\n", s.volumeWarning.c_str());
    }
    if (mTerminal) return;  // the live line says it all
    std::string sph;
    if (s.sprayVolume > 0)
        sph = ", spray " + std::to_string(s.sprayParticles) + " particles (SPH " +
              std::to_string(s.sphIterations) + " it)";
    if (s.mistParticles > 0) sph += ", mist " + std::to_string(s.mistParticles);
    std::fprintf(stderr,
                 "frame %d/%d: %d substeps, %.2f s, max|u| %.3g m/s, volume %.6g m^3, "
                 "pressure %d it%s -> %s\n",
                 s.frame, frames, s.substeps, s.wallSeconds, s.maxVelocity, s.liquidVolume,
                 s.pressureIterations, sph.c_str(), file.c_str());
}

void Progress::finish()
{
    if (mLineOpen) std::fprintf(stderr, "\n");
    mLineOpen = false;
}

} // namespace spindrift::cli
