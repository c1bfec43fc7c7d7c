// SPDX-License-Identifier: Apache-2.0
/// @file Sph.h
/// @brief The diffuse SPH solver of Losasso et al. 2008 (sections III-IV; the authors' practice
/// in reference/method.md section 3), as functions over the SimState, one per stage:
/// move -> weights -> rasterise -> solve -> gather. Private to the library.
#pragma once

#include <spindrift/Simulation.h>

#include "sph/SphKernel.h"

#include <functional>
#include <memory>

namespace spindrift {
class MultigridStorage;
}

namespace spindrift::sph {

/// The target density factor Phi_T(x, t) (spray.target_density).
class TargetDensity {
public:
    /// Loads a mask grid if the spec names one; throws InputError naming the key and file.
    explicit TargetDensity(const TargetDensitySpec& spec);
    ~TargetDensity();
    /// Whether the factor varies in space (a grid): then factorAt needs a world position.
    bool spatial() const { return bool(mGrid); }
    double factorAt(double time) const;
    /// One per thread: samples the grid (or returns the time factor).
    std::function<double(const openvdb::Vec3d& world)> sampler(double time) const;

private:
    TargetDensitySpec mSpec;
    openvdb::FloatGrid::ConstPtr mGrid;
};

/// Everything the SPH stages read from the scene, resolved once.
struct Settings {
    double nTarget = 8;    ///< n_t: particles per cell at the target density
    double nBallistic = 0; ///< n_b
    double dtau = 0.25;
    double radius = 1.5;   ///< kernel radius (cells)
    bool densityTargeting = false, expansionOnly = false, variableDensity = false;
    double flipRatio = 1.0;
    double expansion = 0.0; ///< kappa (1/s), spray.divergence_expansion
    double picSpread = 0.0; ///< spray.pic_variance_speed (m/s); 0 = global blend only
    openvdb::Vec3f gravity{0.0f};
    bool wall[6] = {false, false, false, false, false, false}; ///< domain sides that are walls
    openvdb::Coord cells{0};                                   ///< domain cells per axis
    std::shared_ptr<const TargetDensity> target;
    static Settings fromScene(const Scene& scene);
};

/// What the stages of one substep pass to each other (particle-aligned scratch).
struct Workspace {
    SphParticleView view;
    LeafPlan plan;
    std::vector<float> cellNorm, faceNorm; ///< C_p and F_p
    std::vector<openvdb::Vec3f> startVelocity; ///< v^n, for the trapezoidal position update
};

/// Move SPH particles by dt v^n, apply body forces (v += dt g), keep them off walls and out of
/// colliders, delete those that leave through open sides, emit from sources; sort by leaf.
void move(SimState& s, const Scene& scene, const Settings& st, Workspace& ws, double dt);
/// Seed the scene's `spray.initial` particles.
void seedInitial(SimState& s, const Scene& scene);

/// Per-particle normalisation and the grids W (cells), Phi (faces) and, in the same pass, the
/// faces' momentum sums sum F k v (s.sph.rasterised, divided by Phi in `rasterise`).
void computeWeights(SimState& s, const Settings& st, Workspace& ws);
/// Particle velocities onto faces: u bar = sum F k v / Phi (s.sph.rasterised, in place).
void rasterise(SimState& s, const Settings& st, Workspace& ws);
/// Unknown cells, divergence targets, the Poisson solve; writes s.sph.velocity.
/// @a storage: the multigrid's arrays kept between the caller's solves.
void solve(SimState& s, const Scene& scene, const Settings& st, double dt,
           SubstepDiagnostics& diag, MultigridStorage* storage = nullptr);
/// FLIP update with slip, the PIC blend, then the trapezoidal position correction.
void gather(SimState& s, const Scene& scene, const Settings& st, Workspace& ws, double dt);

/// Two-way: liquid cells the kernels reach count as full, W = n_t (method.md 3.4).
void fillLiquid(SimState& s, const Scene& scene);
/// Two-way: one Poisson solve over liquid and SPH cells (Coupled.cpp); updates the grid's liquid
/// faces (s.velocity, s.pressure) and the SPH faces (s.sph.velocity).
void solveCoupled(SimState& s, const Scene& scene, const Settings& st, double dt,
                  SubstepDiagnostics& diag, MultigridStorage* storage = nullptr);

/// What converting dense spray to level set did.
struct Conversion {
    size_t cells = 0;     ///< cells whose phi the spray set
    size_t particles = 0; ///< SPH particles that became liquid (now negative markers)
};
/// Two-way: where the spray is dense (W >= 0.9 n_t in a cell and its 26 neighbours, liquid counting
/// as full) it becomes level-set liquid (method.md 4.8). Returns what changed.
Conversion convertDense(SimState& s, const Scene& scene, const Settings& st);

/// The SPH particles are `s.spray` in every SPH mode (sph_only, two_way, one-way's own pass), so
/// the SPH stages' cost follows the spray, never the markers. In sph_only and two_way, particles
/// change sets (a removed marker becomes spray, spray that rejoins becomes a marker), so their
/// ids come from one counter over both sets.
int64_t takeId(SimState& s);
/// The id takeId would give next, without taking it (a seed that follows the ids).
int64_t peekId(const SimState& s);
/// Add an SPH particle to s.spray with an id from takeId.
void addSpray(SimState& s, const openvdb::Vec3f& x, const openvdb::Vec3f& v, float radius);
/// Whether the scene's removed negative markers become SPH particles in s.spray (sph_only and
/// two_way); off and one-way keep them ballistic among the markers.
inline bool removedBecomeSph(const SpraySpec& spray)
{
    return spray.twoWay() || spray.coupling == SpraySpec::Coupling::SphOnly;
}

/// Keep particle @a i of s.spray at least its collision distance off walls and out of the collider;
/// removes the inward velocity. Returns false if the particle left through an open side.
bool applyBoundaries(SimState& s, const Scene& scene, size_t i);

/// Liquid volume one SPH particle stands for (m^3): dx^3 / n_t.
double particleVolume(const SimState& s, const Scene& scene);

} // namespace spindrift::sph
