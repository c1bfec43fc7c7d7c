// SPDX-License-Identifier: Apache-2.0
/// @file Gather.cpp
/// @brief Back to the particles (method.md 3.10-3.11): the FLIP change delta = u_new - u bar,
/// averaged per axis with the unnormalised kernel, scaled by the slip
/// s = min(1, max(0, W(x_p) - n_b) / (n_t - n_b)) (dense particles follow the grid, sparse ones
/// slip past it), then the global PIC/FLIP blend, then the position correction that makes the
/// step trapezoidal: x^{n+1} = x^n + dt (v^n + v^{n+1}) / 2, exact for a ballistic parabola and
/// drift-free for a particle held at rest.
#include "sph/Sph.h"

#include "core/MacSampler.h"

#include <openvdb/tools/Interpolation.h>

#include <memory>

namespace spindrift::sph {

using namespace openvdb;

void gather(SimState& s, const Scene& scene, const Settings& st, Workspace& ws, double dt)
{
    ParticleSet& p = s.spray;
    const Kernel K(st.radius);
    const float h = float(dt);
    const float nb = float(st.nBallistic), span = float(st.nTarget - st.nBallistic);
    const float alpha = float(st.flipRatio);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 512), [&](const auto& r) {
        tree::ValueAccessor<const Vec3fTree> unew(s.sph.velocity->tree());
        tree::ValueAccessor<const Vec3fTree> ubar(s.sph.rasterised->tree());
        tree::ValueAccessor<const FloatTree> w(s.sph.weight->tree());
        MacSampler pic(*s.sph.velocity);
        std::unique_ptr<tree::ValueAccessor<const Vec3fTree>> spread;
        if (s.sph.spread) spread = std::make_unique<tree::ValueAccessor<const Vec3fTree>>(s.sph.spread->tree());
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (!ws.view.active[i]) continue;
            const Vec3f x = ws.view.xi[i];
            Vec3f dv(0.0f);
            double variance = 0; // sum over axes of the kernel mean of the face variances
            for (int a = 0; a < 3; ++a) {
                double num = 0, den = 0, var = 0;
                forFaces(K, x, a, [&](const Coord& c, float k) {
                    num += k * double(unew.getValue(c)[a] - ubar.getValue(c)[a]);
                    if (spread) var += k * double(spread->getValue(c)[a]);
                    den += k;
                });
                if (den > 0) {
                    dv[a] = float(num / den);
                    variance += var / den;
                }
            }
            const float Wp = tools::BoxSampler::sample(w, Vec3d(x));
            const float slip = std::min(1.0f, std::max(0.0f, Wp - nb) / span);
            Vec3f v = p.velocity[i] + slip * dv;
            // Global blend, and the paper's per-particle one: the local velocity spread over
            // pic_variance_speed^2 takes the particle toward PIC (fully at the given speed).
            float a = alpha;
            if (spread) a *= 1.0f - std::min(1.0f, float(variance / (st.picSpread * st.picSpread)));
            if (a < 1.0f) v = a * v + (1.0f - a) * pic(p.position[i]);
            p.position[i] += 0.5f * h * (v - ws.startVelocity[i]);
            p.velocity[i] = v;
        }
    });
    // The correction moves particles by half a step's velocity change: keep them off the walls.
    std::vector<uint8_t> keep(p.size(), 1);
    bool drop = false;
    tbb::parallel_for(size_t(0), p.size(), [&](size_t i) {
        if (ws.view.active[i] && !applyBoundaries(s, scene, i)) keep[i] = 0;
    });
    for (uint8_t k : keep) drop = drop || !k;
    if (drop) {
        p.compact(keep);
        p.sortByLeaf(*s.xform);
    }
}

} // namespace spindrift::sph
