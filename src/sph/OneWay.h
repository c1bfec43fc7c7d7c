// SPDX-License-Identifier: Apache-2.0
/// @file OneWay.h
/// @brief One-way spray (Losasso et al. 2008 section V; method.md 5.3 in the paper's order): the
/// liquid is solved first and never sees the spray; the spray's solve takes the liquid's
/// velocity as a Neumann condition on every face that touches the liquid.
///
/// It runs once per frame, after the liquid's substeps, against the liquid as it stands at the
/// frame's end: exactly what a cache holds (`surface`, closed at the walls, and `vel_mac`). So the
/// in-run coupling and `spindrift spray CACHE_DIR SCENE.json` over that cache are one code path
/// and give the same spray. Particles that enter the liquid are absorbed (their volume is the
/// liquid's already). Private to the library.
#pragma once

#include "sph/Sph.h"

#include <functional>

namespace spindrift::sph {

struct OneWayStats {
    int substeps = 0;
    size_t emitted = 0;  ///< from the fast, thin surface (spray.surface_emission)
    size_t absorbed = 0; ///< entered the liquid
    double maxSpeed = 0; ///< largest |v| component at the end (m/s)
};

class OneWaySpray {
public:
    explicit OneWaySpray(const Scene& scene);
    /// Advance @a view (spray, sph grids, source carry, time) to @a frameEnd.
    /// view.surface and view.velocity are the liquid at the frame's end and are only read.
    /// Throws SimulationError on a non-finite particle velocity.
    OneWayStats advance(SimState& view, double frameEnd, const std::function<bool()>& interrupted);

private:
    const Scene& mScene;
    Settings mSettings;
    Workspace mWs;
};

/// The view the one-way spray runs on: @a liquid's transform, domain and collider, @a surface and
/// @a velocity as the frame's liquid, with the spray's particles, grids and source carry moved
/// out of @a liquid (moveBack returns them).
SimState oneWayView(SimState& liquid, openvdb::FloatGrid::Ptr surface,
                    openvdb::Vec3fGrid::Ptr velocity);
void moveBack(SimState& view, SimState& liquid);

/// Spray emitted where the surface is fast and thin (SurfaceEmissionSpec), over a step of @a dt
/// ending nowhere in particular: deterministic in (cell, time). Returns the number added.
size_t emitFromSurface(SimState& view, const Scene& scene, const SurfaceEmissionSpec& spec,
                       double dt);

} // namespace spindrift::sph
