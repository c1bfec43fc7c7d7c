// SPDX-License-Identifier: Apache-2.0
/// @file SolidExtension.h
/// @brief The liquid's phi inside a collider: the liquid's field beside it, continued linearly.
///
/// A collider's face is no liquid surface: phi in solid cells continues the liquid beside
/// them, so the interpolation that advection, reinitialisation, the volume measure and meshing
/// do across the face sees liquid against the wall, not air.
///
/// The continuation is linear (the value two cells beyond the collider surface plus the
/// liquid's slope there times the step back), not constant along the collider's normal:
/// copying the value along a slanted normal reads phi at another height, so a flat surface
/// meeting a sphere bent down inside it, reinitialisation pulled the liquid beside the sphere
/// down with it, and still water pierced by a sphere lost volume there every step and flowed
/// towards it at 2e-4 m/s (with volume control the loss was pumped back in, a steady
/// circulation). Linear, a plane surface continues as the same plane whatever the angle.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>

namespace spindrift {

/// phi at solid cell @a c: sampled two cells beyond the collider surface along the collider's
/// normal (the gradient of its signed distance @a solid), continued back to @a c with the
/// slope of phi there. A cell with no usable normal (the middle of a one-cell wall) keeps
/// its own value.
template<typename AccT, typename SolidAccT>
float valueOutsideSolid(AccT& phi, SolidAccT& solid, const openvdb::Coord& c, double dx)
{
    using openvdb::tools::BoxSampler;
    openvdb::Vec3d n;
    for (int a = 0; a < 3; ++a) {
        openvdb::Coord lo = c, hi = c;
        lo[a] -= 1;
        hi[a] += 1;
        n[a] = solid.getValue(hi) - solid.getValue(lo);
    }
    const double len = n.length();
    if (len < 1e-12) return phi.getValue(c);
    n /= len;
    // Cells to step out: two beyond the collider surface, so that neither sample's stencil
    // (within sqrt 3 cells of it) reads a solid cell, whose value is this extension's own
    // from the step before: through the slope that feedback has a gain of about the depth.
    const double depth = -solid.getValue(c) / dx + 2.0;
    const openvdb::Vec3d q = c.asVec3d() + n * depth;
    const double value = BoxSampler::sample(phi, q);
    const double slope = BoxSampler::sample(phi, q + n) - value;  // d phi / d n, per cell
    // phi falling away from the solid as fast as a distance does (slope -dx per cell) means the
    // collider's own face is the nearest surface (liquid drawn against a wall): its slope is
    // not continued, or the wall would become a free surface. Blended over the last quarter.
    const double crossing =
        slope >= 0 ? 1.0 : std::clamp((1.0 + slope / dx) / 0.25, 0.0, 1.0);
    return float(value - depth * slope * crossing);
}

} // namespace spindrift
