// SPDX-License-Identifier: Apache-2.0
/// @file Window.h
/// @brief The simulated window: the world box the domain's cells cover, and domain.follow's
/// moves of it through the sea.
///
/// The window moves in whole cells by moving the transform: every index-space grid is shifted
/// by the same cells, so index space stays [0, cells) and no stage needs to know the window
/// moved. World-space data (the particles, the sea, sources' shapes in the scene) stays put.
#pragma once

#include <spindrift/SimState.h>

namespace spindrift {

struct Window {
    Vec3 min, max;
};

/// The world box of @a s's domain cells now.
Window windowOf(const SimState& s);

/// domain.follow's offset of the window from the scene's domain at time @a t: the target's
/// displacement since t = 0 in whole cells on x and z (multiples of mist's coarsening, so the
/// air grid shifts in whole cells too); zero without domain.follow.
openvdb::Coord followShift(const Scene& scene, double t);

/// Move @a s's window by @a delta cells (x and z) at time @a t: shift every index-space grid,
/// drop the liquid, velocity and particles that leave, and initialise the cells that enter from
/// the ocean's analytic sea at t (surface, velocity, markers; air without an ocean). Volume
/// control's target follows what entered and left.
void moveWindow(SimState& s, const Scene& scene, const openvdb::Coord& delta, double t);

/// @a grid's values moved @a delta cells down (the value at c goes to c - delta), tiles and
/// inactive values included, with @a xform as its transform: the same world place in a window
/// moved by delta.
template<typename GridT>
void shiftIndexSpace(GridT& grid, const openvdb::Coord& delta, const openvdb::math::Transform& xform);

} // namespace spindrift
