// SPDX-License-Identifier: Apache-2.0
/// @file Rk2Path.h
/// @brief `rk2Path`: the midpoint rule along a velocity field over a time @a h, in sub-steps
/// that each move at most @a maxMove. The level set's back-traces (h < 0, index space, double)
/// and the markers' moves (h > 0, world space, float) share it, so both honour
/// `solver.trace_step_cells` the same way.
#pragma once

#include <cmath>

namespace spindrift {

/// Move @a x through @a velocity(x) for @a h. A sub-step's length is judged from the velocity
/// at its start: a path that would move farther than @a maxMove is split into that many equal
/// sub-steps (a single midpoint step across many cells cuts across curved streamlines). Each
/// point is passed through @a clamp (say, to the domain) before the velocity is read there.
/// Arithmetic stays in the vector's own precision.
template<typename Vec, typename Real, typename Velocity, typename Clamp>
Vec rk2Path(Vec x, Real h, Real maxMove, Velocity&& velocity, Clamp&& clamp)
{
    constexpr int kMaxSubsteps = 256; // a CFL-256 step still ends: the last one takes the rest
    Real left = h;
    for (int k = 0; k < kMaxSubsteps && left != Real(0); ++k) {
        const Vec v = velocity(x);
        const Real moved = v.length() * std::abs(left);
        Real step = left;
        if (moved > maxMove && k + 1 < kMaxSubsteps) step = left / std::ceil(moved / maxMove);
        const Vec mid = clamp(x + Real(0.5) * step * v);
        x = clamp(x + step * velocity(mid));
        left = step == left ? Real(0) : left - step;
    }
    return x;
}

/// rk2Path without a clamp.
template<typename Vec, typename Real, typename Velocity>
Vec rk2Path(Vec x, Real h, Real maxMove, Velocity&& velocity)
{
    return rk2Path(x, h, maxMove, velocity, [](const Vec& y) { return y; });
}

} // namespace spindrift
