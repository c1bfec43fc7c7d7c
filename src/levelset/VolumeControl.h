// SPDX-License-Identifier: Apache-2.0
/// @file VolumeControl.h
/// @brief The divergence that returns the liquid's lost volume (Kim et al. 2007), see
/// VolumeControlSpec in Scene.h.
///
/// The level set loses volume wherever the liquid gets thinner than the grid can hold: a
/// splashing sheet or drop below a cell shrinks under advection and reinitialisation, and the
/// particle level set can only restore errors larger than its markers' radii (0.1-0.5 dx). The
/// controller measures the error once per substep and the projection spreads the correction
/// over every liquid cell, so the interface moves out by a fraction of a cell per second
/// everywhere instead of being offset anywhere in particular.
#pragma once

#include <spindrift/SimState.h>

namespace spindrift {

/// The divergence (1/s) to ask of every liquid cell this substep: a PI controller on the
/// relative volume error x, c = -(x/tau + I/(16 tau^2))/(1 + x) with I the integral of x (the
/// pair of gains damps at twice the critical ratio, so no oscillation), clamped to
/// +-0.2/tau so a sudden large error is returned over several tau instead of in one substep.
/// Advances state.volumeErrorIntegral by x dt unless clamped (no wind-up).
double volumeControlDivergence(SimState& state, const VolumeControlSpec& spec, double dt);

/// Volume per second (m^3/s) that leaves the liquid cells through open domain sides (outflow
/// only: nothing beyond them is liquid) and crosses the sides open onto the sea both ways (the
/// sea's face velocity; negative: inflow). The advection calls it with the u^n it moves the
/// surface by: liquid that leaves the domain is no loss for volume control to return.
double openSideOutflow(const SimState& state, const Scene& scene);

/// Two-way coupling: @a particles SPH particles (negative: liquid into spray) moved between the
/// spray and the liquid (removal of escaped markers, reincorporation, conversion of dense
/// spray). Each is dx^3 / spray.target_particles_per_cell of liquid, which the liquid's target
/// gains or loses, so volume control holds liquid + spray: what the level set could not hold and
/// the spray carries is not made again in the liquid, and spray that joins it is not taken away.
/// One-way spray and off: nothing (one-way's spray is an extra, the liquid holds its own).
void bookSprayExchange(SimState& state, const Scene& scene, double particles);

} // namespace spindrift
