// SPDX-License-Identifier: Apache-2.0
/// @file Simulation.h
/// @brief The frame driver: builds the scene's stages and advances the state frame by frame.
#pragma once

#include <spindrift/SimState.h>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spindrift {

/// A failure during the run (e.g. the solver produced NaN). The CLI maps it to exit code 1.
struct SimulationError : std::runtime_error {
    using std::runtime_error::runtime_error;
};
/// The run was asked to stop; the frame in progress is discarded. Exit code 130.
struct Interrupted : std::runtime_error {
    Interrupted() : std::runtime_error("interrupted") {}
};

/// What the stages of one substep report back to the driver.
struct SubstepDiagnostics {
    int pressureIterations = 0;
    double pressureResidual = 0;
    bool pressureConverged = true;
    uint64_t pressureUnknowns = 0;
    double pressureSolveSeconds = 0; ///< CG alone (assembly excluded)
    double pressureSetupSeconds = 0; ///< of which building the preconditioner
    double volumeDivergence = 0;     ///< divergence volume control asked of the liquid (1/s)
};

/// The one clock of what comes in and what goes out, the host applications' (Houdini's, Blender's):
/// frame F holds the state at t = (F - 1) / fps, frame 1 the start. A cache's frame F, a collider
/// sequence's file F (with its `start_frame` 1) and a preview F are the same instant; a run of
/// time.frames N writes frames 1 (the start) to N + 1. A state @a framesDone frames in
/// (SimState::frame) is frame cacheFrame(framesDone).
constexpr int cacheFrame(int framesDone) { return framesDone + 1; }

struct FrameStats {
    int frame = 0;              ///< the frame's number on the clock (cacheFrame; 1: the start)
    double time = 0;            ///< simulated time at the end of the frame (s)
    int substeps = 0;
    bool substepsLimited = false; ///< time.max_substeps forced a step above the CFL limit
    bool substepsRaised = false;  ///< more substeps than time.max_substeps, to keep time.max_cfl
    /// Of a raised frame: whether the step at max_cfl was the approach limit's (liquid closing
    /// on a solid across air, time.approach_cfl) rather than the velocity's.
    bool raisedForApproach = false;
    double maxCfl = 0;          ///< largest max|u| dt / dx over the substeps
    double maxVelocity = 0;     ///< max |u| component (faces, SPH particles) at frame end (m/s)
    double wallSeconds = 0;
    std::vector<std::pair<std::string, double>> stageSeconds; ///< in stage order
    /// output.stage_volumes: each stage's change of the liquid and of the spray volume (m^3),
    /// summed over the frame's substeps, in stage order.
    struct StageVolume {
        std::string stage;
        double liquid = 0, spray = 0;
    };
    std::vector<StageVolume> stageVolumes;
    double liquidVolume = 0;    ///< m^3
    double volumeTarget = 0;    ///< m^3, what volume control holds the liquid to
    double maxVolumeDivergence = 0; ///< largest |divergence| volume control asked for (1/s)
    uint64_t liquidVoxels = 0;  ///< active voxels of the level set band
    uint64_t velocityVoxels = 0;
    int pressureIterations = 0; ///< largest over the substeps
    double pressureResidual = 0;///< largest over the substeps
    int pressureFailures = 0;   ///< substeps whose solve did not converge
    uint64_t pressureUnknowns = 0;   ///< liquid cells in the last solve
    int pressureIterationsTotal = 0; ///< summed over the substeps
    double pressureSolveSeconds = 0; ///< CG time summed over the substeps
    double pressureSetupSeconds = 0; ///< of which building the preconditioner
    uint64_t markerParticles = 0, sprayParticles = 0, bubbleParticles = 0, foamParticles = 0,
             mistParticles = 0;
    int spraySubsteps = 0;      ///< one-way: the spray pass's substeps this frame
    double sprayVolume = 0;     ///< m^3: SPH particles * dx^3 / target_particles_per_cell
    uint64_t sphUnknowns = 0;   ///< cells in the last SPH solve
    int sphIterations = 0;      ///< largest SPH CG iteration count over the substeps
    double peakMemoryMB = 0;    ///< peak resident set size of the process
    /// Set on the first frame of a run whose liquid is off its target by more than
    /// liquid.volume_control.warn_error: by how much, where, what helps (core/VolumeWatch.h).
    std::string volumeWarning;
};

/// Why a frame took more substeps than time.max_substeps (FrameStats::substepsRaised): what the
/// progress line's warning and report.json say.
std::string substepsRaisedReason(const FrameStats& stats);

class Stage;
namespace sph {
class OneWaySpray;
}

class Simulation {
public:
    /// Start from the scene's initial state.
    explicit Simulation(const Scene& scene);
    /// Continue from a given state (a checkpoint).
    Simulation(const Scene& scene, SimState state);
    ~Simulation();
    Simulation(const Simulation&) = delete;
    Simulation& operator=(const Simulation&) = delete;

    /// Advance to the end of the next frame. @a interrupted is polled between substeps; when it
    /// returns true the frame is abandoned with Interrupted (the state is then undefined).
    /// @a onSubstep(k) is called after substep k. Throws SimulationError on NaN.
    FrameStats advanceFrame(const std::function<bool()>& interrupted = {},
                            const std::function<void(int)>& onSubstep = {});
    /// The present state's figures, no step taken (the start state's report entry, frame 1).
    FrameStats currentStats() const;

    const SimState& state() const { return mState; }
    SimState& state() { return mState; }
    const Scene& scene() const { return mScene; }
    /// Names of the stages this scene runs, in order.
    std::vector<std::string> stageNames() const;

private:
    void buildStages();
    double substepLength(double timeLeft) const;
    void checkVolumeHeld(const FrameStats& stats) const;
    /// Fill @a stats with the state's volumes, particle counts and sizes.
    void measure(FrameStats& stats) const;
    double sprayVolume() const;
    /// The longest step at which the liquid's fastest face moves @a cfl cells and the fastest SPH
    /// particle @a sprayCfl.
    /// Given @a byApproach, whether the approach limit set the step.
    double stepAtCfl(double cfl, double sprayCfl, double timeLeft, bool* byApproach = nullptr) const;
    double maxSprayVelocity() const;

    Scene mScene;
    SimState mState;
    std::vector<std::unique_ptr<Stage>> mStages;
    std::unique_ptr<sph::OneWaySpray> mOneWay; ///< one-way coupling: the frame's spray pass
    bool mMovingColliders = false;
    bool mVolumeWarned = false; ///< the run has said its liquid is off its target
    /// One-way: advance the spray over the frame just finished, then copy in this frame's
    /// removed markers at their frame-end state.
    void advanceOneWaySpray(double frameStart, double frameEnd,
                            const std::function<bool()>& interrupted, FrameStats& stats);
};

/// Peak resident set size of this process so far (MB).
double peakMemoryMB();

/// Memory held by the state's grids (MB).
double stateMemoryMB(const SimState& state);

} // namespace spindrift
