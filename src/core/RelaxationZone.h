// SPDX-License-Identifier: Apache-2.0
/// @file RelaxationZone.h
/// @brief Where liquid.boundary_layer's relaxation zones lie and how strongly they pull: the
/// one definition the boundary-layer stage and the far field's `window_mask` share.
#pragma once

#include <spindrift/Scene.h>

#include <algorithm>
#include <cmath>

namespace spindrift {

/// Jacobsen, Fuhrman and Fredsoe's weight (waves2Foam's form) at horizontal (x, z) of the window
/// [lo, hi]: w = (exp(chi^2) - 1) / (e - 1), chi the fraction of the way from a layer's inner
/// edge (0) to its side (1); 0 in the working zone and 1 at a layered side. The exponent is 2, not
/// waves2Foam's 3.5: a layer one wavelength wide reflected 3.8 % of a kh = 1 wave with 3.5 and
/// 0.5 % with 2 (1.3 % with 2.5, 0.5 % with 1.5, 1.1 % with 1); at kh = 0.6, 1.4 % against 0.9 %;
/// at kh = 2, 10 % against 0.8 % (the boundary-layer tank of tests/test_boundary_layer.cpp).
inline double relaxationWeight(const BoundaryLayerSpec& b, const Vec3& lo, const Vec3& hi,
                               double x, double z)
{
    if (!b.enabled()) return 0;
    double chi = 0;
    const double w = b.width;
    if (b.sides[0]) chi = std::max(chi, 1.0 - (x - lo[0]) / w);
    if (b.sides[1]) chi = std::max(chi, 1.0 - (hi[0] - x) / w);
    if (b.sides[2]) chi = std::max(chi, 1.0 - (z - lo[2]) / w);
    if (b.sides[3]) chi = std::max(chi, 1.0 - (hi[2] - z) / w);
    if (chi <= 0) return 0;
    chi = std::min(chi, 1.0);
    return (std::exp(chi * chi) - 1.0) / (M_E - 1.0);
}

} // namespace spindrift
