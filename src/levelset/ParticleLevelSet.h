// SPDX-License-Identifier: Apache-2.0
/// @file ParticleLevelSet.h
/// @brief The particle level set operations (Enright, Fedkiw, Ferziger, Mitchell 2002; PhysBAM
/// practice in reference method.md section 4): seeding with attraction, escaped-particle error
/// correction, radius adjustment, removal to spray/bubbles, reincorporation, deletion, reseeding.
///
/// Functions, not a class: the `correctLevelSet` stage and `spindrift verify` call the same ones.
/// Velocities come from a sampler factory so a MAC grid or an analytic field can drive them.
#pragma once

#include <spindrift/Particles.h>
#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include "core/LeafStencil.h"
#include "core/Rk2Path.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <utility>

namespace spindrift {

struct PlsSettings {
    int particlesPerCell = 32;
    double bandCells = 3;          ///< markers live in 0 <= s phi <= bandCells dx
    double radiusMin = 0.1;        ///< times dx
    double radiusMax = 0.5;        ///< times dx
    bool removal = true;           ///< escaped markers become spray / bubbles
    static PlsSettings fromScene(const Scene& scene);
};

/// Seed markers in every band cell of @a phi inside @a cells that has fewer than
/// particlesPerCell markers, attracted to a random distance in [rmin, band] from the interface
/// on their own side. Deterministic: each cell's random stream is a hash of (cell, @a seed).
void seedMarkers(const openvdb::FloatGrid& phi, const openvdb::CoordBBox& cells,
                 ParticleSet& particles, const PlsSettings& s, uint64_t seed,
                 const openvdb::FloatGrid* solid = nullptr);

/// phi at each marker as a correction pass read it, and where the pass then changed phi: a
/// later read of the same markers (settleMarkers) takes a marker's value from here unless its
/// sample's stencil holds a changed cell, and gets the same bits as a fresh sample.
struct MarkerPhi {
    std::vector<float> phi;       ///< per particle; markers only (other kinds are not sampled)
    openvdb::BoolTree::Ptr stale; ///< on at floor(x) for every x whose stencil holds a changed cell
};

/// One pass of escaped-marker error correction (union of spheres, min-magnitude merge).
/// Returns the number of escaped markers that corrected phi.
/// Cells inside @a solid are left alone (the liquid's phi there is not a surface).
/// With @a read, records phi at each marker before the correction and the stencils it changed.
size_t correctWithEscapedMarkers(openvdb::FloatGrid& phi, const ParticleSet& particles,
                                 const openvdb::FloatGrid* solid = nullptr,
                                 MarkerPhi* read = nullptr);

/// Reinitialise phi to |grad phi| = 1 on its band, trim it and flood the interior signs; given
/// the colliders' @a solid, over the liquid's field continued into it (reinitializeLevelSet).
void reinitialize(openvdb::FloatGrid& phi, const openvdb::CoordBBox* domain = nullptr,
                  const openvdb::FloatTree* solid = nullptr);

/// r = clamp(s phi(x), rmin, rmax) for every marker.
void adjustRadii(const openvdb::FloatGrid& phi, ParticleSet& particles, const PlsSettings& s);

/// What removal and reincorporation did, for the coupling (each list sorted by id).
struct RemovalLog {
    bool rejoinSpray = true; ///< in: removed negatives may rejoin (spray.reincorporation)
    struct Event {
        int64_t id;
        openvdb::Vec3f position, velocity; ///< velocity before the change
    };
    std::vector<Event> removedNegative; ///< markers that became spray
    std::vector<Event> rejoinedSpray;   ///< spray that became negative markers
    std::vector<Event> surfacedBubbles; ///< bubbles that reached the surface (became markers)
};

/// Markers escaped by more than 1.5 radii become spray (negative) or bubbles (positive), taking
/// velocity from @a sampleVelocity; removed particles within one radius of their own side rejoin
/// the markers. Returns (removed, reincorporated); @a log, if given, records each event.
std::pair<size_t, size_t> removeAndReincorporate(
    const openvdb::FloatGrid& phi, ParticleSet& particles, const PlsSettings& s,
    const std::function<openvdb::Vec3f(const openvdb::Vec3f&)>& sampleVelocity,
    RemovalLog* log = nullptr);

/// After the last correction, in one pass with one phi sample per particle and one compaction:
/// adjustRadii, deleteAtLocalMaxima, removeAndReincorporate, deleteFarAndSurplus (no surplus)
/// and deleteOutside, in that order. phi does not change between them, so the result is theirs
/// exactly. Returns (removed, reincorporated).
/// @a known: the last correction's reads of these particles (phi since unchanged but by it).
std::pair<size_t, size_t> settleMarkers(
    const openvdb::FloatGrid& phi, ParticleSet& particles, const PlsSettings& s,
    const std::function<openvdb::Vec3f(const openvdb::Vec3f&)>& sampleVelocity,
    RemovalLog* log, const openvdb::BBoxd& domain, const openvdb::FloatGrid* solid,
    const MarkerPhi* known = nullptr);

/// Delete markers farther than the band (+1 cell) from the interface, and surplus markers of
/// over-full cells (the deepest first); delete every particle outside @a domain or inside @a
/// solid. Refill is seedMarkers.
void deleteFarAndSurplus(const openvdb::FloatGrid& phi, ParticleSet& particles,
                         const PlsSettings& s, bool surplus);
/// Delete positive markers whose sphere covers the centre of a liquid cell where phi is a local
/// maximum (PhysBAM's rule): such a marker is carving an air pocket smaller than a cell into the
/// liquid, which the projection cannot see, so the pocket's volume would simply be lost.
/// Returns the number deleted.
size_t deleteAtLocalMaxima(const openvdb::FloatGrid& phi, ParticleSet& particles);
void deleteOutside(ParticleSet& particles, const openvdb::BBoxd& domain,
                   const openvdb::FloatGrid* solid);

/// RK2 through the velocity field of markers (and bubbles, with @a bubbleRise added when deep);
/// spray moves ballistically on the exact parabola, x += dt v + dt^2 g / 2, then v += dt g,
/// unless @a moveSpray is false (the SPH stages move it). Markers move in RK2 sub-steps of at
/// most @a maxMove (m; `solver.trace_step_cells` cells in the simulation). @a makeSampler()
/// returns a callable `Vec3f(const Vec3f& world)` for one thread.
template<typename SamplerFactory>
void advectParticles(ParticleSet& p, double dt, const openvdb::Vec3f& gravity,
                     const openvdb::FloatGrid* phi, const SamplerFactory& makeSampler,
                     bool moveSpray = true, float maxMove = std::numeric_limits<float>::max())
{
    const float h = float(dt);
    constexpr size_t kTogether = 4; // markers moved at once
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        auto u = makeSampler();
        std::optional<openvdb::FloatGrid::ConstAccessor> phiAcc;
        if (phi) phiAcc.emplace(phi->getConstAccessor());
        // The next kTogether particles, if all are markers.
        const auto markersFrom = [&](size_t i) {
            if (i + kTogether > r.end()) return false;
            for (size_t j = i; j != i + kTogether; ++j)
                if (!isMarker(p.kind[j])) return false;
            return true;
        };
        for (size_t i = r.begin(); i != r.end(); ++i) {
            openvdb::Vec3f& x = p.position[i];
            if (markersFrom(i)) {
                // Several markers at once (each moved as alone): their samples overlap.
                openvdb::Vec3f many[kTogether];
                std::copy_n(&p.position[i], kTogether, many);
                rk2Paths<int(kTogether)>(
                    many, h, maxMove, [&u](const auto& y, auto& v) { sampleMany(u, y, v); }, u,
                    [](const openvdb::Vec3f& y) { return y; });
                std::copy_n(many, kTogether, &p.position[i]);
                i += kTogether - 1;
                continue;
            }
            switch (p.kind[i]) {
            case ParticleKind::Negative:
            case ParticleKind::Positive: {
                x = rk2Path(x, h, maxMove, u); // sub-steps as the level set's back-trace
                break;
            }
            case ParticleKind::Spray:
                if (!moveSpray) break;
                x += h * p.velocity[i] + (0.5f * h * h) * gravity;
                p.velocity[i] += h * gravity;
                break;
            case ParticleKind::Foam: // foam lives in its own set
            case ParticleKind::Mist: break; // mist too (SimState::mist)
            case ParticleKind::Bubble: {
                // Passive bubbles: grid velocity, plus a rise of 0.3 m/s against gravity once
                // deeper than 1.5 radii (PhysBAM's velocity offset, not an acceleration).
                openvdb::Vec3f v = u(x);
                if (phiAcc) {
                    const openvdb::Vec3d ijk = phi->transform().worldToIndex(x);
                    const float d = sampleBox(*phiAcc, ijk);
                    const float g = gravity.length();
                    if (-d > 1.5f * p.radius[i] && g > 0) v -= 0.3f * gravity / g;
                }
                p.velocity[i] = v;
                x += h * v;
                break;
            }
            }
        }
    });
}

} // namespace spindrift
