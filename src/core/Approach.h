// SPDX-License-Identifier: Apache-2.0
/// @file Approach.h
/// @brief The step length at which liquid closing on a solid across air does not press into it.
#pragma once

#include <spindrift/Scene.h>
#include <spindrift/SimState.h>

namespace spindrift {

/// The longest step in which no liquid surface facing a wall or a collider across air (up to
/// @a reach cells of it, along an axis) closes more than @a fraction of the gap, gravity's gain
/// included; infinity when none approaches.
///
/// Within a step the pressure knows nothing of a contact it has not yet seen: a sheet falling
/// at 2.3 m/s moves its whole way, its face next to the floor slows where the velocity goes to
/// the wall's, and the level set between is squeezed. Liquid cannot be compressed back: a sheet
/// 3 cells thick lost 76 % of its volume in the frame it struck the floor at CFL 2.35, 19 % at
/// CFL 1, 5 % at 0.5; with this limit at the default fraction 1 (and CFL 3 elsewhere) 12 %.
double approachStepLength(const SimState& s, const Scene& scene, double fraction, int reach);

} // namespace spindrift
