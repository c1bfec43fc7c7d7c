// SPDX-License-Identifier: Apache-2.0
/// @file ClosedSurface.h
/// @brief The liquid surface as renderers and mesh tools must see it: a closed level set.
///
/// The solver's own phi is not one. Beyond walls its ghost cells copy the nearest domain cell
/// (the surface meets a wall at a right angle), so liquid touching a wall runs on through it,
/// and inside colliders phi continues the value just outside. Both serve the solver; a signed
/// distance consumer (volume-to-mesh, Houdini's VDB tools, an SDF shader) would see liquid
/// outside the tank. This clips the liquid to the domain box and subtracts the colliders.
#pragma once

#include <spindrift/SimState.h>

namespace spindrift {

/// phi_out = max(phi, d_domain, -phi_collider) inside the domain, where d_domain is the signed
/// distance to the domain box (negative inside); beyond its sides, |phi_out| of the mirror cell. Band voxels are added where the liquid's inside meets the
/// domain's sides or a collider, so the result is closed there: negative only inside the domain,
/// every inactive value and tile signed consistently (+background outside the liquid). Cost
/// follows the liquid's band and its contact area with walls and colliders, never the domain.
openvdb::FloatGrid::Ptr closedSurface(const SimState& state);

} // namespace spindrift
