// SPDX-License-Identifier: Apache-2.0
/// @file SolidExtension.h
/// @brief The liquid's phi inside a collider: the value just outside it, along its normal.
///
/// A collider's face is no liquid surface: phi in solid cells continues the liquid beside
/// them, so the interpolation that advection, the volume measure and meshing do across the
/// face sees liquid against the wall, not air.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

namespace spindrift {

/// phi sampled one cell beyond the collider surface from solid cell @a c along the collider's
/// normal (the gradient of its signed distance @a solid).
template<typename AccT, typename SolidAccT>
float valueOutsideSolid(AccT& phi, SolidAccT& solid, const openvdb::Coord& c, double dx)
{
    openvdb::Vec3d n;
    for (int a = 0; a < 3; ++a) {
        openvdb::Coord lo = c, hi = c;
        lo[a] -= 1;
        hi[a] += 1;
        n[a] = solid.getValue(hi) - solid.getValue(lo);
    }
    const double len = n.length();
    if (len < 1e-12) return phi.getValue(c);
    const double depth = -solid.getValue(c) / dx + 1.0;  // cells to step out
    return openvdb::tools::BoxSampler::sample(phi, c.asVec3d() + n / len * depth);
}

} // namespace spindrift
