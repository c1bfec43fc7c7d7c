// SPDX-License-Identifier: Apache-2.0
/// @file AirSim.h
/// @brief Mist (Losasso et al. 2008, Fig. 6): a secondary air simulation, one-way coupled, on a
/// sparse MAC grid `mist.coarsening` times coarser than the liquid's, carrying fine mist
/// particles that fast spray sheds. Private to the library; the `mist` stage (stages/Mist.cpp)
/// runs these functions in order every substep:
///
///   shedMist -> fitAir -> dragAir -> advectAir -> projectAir -> moveMist
///
/// The air is driven by drag from the spray and from the liquid surface and has its own
/// pressure projection; nothing here writes the liquid, the spray or their grids. Air cell ijk
/// is centred at `domain.min + (ijk + 0.5) * dxAir`, and its velocity is staggered as
/// SimState::velocity (component d of voxel ijk on the cell's negative d face). Only the air
/// cells within a few cells of mist and fast spray are simulated; the air beyond them is still
/// and at p = 0.
#pragma once

#include <spindrift/SimState.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace spindrift::mist {

/// Everything the mist reads from the scene, resolved once.
struct Settings {
    int coarsening = 2;
    double sourceSpeed = 3, rate = 20;       ///< m/s; mist per fast spray particle per s
    double sprayDrag = 10, surfaceDrag = 5;  ///< 1/s, on the air
    double particleDrag = 40;                ///< 1/s, on the mist
    double lifetime = 2;                     ///< s
    float radius = 0;                        ///< mist pscale (m), resolved (never 0 unless asked)
    int64_t maxParticles = 2000000;
    double sprayPerCell = 8;                 ///< n_t: spray particles filling a liquid cell
    bool oneWay = false;                     ///< spray is one frame's pass behind (see lead)
    bool sphSpray = false;                   ///< spray lives in SimState::spray (SPH modes)
    double fps = 24;
    openvdb::Vec3f gravity{0.0f};
    bool wall[6] = {true, true, true, false, true, true}; ///< domain sides that are walls
    int reach = 3;                           ///< air cells simulated around each particle
    SolverSpec solver;                       ///< the air's Poisson solve
    static Settings fromScene(const Scene& scene);
};

/// The spray the air feels. One-way: SimState::spray stands at the last frame's end until the
/// frame's spray pass, so it is carried ballistically by `lead` seconds to the substep's end.
struct SprayView {
    const ParticleSet* set = nullptr;
    bool everyKind = false; ///< one-way: every particle of the set is spray
    float lead = 0;         ///< s
    openvdb::Vec3f gravity{0.0f};

    size_t size() const { return set ? set->size() : 0; }
    bool isSpray(size_t i) const { return everyKind || set->kind[i] == ParticleKind::Spray; }
    openvdb::Vec3f position(size_t i) const
    {
        return set->position[i] + lead * set->velocity[i] + (0.5f * lead * lead) * gravity;
    }
    openvdb::Vec3f velocity(size_t i) const { return set->velocity[i] + lead * gravity; }
};

/// The spray of @a s at the end of a substep of length @a dt (the stage runs last in it).
SprayView sprayView(const SimState& s, const Settings& st, double dt);

/// Spray particle indices binned by the air leaf (8^3 air cells) holding them, each bin sorted
/// by particle id, so a leaf's deposit sums in an order that does not depend on how the spray
/// is stored.
struct SprayBins {
    struct Bin {
        openvdb::Coord origin;
        size_t begin, end;
    };
    std::vector<size_t> index; ///< spray indices, bin after bin
    std::vector<Bin> bins;     ///< sorted by origin
    const Bin* find(const openvdb::Coord& origin) const;
};

/// What the steps of one substep pass to each other.
struct Workspace {
    openvdb::math::Transform::Ptr xform; ///< the air's transform
    openvdb::Coord cells{0};             ///< air cells per axis inside the domain
    openvdb::BoolTree::Ptr unknowns;     ///< this substep's air cells (the solve's unknowns)
    SprayBins spray;
    int iterations = 0;                  ///< last air solve
    double residual = 0;
    bool converged = true;
};

/// The air's cell-centred transform: the simulation's, @a coarsening times coarser, with the
/// same domain corner.
openvdb::math::Transform::Ptr airTransform(const SimState& s, int coarsening);
/// Air cells per axis whose centres lie inside the domain.
openvdb::Coord airCells(const SimState& s, int coarsening);

/// Each spray particle faster than `source_speed` sheds `rate` mist particles per second, at its
/// position (jittered within a liquid cell) and velocity. The fractional remainder carries over
/// in SimState::mistCarry; which particles take it is a deterministic shuffle by id and time.
/// Returns the particles added (capped at `max_particles`).
size_t shedMist(SimState& s, const Settings& st, const SprayView& spray, double dt);

/// The substep's air cells: within `reach` air cells of a mist or fast spray particle, plus the
/// cells just above the liquid surface two cells further out; never liquid, solid or outside the
/// domain. Rebuilds s.air on their faces, keeping the previous velocity on faces that stay air
/// (new faces start still), and bins the spray for dragAir.
void fitAir(SimState& s, const Settings& st, const SprayView& spray, Workspace& ws);

/// Exact exponential relaxation of the air faces (stable for any dt): toward the spray's
/// kernel-weighted mean velocity at `spray_drag` times the spray's volume fraction (at most 1),
/// and, within one air cell above the liquid, toward the liquid's velocity at `surface_drag`.
void dragAir(SimState& s, const Settings& st, const SprayView& spray, const Workspace& ws,
             double dt);

/// Semi-Lagrangian self-advection of the air faces.
void advectAir(SimState& s, const Workspace& ws, double dt);

/// The air's own pressure projection over ws.unknowns: faces toward the liquid are Neumann at
/// its velocity, toward walls and colliders at the solid's; faces toward the still air around
/// the region are p = 0. Throws SimulationError on NaN.
void projectAir(SimState& s, const Settings& st, Workspace& ws);

/// Mist relaxes toward the air, v += (u_air(x) - v)(1 - exp(-particle_drag dt)), then moves,
/// x += v dt; particles older than `lifetime`, in the liquid, in a collider or outside the
/// domain are removed. The set is re-sorted by leaf.
void moveMist(SimState& s, const Settings& st, double dt);

} // namespace spindrift::mist
