// SPDX-License-Identifier: Apache-2.0
/// @file Hash.h
/// @brief Deterministic per-item random numbers for seeding and emission: the same inputs give
/// the same particles on any thread count (SplitMix64's finaliser).
#pragma once

#include <cstdint>

namespace spindrift::sph {

inline uint64_t mix(uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}
/// Uniform in [0, 1) from a hash.
inline double unit(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }

} // namespace spindrift::sph
