// SPDX-License-Identifier: Apache-2.0
/// @file SimState.h
/// @brief The one owned simulation state: fields as VDB grids, plus time.
///
/// Index space: cell (i,j,k) is centred at world `domain.min + (ijk + 0.5) * dx`, so the cells of
/// the domain are [0, n) on each axis and everything outside is the boundary (wall or open).
/// The MAC velocity follows OpenVDB's staggered convention: component d stored in voxel ijk is the
/// velocity on the cell's *negative* d-face (at world `min + ijk*dx` along d).
#pragma once

#include <spindrift/Particles.h>
#include <spindrift/Scene.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace spindrift {

/// The diffuse SPH solver's grids (Losasso et al. 2008, section IV), rebuilt every substep over
/// the cells the particles' kernels reach; all null when the scene has no SPH.
struct SphFields {
    openvdb::FloatGrid::Ptr weight;     ///< W: kernel-weighted particles per cell (cell centres)
    openvdb::Vec3fGrid::Ptr faceWeight; ///< Phi per axis on MAC faces (staggered as velocity)
    openvdb::Vec3fGrid::Ptr rasterised; ///< particle velocities on faces (u bar), kept for FLIP
    openvdb::Vec3fGrid::Ptr spread;     ///< per face: variance of the particles' velocity (m^2/s^2);
                                        ///< only with spray.pic_variance_speed
    openvdb::Vec3fGrid::Ptr velocity;   ///< the faces after the SPH projection
    openvdb::FloatGrid::Ptr pressure;   ///< scaled pressure of the last SPH solve (unknown cells)
    int iterations = 0;                 ///< CG iterations of the last solve
    uint64_t unknowns = 0;              ///< cells in the last solve
};

struct SimState {
    openvdb::math::Transform::Ptr xform;  ///< cell-centred simulation transform
    openvdb::Coord cells;                 ///< number of cells in the domain per axis
    /// domain.follow: the cells the window has moved from the scene's domain (x and z). The
    /// transform moves with it: cell ijk is centred at domain.min + (ijk + shift + 0.5) dx.
    openvdb::Coord shift{0, 0, 0};
    openvdb::FloatGrid::Ptr surface;      ///< liquid level set (phi < 0 inside), GRID_LEVEL_SET
    openvdb::Vec3fGrid::Ptr velocity;     ///< MAC face velocity (m/s), GRID_STAGGERED
    openvdb::FloatGrid::Ptr pressure;     ///< pressure (Pa) on liquid cells from the last solve
    openvdb::FloatGrid::Ptr collider;     ///< collider level set (phi < 0 solid); null: none
    /// Moving colliders: the solid's velocity on the MAC faces of their band (staggered as
    /// `velocity`); null when every collider is static.
    openvdb::Vec3fGrid::Ptr colliderVelocity;
    /// domain.seaSide: the analytic sea's velocity on the liquid's faces of those sides (the
    /// side's axis only, staggered as `velocity`), set by boundaryLayer every substep; null
    /// when no side opens onto the sea.
    openvdb::Vec3fGrid::Ptr seaVelocity;
    ParticleSet particles;                ///< markers, bubbles, ballistic spray (empty: no PLS)
    /// The SPH particles in every SPH mode, apart from `particles` (one-way: its removed markers
    /// stay there, ballistic, so the liquid is exactly the uncoupled one); empty without SPH.
    ParticleSet spray;
    ParticleSet foam;                     ///< surfaced bubbles (kind Foam, with age)
    ParticleSet mist;                     ///< mist particles (kind Mist, with age); see `mist`
    /// Mist's air velocity: MAC faces on a grid `mist.coarsening` times coarser, staggered as
    /// `velocity`; null without mist.
    openvdb::Vec3fGrid::Ptr air;
    double mistCarry = 0;                 ///< mist particles owed to the next substep
    /// liquid.active_depth: cells of rows j < reservoirTop are the still reservoir under the
    /// simulated band (0: none); see stages/Reservoir.cpp.
    int reservoirTop = 0;
    std::vector<int64_t> sprayPending;    ///< one-way: ids removed as spray this frame
    SphFields sph;                        ///< diffuse SPH grids (null without SPH)
    std::vector<double> sourceCarry;      ///< SPH sources: fraction of a particle owed
    int lastReseedFrame = 0;              ///< frame of the last particle reseed
    /// liquid volume to hold (m^3): initial + sources - outflow - sinks, with two-way spray's
    /// exchanges with the liquid booked (levelset/VolumeControl.h)
    double volumeTarget = 0;
    double volumeErrorIntegral = 0;       ///< time integral of the relative volume error (s)
    /// Share of the initial shapes' exact volume their sampled level set held before the
    /// surface was shifted to hold it all (-1: no exact volume; 1: held as sampled).
    double initialVolumeHeld = -1;
    double time = 0;                      ///< simulated seconds
    int frame = 0;                        ///< number of completed frames

    double voxelSize() const { return xform->voxelSize()[0]; }
    /// The domain's cells, [0, cells) on each axis.
    openvdb::CoordBBox cellBox() const { return {openvdb::Coord(0), cells - openvdb::Coord(1)}; }
    /// Whether cell ijk lies inside the simulation domain.
    bool inDomain(const openvdb::Coord& ijk) const
    {
        return ijk.x() >= 0 && ijk.y() >= 0 && ijk.z() >= 0 && ijk.x() < cells.x() &&
               ijk.y() < cells.y() && ijk.z() < cells.z();
    }
};

/// Build the initial state of @a scene: transform, liquid level set, zero velocity, colliders.
/// Throws InputError for unusable assets.
SimState makeInitialState(const Scene& scene);

/// The exact volume (m^3) of the initial liquid shapes inside the domain when they have one:
/// boxes and spheres inside the domain, apart from each other, no colliders; -1 otherwise.
/// makeInitialState shifts the surface by up to half a cell to hold it.
double exactInitialVolume(const Scene& scene);


/// Liquid volume inside the domain (m^3): each band cell counts the fraction
/// clamp(1/2 - phi/dx, 0, 1) of its volume, each interior cell counts fully.
double liquidVolume(const SimState& state);

/// The simulation's cell-centred transform for @a domain.
openvdb::math::Transform::Ptr makeSimTransform(const DomainSpec& domain);

} // namespace spindrift
