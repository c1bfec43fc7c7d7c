// SPDX-License-Identifier: Apache-2.0
/// @file Stage.h
/// @brief One named stage of a simulation substep, acting on the owned SimState.
///
/// The driver (Simulation.cpp) builds the list of stages a scene needs once, runs them in order
/// every substep and times each one; stages never time themselves.
#pragma once

#include <spindrift/Simulation.h>

#include <memory>
#include <vector>

namespace spindrift {

/// What a stage may read and report during one substep.
struct StepContext {
    const Scene& scene;
    double dt = 0;          ///< substep length (s)
    SubstepDiagnostics& diag;
    bool endsFrame = false; ///< the substep's end is the frame's
};

class Stage {
public:
    virtual ~Stage() = default;
    virtual const char* name() const = 0;
    virtual void run(SimState& state, StepContext& ctx) = 0;
};

/// Moving colliders placed at the substep's end time (stages/MoveColliders.cpp).
std::unique_ptr<Stage> makeMoveCollidersStage(const Scene& scene);
/// domain.follow: moves the window with its target (first in the substep).
std::unique_ptr<Stage> makeFollowWindowStage(const Scene& scene);
std::unique_ptr<Stage> makeAdvectStage(const Scene& scene);
std::unique_ptr<Stage> makeForcesStage(const Scene& scene);
std::unique_ptr<Stage> makeWallFrictionStage(const Scene& scene);
std::unique_ptr<Stage> makeProjectStage(const Scene& scene);
std::unique_ptr<Stage> makeExtrapolateStage(const Scene& scene);
std::unique_ptr<Stage> makeAdvectParticlesStage(const Scene& scene);
std::unique_ptr<Stage> makeCorrectLevelSetStage(const Scene& scene);
/// sphMove, sphWeights, sphRasterise, sphSolve, sphGather (stages/Sph.cpp).
std::vector<std::unique_ptr<Stage>> makeSphStages(const Scene& scene);
/// Two-way coupling: sphMove, sphWeights, sphRasterise, coupledProject, @a extrapolate,
/// sphGather and, with spray.conversion, convertSpray (stages/Sph.cpp).
std::vector<std::unique_ptr<Stage>> makeTwoWayStages(const Scene& scene,
                                                     std::unique_ptr<Stage> extrapolate);
/// Liquid sources filling their shapes (stages/Sources.cpp).
std::unique_ptr<Stage> makeLiquidSourcesStage(const Scene& scene);
/// Liquid sinks removing what is inside them (stages/Sinks.cpp).
std::unique_ptr<Stage> makeLiquidSinksStage(const Scene& scene);
/// Surfaced bubbles riding the surface (stages/Foam.cpp).
std::unique_ptr<Stage> makeFoamStage(const Scene& scene);
/// liquid.active_depth: the still reservoir under the simulated band (stages/Reservoir.cpp).
std::unique_ptr<Stage> makeReservoirStage(const Scene& scene);
/// Relaxation toward the analytic sea along the boundary layers' sides (stages/BoundaryLayer.cpp).
std::unique_ptr<Stage> makeBoundaryLayerStage(const Scene& scene);
/// Mist: the secondary air simulation and its particles (stages/Mist.cpp, mist/AirSim.cpp).
std::unique_ptr<Stage> makeMistStage(const Scene& scene);

} // namespace spindrift
