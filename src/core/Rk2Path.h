// SPDX-License-Identifier: Apache-2.0
/// @file Rk2Path.h
/// @brief `rk2Path`: the midpoint rule along a velocity field over a time @a h, in sub-steps
/// that each move at most @a maxMove. The level set's back-traces (h < 0, index space, double)
/// and the markers' moves (h > 0, world space, float) share it, so both honour
/// `solver.trace_step_cells` the same way.
#pragma once

#include <cmath>
#include <type_traits>

namespace spindrift {

/// rk2Path's cap on sub-steps.
constexpr int kRk2MaxSubsteps = 256; // a CFL-256 step still ends: the last one takes the rest

/// Sub-step @a k of rk2Path from @a x with @a left of the time to go, given the velocity
/// @a v at x; returns the midpoint, where the caller reads the velocity for finishStep.
template<typename Vec, typename Real, typename Clamp>
Vec beginStep(const Vec& x, const Vec& v, Real left, int k, Real maxMove, Real& step,
              Clamp&& clamp)
{
    const Real moved = v.length() * std::abs(left);
    step = left;
    if (moved > maxMove && k + 1 < kRk2MaxSubsteps) step = left / std::ceil(moved / maxMove);
    return clamp(x + Real(0.5) * step * v);
}

/// The end of a sub-step: @a x moves by @a step at the midpoint's velocity @a vMid.
template<typename Vec, typename Real, typename Clamp>
void finishStep(Vec& x, const Vec& vMid, Real& left, Real step, Clamp&& clamp)
{
    x = clamp(x + step * vMid);
    left = step == left ? Real(0) : left - step;
}

/// Move @a x through @a velocity(x) for @a h. A sub-step's length is judged from the velocity
/// at its start: a path that would move farther than @a maxMove is split into that many equal
/// sub-steps (a single midpoint step across many cells cuts across curved streamlines). Each
/// point is passed through @a clamp (say, to the domain) before the velocity is read there.
/// Arithmetic stays in the vector's own precision.
template<typename Vec, typename Real, typename Velocity, typename Clamp>
Vec rk2Path(Vec x, Real h, Real maxMove, Velocity&& velocity, Clamp&& clamp, int k = 0)
{
    for (Real left = h; k < kRk2MaxSubsteps && left != Real(0); ++k) {
        Real step;
        const Vec mid = beginStep(x, velocity(x), left, k, maxMove, step, clamp);
        finishStep(x, velocity(mid), left, step, clamp);
    }
    return x;
}

/// Sample @a u at @a N points: through its many-point call `u(x, v)` if it has one
/// (LeafCachedMacSampler), else one point after the other.
template<int N, typename Sampler, typename Vec>
void sampleMany(Sampler& u, const Vec (&x)[N], Vec (&v)[N])
{
    if constexpr (std::is_invocable_v<Sampler&, const Vec (&)[N], Vec (&)[N]>) {
        u(x, v);
    } else {
        for (int i = 0; i < N; ++i) v[i] = u(x[i]);
    }
}

/// rk2Path for @a N points at once, each moved exactly as rk2Path moves it alone:
/// @a velocities(x, v) samples all of them, so their sub-steps overlap while all last;
/// @a velocity samples one, for those that go on alone.
template<int N, typename Vec, typename Real, typename Velocities, typename Velocity,
         typename Clamp>
void rk2Paths(Vec (&x)[N], Real h, Real maxMove, Velocities&& velocities, Velocity&& velocity,
              Clamp&& clamp)
{
    Real left[N], step[N];
    for (int i = 0; i < N; ++i) left[i] = h;
    const auto allGoOn = [&] {
        for (int i = 0; i < N; ++i)
            if (left[i] == Real(0)) return false;
        return true;
    };
    int k = 0;
    for (; k < kRk2MaxSubsteps && allGoOn(); ++k) {
        Vec v[N], mid[N];
        velocities(x, v);
        for (int i = 0; i < N; ++i) mid[i] = beginStep(x[i], v[i], left[i], k, maxMove, step[i], clamp);
        velocities(mid, v);
        for (int i = 0; i < N; ++i) finishStep(x[i], v[i], left[i], step[i], clamp);
    }
    for (int i = 0; i < N; ++i)
        if (left[i] != Real(0)) x[i] = rk2Path(x[i], left[i], maxMove, velocity, clamp, k);
}

/// rk2Path without a clamp.
template<typename Vec, typename Real, typename Velocity>
Vec rk2Path(Vec x, Real h, Real maxMove, Velocity&& velocity)
{
    return rk2Path(x, h, maxMove, velocity, [](const Vec& y) { return y; });
}

} // namespace spindrift
