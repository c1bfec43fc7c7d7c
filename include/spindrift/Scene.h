// SPDX-License-Identifier: Apache-2.0
/// @file Scene.h
/// @brief The resolved description of a simulation, parsed from a JSON scene file.
///
/// Every key has a documented default (README "Scene format"). The parser resolves relative paths
/// against the scene file's folder and rejects bad input with a SceneError whose message names the
/// JSON path, e.g. `domain.voxel_size: must be > 0, got -0.01`.
/// This header is deliberately free of OpenVDB so it is cheap to include.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <limits>
#include <string>
#include <vector>

namespace spindrift {

using Vec3 = std::array<double, 3>;

/// Bad user input (scene, asset, flag). The CLI maps it to exit code 2.
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};
/// A scene-file error; what() is one line starting with the JSON path.
struct SceneError : InputError {
    using InputError::InputError;
};

enum class BoundaryType { Wall, Open };
/// Domain sides in the order x-, x+, y-, y+, z-, z+.
enum Side { XMin = 0, XMax, YMin, YMax, ZMin, ZMax };

/// Rigid keyframed motion of a collider: x(t) = R(t) (x0 - pivot) + pivot + T(t), with T and
/// R linear (slerp) between keys and held beyond the ends. Keys: "motion.translate" [[t, x, y,
/// z], ...], "motion.rotate" [[t, ax, ay, az, degrees], ...], "motion.pivot" [x, y, z].
struct RigidMotion {
    std::vector<std::array<double, 4>> translate;
    std::vector<std::array<double, 5>> rotate;
    Vec3 pivot{0, 0, 0};
    bool empty() const { return translate.empty() && rotate.empty(); }
};

/// A random sea from a wave spectrum, synthesised on a tileable patch (core/Spectrum.h).
struct SpectrumSpec {
    /// jonswap: Hasselmann et al. 1973; pierson_moskowitz: the fully developed sea (1964);
    /// phillips: Tessendorf's wavenumber spectrum (2001), cos^2 about the wind.
    enum class Model { Jonswap, PiersonMoskowitz, Phillips };
    Model model = Model::Jonswap;
    double windSpeed = 10;          ///< U10 (m/s)
    Vec3 windDirection{1, 0, 0};    ///< horizontal; normalised by the parser
    double fetch = 0;               ///< jonswap: m (sets the peak and alpha); 0: peak_period
    double peakPeriod = 0;          ///< s; 0: from fetch (jonswap) or the wind (the others)
    double gamma = 3.3;             ///< jonswap peak enhancement
    double spreading = 10;          ///< s of the cos^2s(theta / 2) directional spreading
    double significantHeight = 0;   ///< Hs (m): scales the spectrum to it; 0: the model's own
    double patchSize = 0;           ///< m: the tileable patch; 0: 10 peak wavelengths
    int resolution = 128;           ///< components per side of the patch
    std::uint64_t seed = 1;
    double chop = 0;                ///< Tessendorf's horizontal displacement, 0..1
    double minWavelength = 0;       ///< m: shorter components are left out
    double maxWavelength = 0;       ///< m: longer components are left out; 0: none
};

/// One wave of an ocean shape. Heights and lengths in metres; `direction` is horizontal (x, z).
struct WaveSpec {
    /// solitary: eta = H sech^2(K (s - x0)), K = sqrt(3H / (4 h^3)), c = sqrt(g (h + H)), with
    /// the long-wave velocity u = c eta / (h + eta) (depth-uniform), w from continuity.
    /// linear: Airy, eta = H/2 cos(theta); stokes: second order (Dean & Dalrymple 1991).
    /// spectrum: a random sea (`spectrum`), superposed with the others.
    enum class Type { Solitary, Linear, Stokes, Spectrum };
    Type type = Type::Solitary;
    double height = 0;       ///< H: solitary crest above the still level; linear/stokes crest to trough
    double x0 = 0;           ///< solitary: crest position along `direction` at t = 0
    double wavelength = 0;   ///< linear, stokes
    double phase = 0;        ///< linear, stokes: theta = k s - omega t + phase (radians)
    Vec3 direction{1, 0, 0}; ///< normalised by the parser; y must be 0
    SpectrumSpec spectrum;   ///< spectrum
};

/// A still sea filling the domain's horizontal extent from the floor (domain.min y) up to `level`
/// (world y) plus the waves, with the waves' velocity under the surface.
struct OceanSpec {
    double level = 0;
    std::vector<WaveSpec> waves;
    double floor = 0;    ///< resolved by the parser: domain.min y, the flat bottom
    double gravity = 9.81; ///< resolved by the parser: |g| (gravity must point along -y)
};

struct ShapeSpec {
    enum class Type { Box, Sphere, Vdb, Mesh, Ocean };
    Type type = Type::Box;
    Vec3 min{0, 0, 0}, max{0, 0, 0}; ///< box corners (m)
    Vec3 center{0, 0, 0};            ///< sphere centre (m)
    double radius = 0;                ///< sphere radius (m)
    std::string file;                 ///< vdb, mesh: absolute path after resolution; a vdb
                                      ///< sequence holds $F, $F<n> or a run of '#'
    std::string grid = "surface";     ///< vdb: grid name in the file
    Vec3 velocity{0, 0, 0};          ///< initial liquid velocity / collider velocity (m/s)
    bool velocityGiven = false;       ///< the scene set "velocity"
    /// Mesh that is not closed: "shell" (a collider of `thickness` around the surface, from the
    /// unsigned distance) or "refuse" (an error).
    enum class OpenMesh { Shell, Refuse };
    OpenMesh openMesh = OpenMesh::Shell;
    double thickness = 0;             ///< open-mesh shell thickness (m); 0: two voxels
    OceanSpec ocean;                  ///< ocean: level and waves (liquid.initial only)
    RigidMotion motion;               ///< colliders: keyframed rigid motion
    int startFrame = 1;               ///< vdb sequence: the file number at t = 0
    std::string name;                 ///< colliders: optional, unique (domain.follow names one)
    std::string jsonPath;             ///< e.g. "liquid.initial[2]", for error messages
    bool isSequence() const;          ///< a vdb file pattern with a frame number
    /// The file of a sequence for file number @a number (the file itself if not a sequence).
    std::string sequenceFile(int number) const;
    bool moves() const { return !motion.empty() || isSequence() || velocityGiven; }
};

/// domain.follow: the simulated window moves in whole cells (x and z; y is ignored) with a
/// target, either keyframed translation `translate` [[t, x, y, z], ...] (linear between keys,
/// held beyond the ends) or the collider named `collider` (its pivot's path). The window is
/// offset by the target's displacement since t = 0.
struct FollowSpec {
    std::vector<std::array<double, 4>> translate;
    std::string collider;
    bool enabled() const { return !translate.empty() || !collider.empty(); }
};

struct DomainSpec {
    Vec3 min{0, 0, 0}, max{1, 1, 1};
    double voxelSize = 0.02;
    std::array<BoundaryType, 6> boundary{BoundaryType::Wall, BoundaryType::Wall,
                                         BoundaryType::Wall, BoundaryType::Open,
                                         BoundaryType::Wall, BoundaryType::Wall};
    /// An open side behind a boundary layer opens onto the analytic sea: the scene's "open"
    /// reads Wall in `boundary` (the level set and colliders continue through it, spray and
    /// mist meet it) and seaSide marks it, so its faces carry the sea's normal velocity instead
    /// of zero and the waves and the water cross it (SimState::seaVelocity).
    std::array<bool, 6> seaSide{};
    FollowSpec follow;
};

struct TimeSpec {
    double fps = 24;
    int frames = 48;
    /// CFL 3: at 30 fps frames the dam break's front is as close as at CFL 2 in 0.65-0.76x the
    /// time, its volume within 0.5 % uncontrolled; CFL 4 lost 2 % (`spindrift sweep`, README).
    double cfl = 3.0;
    int maxSubsteps = 20;
    /// Hard ceiling on any substep's CFL: substeps are raised past max_substeps to keep it, and
    /// a larger `cfl` is lowered to it (both with a warning). Above it the interface loses
    /// volume (stress suite).
    double maxCfl = 5;
    /// A liquid surface facing a wall or collider across air closes at most this fraction of the
    /// gap in a step: the pressure sees the contact before the liquid is pressed into the solid
    /// (a level set cannot be compressed back; core/Approach.h). 1 (the whole gap, not past it)
    /// kept 84 % of a sheet a frame after it struck a floor, 0.5 the same at 1.3x the substeps
    /// of a 64^3 dam break (1 costs 1.1x). 0: no limit.
    double approachCfl = 1.0;
    double effectiveCfl() const { return cfl < maxCfl ? cfl : maxCfl; }
};

struct PhysicsSpec {
    Vec3 gravity{0, -9.81, 0};
    double density = 1000;  ///< liquid density (kg/m^3), scales the reported pressure
    double vorticity = 0;   ///< vorticity confinement strength (0 = off, no cost)
    /// Tangential velocity taken off faces next to walls and colliders each substep:
    /// 0 free slip (no cost), 1 no slip, between partial slip.
    double wallFriction = 0;
};

/// Grid-solver settings (issue 3). Keys live under "solver".
struct SolverSpec {
    enum class Advection { SemiLagrangian, MacCormack };
    Advection velocityAdvection = Advection::MacCormack;
    int maccormackBand = 3;          ///< cells near interface/colliders that fall back to SL
    double pressureTolerance = 1e-6; ///< relative residual (inf-norm) of the pressure solve
    int pressureMaxIterations = 2000;
    /// mg: a multigrid V-cycle (MGPCG, core/Multigrid.h); ic: IC(0); jacobi: the diagonal.
    enum class Preconditioner { IncompleteCholesky, Jacobi, Multigrid };
    /// Multigrid by measurement (`spindrift bench`): 13 iterations at 64^3 where Jacobi takes
    /// 256, half the time; IC(0)'s triangular solves are serial.
    Preconditioner preconditioner = Preconditioner::Multigrid;
    int extrapolationCells = 0;      ///< 0 = automatic: ceil(cfl) + 2
    /// Cells one RK2 sub-step of a back-trace or a marker's move may cross (a step that moves
    /// farther is split evenly).
    double traceStepCells = 2.0;
    /// After the extrapolation, solve once more over the air cells of the velocity band so they
    /// are divergence free (core/AirProjection.h): the level set then moves with fluxes that
    /// balance in the cells its surface crosses. Off by default (see the README's limits).
    bool airProjection = false;
};

/// Particle level set (issue 4). Keys live under "particle_level_set".
struct PlsSpec {
    bool enabled = true;          ///< false: plain level set, no particle work at all
    int particlesPerCell = 32;    ///< markers per band cell (16 suits one-cell-thick slabs)
    int reseedFrames = 20;        ///< reseed every N frames (0 = never)
    bool removedParticles = true; ///< escaped markers become spray and bubbles
};

/// Volume control (Kim et al. 2007, "Simulation of bubbles in foam with the volume control
/// method"): the projection asks every liquid cell for the divergence
/// c = -(x / tau + integral(x) / (16 tau^2)) / (1 + x), where x is the relative error of the
/// level set's volume against its target (the initial volume minus what left through open
/// sides). It returns the volume the interface tracking loses below the grid's resolution
/// (splashing sheets and drops); the motion itself is left alone. Keys: "liquid.volume_control".
struct VolumeControlSpec {
    bool enabled = true;
    double timeConstant = 0.05; ///< tau (s): how fast a volume error is returned
    /// The run stops (exit 1) after a frame whose liquid (+ two-way spray) is off the target by
    /// more than this fraction: volume control can no longer hold it, the run is no result (a
    /// coarse preview may lose a third of a splash and still be useful). 0: never stop.
    double maxError = 0.5;
    /// The first frame whose liquid (+ two-way spray) is off the target by more than this
    /// fraction gets a warning (progress output and report.json), with or without volume
    /// control: liquid lost without a word is lost in the shot. 0: never warn.
    double warnError = 0.03;
};

/// A liquid source: while start <= t < end its shape is filled with liquid moving at its velocity.
struct LiquidSourceSpec {
    ShapeSpec shape;
    double start = 0, end = std::numeric_limits<double>::infinity();
};

/// Relaxation zones along domain sides (Jacobsen, Fuhrman, Fredsoe 2012, as in waves2Foam):
/// within `width` of each side in `sides` the level set and the velocity are blended toward the
/// analytic sea of the ocean in liquid.initial (its waves at the step's end; a sea without waves
/// absorbs), so waves enter and leave the domain without reflecting.
struct BoundaryLayerSpec {
    double width = 0;                    ///< m; 0: no boundary layer
    std::array<bool, 4> sides{};         ///< x-, x+, z-, z+
    double timeConstant = 0.01;          ///< s: the blend's e-folding time at the domain side
    bool enabled() const { return width > 0 && (sides[0] || sides[1] || sides[2] || sides[3]); }
};

struct LiquidSpec {
    std::vector<ShapeSpec> initial;
    std::vector<LiquidSourceSpec> sources;
    std::vector<LiquidSourceSpec> sinks; ///< liquid inside them is removed while active
    VolumeControlSpec volumeControl;
    /// Deep water (m): only the band this deep under an ocean's still level is simulated; the
    /// water below is a still reservoir (zero velocity, hydrostatic pressure) that the band sees
    /// as its floor. Needs an ocean in `initial`. 0: the whole depth.
    double activeDepth = 0;
    BoundaryLayerSpec boundaryLayer;
};

/// Particles for the diffuse SPH solver (Losasso et al. 2008, sections III-IV): a box or
/// sphere filled at `particles_per_cell`, a level set from a VDB file, or explicit points.
struct SphShapeSpec {
    enum class Type { Box, Sphere, Vdb, Points };
    Type type = Type::Box;
    ShapeSpec shape;                     ///< geometry (box, sphere, vdb)
    std::vector<Vec3> positions;         ///< points: world positions (m)
    int particlesPerCell = 8;
    Vec3 velocity{0, 0, 0};
    double rate = 0;                     ///< sources: particles per second
    double start = 0, end = 1e30;        ///< sources: active time window (s)
    std::string jsonPath;
};

/// The target density factor Phi_T(x, t): a constant, keyframes over time (linear between, held
/// beyond the ends), or a per-cell factor from a VDB float grid (its background outside).
struct TargetDensitySpec {
    enum class Type { Constant, Keyframes, Grid };
    Type type = Type::Constant;
    double value = 1.0;
    std::vector<std::array<double, 2>> keys; ///< [t, factor], times increasing
    std::string file, grid;                  ///< Grid: absolute path and grid name
    std::string jsonPath = "spray.target_density";
    bool isDefault() const { return type == Type::Constant && value == 1.0; }
};

/// A switch that may be on for part of the run only: active while start <= t < end.
struct TimeWindow {
    bool on = false;
    double start = 0, end = std::numeric_limits<double>::infinity();
    bool active(double t) const { return on && t >= start && t < end; }
};

/// Spray seeded where the liquid surface is fast and thin (spray.surface_emission): a liquid
/// cell at the surface (-dx < phi <= 0) emits when the liquid moves at least `speed` there and
/// under 30 % of the box of half-width `thickness` cells around it is liquid (a sheet, jet or
/// drop, not a flat surface or the bulk).
struct SurfaceEmissionSpec {
    bool enabled = false;
    double speed = 2.0;     ///< m/s
    int thickness = 2;      ///< cells
    double rate = 400.0;    ///< particles per emitting cell per second
    bool given = false;     ///< the scene set the key (the post-process turns it on otherwise)
};

struct SpraySpec {
    /// off: removed negative markers fly ballistically. sph_only: SPH particles alone, no level
    /// set needed. one_way: the SPH spray sees the liquid but never changes it (the liquid is
    /// bitwise that of "off"); two_way: one Poisson solve over liquid and spray.
    enum class Coupling { Off, SphOnly, OneWay, TwoWay };
    Coupling coupling = Coupling::Off;
    double targetParticlesPerCell = 8;  ///< n_t: particles per cell at the target density
    double dtau = 0.25;                 ///< density targeting time (s)
    double ballisticFraction = 0.15;    ///< n_b / n_t: at or below, cells leave the solve
    TargetDensitySpec targetDensity;
    /// Divergence D = ln(W / (n_t Phi_T)) / dtau (paper's eq. 5 target) instead of
    /// incompressibility with partial enforcement; on by default when target_density is given.
    bool densityTargeting = false;
    bool expansionOnly = false;         ///< clamp D >= 0: over-dense regions expand only
    bool variableDensity = false;       ///< beta = n_t / W per cell
    double flipRatio = 1.0;             ///< 1 = FLIP, 0 = PIC
    /// The paper's per-particle PIC blend (section IV): where the particles' local velocity
    /// spread reaches this speed (m/s) a particle takes the grid velocity (PIC); 0 = off.
    double picVarianceSpeed = 0.0;
    /// kappa (1/s): in the incompressible mode over-dense cells expand at
    /// D = kappa max(0, (W - n_b)/(n_t - n_b) - 1); 0 = purely incompressible (method.md 3.7 a)
    double divergenceExpansion = 0.0;
    double kernelRadius = 1.5;          ///< SPH kernel radius (cells)
    /// SPH particles (sph_only, two_way, and one-way's own spray pass) move at most this many
    /// cells a step, gravity's gain included, whatever time.cfl lets the liquid do: the density
    /// estimate and its solve see neighbours a kernel radius apart, and at 2 an SPH column at
    /// rest settled 8 % and a two-way blob handed over 90 % of its momentum (1: 2 %, 98 %).
    /// In two_way the liquid steps at the smaller of the two as well (one system, one solve).
    double cfl = 1.0;
    std::vector<SphShapeSpec> initial;
    std::vector<SphShapeSpec> sources;
    SurfaceEmissionSpec surfaceEmission;
    /// Two-way: SPH particles that re-enter the liquid rejoin it as markers (default on).
    TimeWindow reincorporation{true};
    /// Two-way: dense spray becomes level-set liquid (default on in two_way).
    TimeWindow conversion;
    /// Bubbles that surface become foam points living this long (s); 0: no foam.
    double foamLifetime = 2.0;
    bool enabled() const { return coupling != Coupling::Off; }
    bool twoWay() const { return coupling == Coupling::TwoWay; }
    bool oneWay() const { return coupling == Coupling::OneWay; }
};

/// Mist (Losasso et al. 2008, Fig. 6): a secondary, one-way coupled air simulation on a coarser
/// sparse grid, driven by drag from the SPH spray and by the liquid surface's motion, with its own
/// pressure projection, carrying fine mist particles shed by fast spray. Keys under "mist"; off,
/// and no cost, unless the scene has a "mist" object.
struct MistSpec {
    bool enabled = false;
    int coarsening = 2;          ///< air cell = coarsening x liquid cell
    double sourceSpeed = 3.0;    ///< spray faster than this (m/s) sheds mist
    double rate = 20.0;          ///< mist particles per fast spray particle per second
    double sprayDrag = 10.0;     ///< 1/s: air relaxes toward the spray's velocity where spray is
    double surfaceDrag = 5.0;    ///< 1/s: air just above the surface relaxes toward the liquid
    double particleDrag = 40.0;  ///< 1/s: a mist particle relaxes toward the air's velocity
    double lifetime = 2.0;       ///< s; older mist particles are dropped
    double radius = 0.0;         ///< pscale (m); 0: a quarter of a liquid cell
    int64_t maxParticles = 2000000;
};

/// output.far_field: the ocean's analytic sea beyond the simulated window, for the renderer.
struct FarFieldSpec {
    double extent = 0;    ///< m around the window (x and z); 0: none
    double voxelSize = 0; ///< m; 0: the domain's
    bool enabled() const { return extent > 0; }
};

struct OutputSpec {
    std::string dir;                                   ///< resolved; default "out/<name>"
    std::vector<std::string> channels{"surface", "vel"};
    enum class Compression { Blosc, Zip, None };
    Compression compression = Compression::Blosc;
    bool half = false;    ///< float grids other than `surface` saved as 16-bit halves
    enum class Mesh { None, Ply, Obj };
    Mesh mesh = Mesh::None; ///< a per-frame mesh of the surface beside each VDB
    bool preview = false; ///< a PNG preview per frame (DIR/preview/)
    /// output.preview_camera {"eye", "target", "fov"}; not given: the domain's camera.
    bool previewCameraGiven = false;
    Vec3 previewEye{0, 0, 0}, previewTarget{0, 0, 0};
    double previewFov = 40; ///< horizontal, degrees
    /// report.json's frames list each stage's change of the liquid and spray volume (a volume
    /// measure after every stage: for finding where a scene loses, not for production runs).
    bool stageVolumes = false;
    /// Level set `ocean` (the sea outside the window's working zone) and fog `window_mask` in
    /// every frame's file; `<name>_ocean.FFFF.ply|obj` beside the surface mesh when `mesh` asks.
    FarFieldSpec farField;
};

struct Scene {
    std::string name = "scene";
    std::string sourceFile; ///< absolute path of the scene file ("" if parsed from a string)
    std::string baseDir;    ///< folder relative paths resolve against
    DomainSpec domain;
    TimeSpec time;
    PhysicsSpec physics;
    SolverSpec solver;
    PlsSpec pls;
    LiquidSpec liquid;
    std::vector<ShapeSpec> colliders;
    SpraySpec spray;
    MistSpec mist;
    OutputSpec output;

    bool wantsChannel(const std::string& c) const;
};

/// Parse a scene file. Throws SceneError (bad content) or InputError (unreadable file).
Scene loadScene(const std::string& path);
/// Parse scene text; relative paths resolve against @a baseDir.
Scene parseScene(const std::string& jsonText, const std::string& baseDir);
/// The fully resolved scene (all defaults filled in) as pretty JSON.
std::string sceneToJson(const Scene& scene);

/// Names of the output channels the cache can carry.
const std::vector<std::string>& knownChannels();

const char* toString(BoundaryType);
const char* toString(ShapeSpec::Type);
const char* toString(WaveSpec::Type);
const char* toString(OutputSpec::Mesh);
const char* toString(SpraySpec::Coupling);

} // namespace spindrift
