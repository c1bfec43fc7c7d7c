// SPDX-License-Identifier: Apache-2.0
/// @file SweepCases.cpp
/// @brief The cases of `spindrift sweep`: each set-up at a resolution N, with one setting
/// applied at its JSON path, and its errors against a reference that owes nothing to the solver
/// (an exact answer, linear theory or an experiment). The set-ups follow the tests of the same
/// names (tests/test_physics.cpp, tests/test_sph.cpp) but are rebuilt here so the sweep never
/// depends on test code.
#include "commands/SweepCases.h"

#include "core/Measures.h"

#include <spindrift/Scene.h>
#include <spindrift/Simulation.h>
#include <spindrift/Verify.h>

#include "levelset/ParticleLevelSet.h"

#include <openvdb/tools/SignedFloodFill.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

namespace spindrift::sweepcases {

using Json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// hydrostatic: a 0.4 m tank; the depth is 12.548, 25.096 and 50.192 cells at the default rungs
// (and 100.384 at 128), on no cell centre or face, so no rung sits on a lucky alignment.
constexpr double kTank = 0.4, kDepth = 0.3137;
// standing_wave: mode 1 of a closed tank L = 1 m, h = 0.5 m, amplitude 1 cm (k a = 0.03).
constexpr double kWaveTank = 1.0, kWaveDepth = 0.5, kWaveAmplitude = 0.01;
// dam_break: Martin & Moyce's n^2 = 2 column, a wide and 2a tall, compared over T in [1.4, 3.5]
// (issue 14's interval; the test suite's is [1, 3]).
constexpr double kColumn = 0.1, kTMin = 1.4, kTMax = 3.5;
constexpr const char* kMartinMoyceFile = "martin_moyce_surge_n2_2_a2.25in_pysph.csv";
// sph_targeting: a block at n_t = 8 asked for twice its density, run 8 dtau, so the continuous
// targeting ODE (ln(W / n_t Phi) decays as exp(-t / dtau)) leaves e^-8 ln 2 = 2e-4 of it: what
// remains is the discretisation's.
constexpr double kSphTarget = 2.0, kSphDtau = 0.25, kSphSeconds = 2.0, kCoreRadius = 0.1;

Json box(const Vec3& min, const Vec3& max)
{
    return Json{{"type", "box"}, {"min", min}, {"max", max}};
}

/// The cell count @a metres / @a dx rounded, times dx: a domain side that is whole cells.
double wholeCells(double metres, double dx) { return double(std::lround(metres / dx)) * dx; }

Json hydrostaticScene(int n)
{
    const double dx = kTank / n, depth = std::max(4.0, double(std::lround(n / 4.0))) * dx;
    return Json{{"name", "sweep_hydrostatic"},
                {"domain",
                 {{"min", {0, 0, 0}}, {"max", {kTank, kTank, depth}}, {"voxel_size", dx}}},
                {"time", {{"fps", 24}, {"frames", 48}}},
                {"liquid", {{"initial", Json::array({box({-1, -1, -1}, {1, kDepth, 1})})}}}};
}

Json standingWaveScene(int n)
{
    const double dx = kWaveTank / n;
    return Json{{"name", "sweep_standing_wave"},
                {"domain",
                 {{"min", {0, 0, 0}},
                  {"max", {kWaveTank, wholeCells(0.8, dx), 4 * dx}},
                  {"voxel_size", dx},
                  {"boundary", {{"y+", "wall"}}}}},
                {"time", {{"fps", 100}, {"frames", 300}}},
                {"liquid", {{"initial", Json::array({box({-1, -1, -1}, {2, kWaveDepth, 2})})}}}};
}

Json damBreakScene(int n)
{
    const double dx = kColumn / n;
    // 61 frames at 240 fps reach T = t sqrt(2 g / a) = 3.56 > kTMax.
    return Json{{"name", "sweep_dam_break"},
                {"domain",
                 {{"min", {0, 0, 0}},
                  {"max", {wholeCells(0.6, dx), wholeCells(0.25, dx), 4 * dx}},
                  {"voxel_size", dx}}},
                {"time", {{"fps", 240}, {"frames", 61}}},
                {"liquid",
                 {{"initial", Json::array({box({-1, -1, -1}, {kColumn, 2 * kColumn, 1})})},
                  {"volume_control", {{"enabled", false}}}}}};
}

// splash_volume: a 0.3 x 0.4 x 0.3 m column breaking in a 1.2 x 0.6 x 0.3 m tank for 2 s (it
// strikes the far wall, runs up it and breaks back); sheet_volume: a sheet 6 cm thick falling
// 0.3 m onto a block in a 0.8 x 0.6 x 0.4 m tank, 1 s. Volume control off in both: what the
// level set (and two-way spray, when asked for) holds of what it started with.
constexpr double kSplashSeconds = 2.0, kSheetSeconds = 1.0;

/// A tank of whole cells of @a dx holding the box @a liquid, 24 fps for @a seconds, volume
/// control and spray off: the two volume cases' common set-up.
Json volumeLossScene(const std::string& name, const Vec3& tank, double dx, double seconds,
                     const Json& liquid)
{
    return Json{{"name", name},
                {"domain",
                 {{"min", {0, 0, 0}},
                  {"max",
                   {wholeCells(tank[0], dx), wholeCells(tank[1], dx), wholeCells(tank[2], dx)}},
                  {"voxel_size", dx}}},
                {"time", {{"fps", 24}, {"frames", int(std::lround(24 * seconds))}}},
                {"liquid",
                 {{"initial", Json::array({liquid})}, {"volume_control", {{"enabled", false}}}}},
                {"spray", {{"coupling", "off"}}}};
}

Json splashScene(int n)
{
    return volumeLossScene("sweep_splash_volume", {1.2, 0.6, 0.3}, 0.3 / n, kSplashSeconds,
                           box({0, 0, 0}, {0.3, 0.4, 0.3}));
}

Json sheetScene(int n)
{
    Json scene = volumeLossScene("sweep_sheet_volume", {0.8, 0.6, 0.4}, 0.8 / n, kSheetSeconds,
                                 box({0.2, 0.44, 0}, {0.6, 0.5, 0.4}));
    scene["colliders"] = Json::array({box({0.3, -1, -1}, {0.5, 0.16, 9})});
    return scene;
}

Json sphScene(int n)
{
    const double dx = 1.0 / n;
    const Json block = {{"type", "box"},
                        {"min", {0.25, 0.25, 0.25}},
                        {"max", {0.75, 0.75, 0.75}},
                        {"particles_per_cell", 8}};
    return Json{{"name", "sweep_sph_targeting"},
                {"domain",
                 {{"min", {0, 0, 0}},
                  {"max", {1, 1, 1}},
                  {"voxel_size", dx},
                  {"boundary", {{"y+", "wall"}}}}},
                {"time", {{"fps", 24}, {"frames", int(std::lround(kSphSeconds * 24))}}},
                {"physics", {{"gravity", {0, 0, 0}}}},
                {"particle_level_set", {{"enabled", false}}},
                {"spray",
                 {{"coupling", "sph_only"},
                  {"target_particles_per_cell", 8},
                  {"dtau", kSphDtau},
                  {"target_density", kSphTarget},
                  {"initial", Json::array({block})}}}};
}

/// Set @a value at the dotted JSON path @a key of @a root ("a.b[2].c"); missing objects on
/// the way are made, so an unknown key reaches parseScene, which names it.
void setPath(Json& root, const std::string& key, const Json& value)
{
    auto refuse = [&](const std::string& why) { throw InputError("--param " + key + ": " + why); };
    Json* node = &root;
    std::string path;
    size_t start = 0;
    for (;;) {
        const size_t dot = key.find('.', start);
        const std::string segment = key.substr(start, dot == std::string::npos ? dot : dot - start);
        const size_t bracket = segment.find('[');
        const std::string name = segment.substr(0, bracket);
        if (name.empty()) refuse("empty name in the key");
        if (node->is_null()) *node = Json::object();
        if (!node->is_object()) refuse((path.empty() ? "the scene" : path) + " is not an object");
        node = &(*node)[name];
        path += (path.empty() ? "" : ".") + name;
        for (size_t b = bracket; b != std::string::npos; b = segment.find('[', b + 1)) {
            const size_t close = segment.find(']', b);
            if (close == std::string::npos) refuse("unclosed [ in the key");
            size_t index = 0;
            try {
                size_t used = 0;
                index = std::stoul(segment.substr(b + 1, close - b - 1), &used);
                if (used != close - b - 1) throw std::invalid_argument("index");
            } catch (const std::exception&) {
                refuse("bad index in " + segment);
            }
            if (!node->is_array() || index >= node->size())
                refuse(path + " has no element " + std::to_string(index));
            node = &(*node)[index];
            path += "[" + std::to_string(index) + "]";
        }
        if (dot == std::string::npos) break;
        start = dot + 1;
    }
    *node = value;
}

/// A verify case's setting: these are runVerify's options, not scene keys.
void applyVerifySetting(const std::string& caseName, const std::string& key,
                        const std::string& text, VerifyOptions* options)
{
    if (key.empty()) return;
    const Json v = paramValue(text);
    auto integer = [&](int lo) {
        if (!v.is_number() || std::floor(v.get<double>()) != v.get<double>() ||
            v.get<double>() < lo || v.get<double>() > 1e6)
            throw InputError("--param " + key + "=" + text + ": expected an integer >= " +
                             std::to_string(lo));
        return v.get<int>();
    };
    if (key == "particle_level_set.particles_per_cell") {
        const int n = integer(1);
        if (options) options->particlesPerCell = n;
    } else if (key == "particle_level_set.reseed_steps") {
        const int n = integer(0);
        if (options) options->reseedSteps = n;
    } else if (key == "method") {
        if (!v.is_string() || (v.get<std::string>() != "pls" && v.get<std::string>() != "ls"))
            throw InputError("--param method=" + text + ": expected pls or ls");
        if (options) options->particleLevelSet = v.get<std::string>() == "pls";
    } else {
        throw InputError("--param " + key + ": not a setting of the " + caseName +
                         " case (it takes particle_level_set.particles_per_cell, "
                         "particle_level_set.reseed_steps or method=pls|ls)");
    }
}

Scene parseRungScene(const Rung& r)
{
    const std::string text = rungScene(r).dump();
    try {
        return parseScene(text, "/");
    } catch (const InputError& e) {
        if (r.key.empty() && r.fixed.empty()) throw;
        std::string given = r.key.empty() ? "" : "--param " + r.key + "=" + r.value;
        for (const auto& [key, value] : r.fixed)
            given += (given.empty() ? "--set " : ", --set ") + key + "=" + value;
        throw InputError(given + ": " + e.what());
    }
}

/// |g| for the cases whose reference needs gravity straight down -y.
double gravityDown(const Scene& scene, const std::string& caseName)
{
    const Vec3& g = scene.physics.gravity;
    if (g[0] != 0 || g[2] != 0 || !(g[1] < 0))
        throw InputError("physics.gravity: the " + caseName +
                         " reference needs gravity along -y");
    return -g[1];
}

struct Totals {
    int substeps = 0;
    int64_t cg = 0;
    void add(const FrameStats& s)
    {
        substeps += s.substeps;
        cg += s.pressureIterationsTotal + s.sphIterations;
    }
};

/// Largest |u| over the faces of liquid cells (air-band values are extrapolated copies).
double maxLiquidVelocity(const SimState& s)
{
    auto phi = s.surface->getConstAccessor();
    double m = 0;
    for (auto it = s.velocity->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        if (!s.inDomain(c) || phi.getValue(c) >= 0) continue;
        for (int a = 0; a < 3; ++a) m = std::max(m, double(std::abs((*it)[a])));
    }
    return m;
}

/// The liquid under y = height(x), its markers reseeded about it (makeInitialState seeded
/// them about the box the scene holds) and volume control holding it, not the box.
void setSurfaceFromHeight(SimState& s, const Scene& scene,
                          const std::function<double(double)>& height)
{
    spindrift::setSurfaceFromHeight(s, height);
    s.particles = ParticleSet{};
    if (scene.pls.enabled) {
        seedMarkers(*s.surface, s.cellBox(), s.particles, PlsSettings::fromScene(scene), 0,
                    s.collider.get());
        s.particles.sortByLeaf(*s.xform);
    }
    s.volumeTarget = liquidVolume(s); // volume control holds this liquid, not the box's
}

/// (T, Z) rows of a tests/data CSV (lines starting with '#' and the header skipped).
std::vector<std::pair<double, double>> readCurve(const std::string& file)
{
    std::ifstream in(file);
    std::vector<std::pair<double, double>> rows;
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        if (header) {
            header = false;
            continue;
        }
        std::stringstream ss(line);
        std::string t, z;
        if (!std::getline(ss, t, ',') || !std::getline(ss, z, ',')) continue;
        rows.emplace_back(std::stod(t), std::stod(z));
    }
    if (rows.size() < 2) throw InputError(file + ": expected a header and at least two T,Z rows");
    return rows;
}

double interpolate(const std::vector<std::pair<double, double>>& rows, double x)
{
    for (size_t i = 1; i < rows.size(); ++i)
        if (x <= rows[i].first) {
            const double t = (x - rows[i - 1].first) / (rows[i].first - rows[i - 1].first);
            return rows[i - 1].second + t * (rows[i].second - rows[i - 1].second);
        }
    return rows.back().second;
}

Measures runVerifyCase(const Rung& r)
{
    VerifyOptions o;
    o.caseName = r.caseName;
    o.resolution = r.resolution;
    o.outDir = r.scratchDir.empty()
                   ? (fs::temp_directory_path() / ("spindrift_sweep_" + r.caseName)).string()
                   : r.scratchDir;
    for (const auto& [key, value] : r.fixed) applyVerifySetting(r.caseName, key, value, &o);
    applyVerifySetting(r.caseName, r.key, r.value, &o);
    const VerifyResult v = runVerify(o);
    Measures m;
    m.errors = {{"volume_change", std::abs(v.volumeChange)}, {"shape_error", v.shapeErrorRelative}};
    m.values = {{"volume_change_signed", v.volumeChange}, {"markers", double(v.particles)}};
    m.substeps = v.steps;
    return m;
}

/// The still water's depth: its box's top (a --param may move it) above the floor.
double hydrostaticDepth(const Scene& scene)
{
    const auto& initial = scene.liquid.initial;
    if (initial.size() != 1 || initial[0].type != ShapeSpec::Type::Box)
        throw InputError("liquid.initial: the hydrostatic reference needs one box of water");
    return std::min(initial[0].max[1], scene.domain.max[1]) - scene.domain.min[1];
}

Measures runHydrostatic(const Scene& scene)
{
    const double g = gravityDown(scene, "hydrostatic"), rho = scene.physics.density;
    const double depth = hydrostaticDepth(scene);
    Simulation sim(scene);
    Totals t;
    for (int f = 0; f < scene.time.frames; ++f) t.add(sim.advanceFrame());
    const SimState& s = sim.state();
    // Bottom cell centres sit dx/2 above the floor: add rho g dx/2 to reach it.
    const double exact = rho * g * depth, half = rho * g * s.voxelSize() / 2;
    auto p = s.pressure->getConstAccessor();
    double worst = 0, sum = 0;
    int n = 0;
    for (int i = 0; i < s.cells.x(); ++i)
        for (int k = 0; k < s.cells.z(); ++k) {
            const double floor = p.getValue(openvdb::Coord(i, 0, k)) + half;
            worst = std::max(worst, std::abs(floor - exact) / exact);
            sum += floor;
            ++n;
        }
    Measures m;
    m.errors = {{"max_velocity", maxLiquidVelocity(s)}, {"floor_pressure_error", worst}};
    m.values = {{"floor_pressure_mean_pa", sum / n}, {"floor_pressure_exact_pa", exact}};
    m.substeps = t.substeps;
    m.cgIterations = t.cg;
    return m;
}

Measures runStandingWave(const Scene& scene)
{
    const double g = gravityDown(scene, "standing_wave");
    const double h = kWaveDepth, amp = kWaveAmplitude, k = kPi / kWaveTank;
    const double theory = 2 * kPi / std::sqrt(g * k * std::tanh(k * h));
    SimState state = makeInitialState(scene);
    setSurfaceFromHeight(state, scene, [&](double x) { return h + amp * std::cos(k * x); });
    Simulation sim(scene, std::move(state));
    Totals t;
    // Zero crossings of eta(x ~ 0, t) - h, 1.5 cells from the wall: the first and the third are
    // a period apart.
    const double frameDt = 1.0 / scene.time.fps;
    std::vector<double> crossings;
    double prev = amp;
    for (int f = 0; f < scene.time.frames && crossings.size() < 3; ++f) {
        t.add(sim.advanceFrame());
        const double eta = surfaceHeight(sim.state(), 1, 1) - h;
        if ((prev < 0) != (eta < 0) && f > 0)
            crossings.push_back(sim.state().time - frameDt + frameDt * prev / (prev - eta));
        prev = eta;
    }
    if (crossings.size() < 3)
        throw std::runtime_error("standing_wave: the surface at the wall crossed its rest level " +
                                 std::to_string(crossings.size()) + " times in " +
                                 std::to_string(scene.time.frames) + " frames, need 3");
    const double measured = crossings[2] - crossings[0];
    Measures m;
    m.errors = {{"period_error", std::abs(measured - theory) / theory}};
    m.values = {{"period_s", measured}, {"period_theory_s", theory}};
    m.substeps = t.substeps;
    m.cgIterations = t.cg;
    return m;
}

Measures runDamBreak(const Scene& scene, const std::string& dataFile)
{
    const double g = gravityDown(scene, "dam_break");
    const auto mm = readCurve(dataFile); // Z = z / a against T = t sqrt(2 g / a)
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    Totals t;
    double worst = 0, sum = 0;
    int compared = 0;
    for (int f = 0; f < scene.time.frames; ++f) {
        t.add(sim.advanceFrame());
        const double T = sim.state().time * std::sqrt(2 * g / kColumn);
        if (T < kTMin - 1e-9 || T > kTMax + 1e-9) continue;
        const double Z = frontPosition(sim.state()) / kColumn, Zexp = interpolate(mm, T);
        const double e = std::abs(Z - Zexp) / Zexp;
        worst = std::max(worst, e);
        sum += e;
        ++compared;
    }
    if (compared < 3)
        throw std::runtime_error("dam_break: only " + std::to_string(compared) +
                                 " frames fell in T in [1.4, 3.5]");
    const double dv = liquidVolume(sim.state()) / v0 - 1;
    Measures m;
    m.errors = {{"front_error_max", worst},
                {"front_error_mean", sum / compared},
                {"volume_change", std::abs(dv)}};
    m.values = {{"frames_compared", double(compared)}, {"volume_change_signed", dv}};
    m.substeps = t.substeps;
    m.cgIterations = t.cg;
    return m;
}

/// The liquid's (and liquid + spray's) loss against the start, at the end and the worst on the
/// way (a loss is positive; a gain counts as its size).
Measures runVolumeLoss(const Scene& scene)
{
    Simulation sim(scene);
    const double v0 = liquidVolume(sim.state());
    Totals t;
    double worst = 0, liquid = 0, total = 0;
    for (int f = 0; f < scene.time.frames; ++f) {
        const FrameStats s = sim.advanceFrame();
        t.add(s);
        liquid = 1 - s.liquidVolume / v0;
        total = 1 - (s.liquidVolume + s.sprayVolume) / v0;
        worst = std::max(worst, std::abs(total));
    }
    Measures m;
    m.errors = {{"liquid_loss", std::abs(liquid)},
                {"total_loss", std::abs(total)},
                {"total_loss_worst", worst}};
    m.values = {{"liquid_loss_signed", liquid}, {"total_loss_signed", total}};
    m.substeps = t.substeps;
    m.cgIterations = t.cg;
    return m;
}

Measures runSphTargeting(const Scene& scene)
{
    Simulation sim(scene);
    Totals t;
    for (int f = 0; f < scene.time.frames; ++f) t.add(sim.advanceFrame());
    const SimState& s = sim.state();
    if (!s.sph.weight) throw std::runtime_error("sph_targeting: the run built no SPH weights");
    // Mean W over the cells within kCoreRadius of the block's centre, away from its edges.
    const CoreDensity core = coreDensity(s, scene.spray.targetParticlesPerCell, {0.5, 0.5, 0.5},
                                         kCoreRadius / s.voxelSize());
    if (core.cells == 0) throw std::runtime_error("sph_targeting: no particles left in the core");
    const double ratio = core.ratio;
    const int n = core.cells;
    const double target = scene.spray.targetDensity.value;
    Measures m;
    m.errors = {{"density_error", std::abs(ratio / target - 1)}};
    m.values = {{"core_density_ratio", ratio}, {"core_cells", double(n)}};
    m.substeps = t.substeps;
    m.cgIterations = t.cg;
    return m;
}

} // namespace

const std::vector<CaseInfo>& allCases()
{
    static const std::vector<CaseInfo> cases{
        {"zalesak", {32, 64, 128}, {"volume_change", "shape_error"},
         {"volume change |dV/V|", "shape error (symmetric difference / V)"},
         "cells across the 100^3 domain",
         "Zalesak's slotted sphere rigidly rotated once (Enright et al. 2002), prescribed "
         "velocity; exact answer: the initial shape",
         false},
        {"deformation", {32, 64, 128}, {"volume_change", "shape_error"},
         {"volume change |dV/V|", "shape error (symmetric difference / V)"},
         "cells across the unit box",
         "Enright's LeVeque deformation field (T = 3) on the sphere r = 0.15, prescribed "
         "velocity; exact answer: the initial sphere",
         false},
        {"hydrostatic", {16, 32, 64}, {"max_velocity", "floor_pressure_error"},
         {"largest spurious velocity (m/s)", "floor pressure |p - rho g h| / (rho g h)"},
         "cells across the 0.4 m tank",
         "still water 0.3137 m deep in a 0.4 x 0.4 m tank (N/4 cells deep, at least 4), 2 s; "
         "exact: u = 0 and floor pressure rho g h",
         true},
        {"standing_wave", {20, 40}, {"period_error"},
         {"period |T - T_linear| / T_linear"},
         "cells across the 1 m tank",
         "mode-1 standing wave, L = 1 m, h = 0.5 m, amplitude 1 cm, closed tank, 4-cell slab; "
         "reference: linear dispersion omega^2 = g k tanh(k h)",
         true},
        {"dam_break", {10, 20}, {"front_error_max", "front_error_mean", "volume_change"},
         {"worst front |Z - Z_MM| / Z_MM", "mean front |Z - Z_MM| / Z_MM",
          "volume change |dV/V| (volume control off)"},
         "cells across the column width a = 0.1 m (dx = a/N)",
         "column a wide, 2a tall (n^2 = 2), 4-cell slab, volume control off; reference: Martin "
         "& Moyce 1952 surge front over T = t sqrt(2g/a) in [1.4, 3.5]",
         true},
        {"splash_volume", {10, 15}, {"liquid_loss", "total_loss", "total_loss_worst"},
         {"liquid loss |1 - V/V0| at 2 s", "liquid + spray loss at 2 s",
          "liquid + spray, worst on the way"},
         "cells across the 0.3 m column (15: 2 cm)",
         "0.3 x 0.4 x 0.3 m column in a 1.2 x 0.6 x 0.3 m tank, 2 s, free slip, volume control "
         "off (--param spray.coupling=off,two_way); exact: the start's volume",
         true},
        {"sheet_volume", {20, 40}, {"liquid_loss", "total_loss", "total_loss_worst"},
         {"liquid loss |1 - V/V0| at 1 s", "liquid + spray loss at 1 s",
          "liquid + spray, worst on the way"},
         "cells across the 0.8 m tank (20: 4 cm, the sheet 1.5 cells thick)",
         "a sheet 6 cm thick falling 0.3 m onto a block, 1 s, volume control off (--param "
         "spray.coupling=off,two_way); exact: the start's volume",
         true},
        {"sph_targeting", {16, 32}, {"density_error"},
         {"core density |W / (n_t target) - 1|"},
         "cells across the 1 m tank",
         "SPH-only block 0.5 m across at 8 particles a cell, no gravity, target density 2, "
         "dtau 0.25 s, 2 s; reference: the target in the core (within 0.1 m of the centre)",
         true},
    };
    return cases;
}

const CaseInfo& findCase(const std::string& name)
{
    std::string names;
    for (const CaseInfo& c : allCases()) {
        if (c.name == name) return c;
        names += (names.empty() ? "" : ", ") + c.name;
    }
    throw InputError("sweep: unknown case \"" + name + "\" (expected one of " + names + ")");
}

Json paramValue(const std::string& text)
{
    Json j = Json::parse(text, nullptr, /*allow_exceptions=*/false);
    return j.is_discarded() ? Json(text) : j;
}

std::string findDataFile(const std::string& caseName, const std::string& dataDir)
{
    if (caseName != "dam_break") return "";
    std::vector<fs::path> dirs;
    if (const char* env = std::getenv("SPINDRIFT_DATA"); env && *env) dirs.emplace_back(env);
    if (!dataDir.empty()) dirs.emplace_back(dataDir);
    std::error_code ec;
    const fs::path exe = fs::canonical("/proc/self/exe", ec);
    if (!ec) dirs.push_back(exe.parent_path().parent_path() / "tests" / "data");
    std::string looked;
    for (const fs::path& d : dirs) {
        if (fs::is_regular_file(d / kMartinMoyceFile, ec)) return (d / kMartinMoyceFile).string();
        looked += (looked.empty() ? "" : ", ") + d.string();
    }
    throw InputError(std::string("dam_break: reference data ") + kMartinMoyceFile +
                     " not found (looked in " + looked +
                     "); set SPINDRIFT_DATA to the folder holding it");
}

Json rungScene(const Rung& r)
{
    const CaseInfo& c = findCase(r.caseName);
    if (!c.sceneBased) return nullptr;
    Json scene = c.name == "hydrostatic"     ? hydrostaticScene(r.resolution)
                 : c.name == "standing_wave" ? standingWaveScene(r.resolution)
                 : c.name == "dam_break"     ? damBreakScene(r.resolution)
                 : c.name == "splash_volume" ? splashScene(r.resolution)
                 : c.name == "sheet_volume"  ? sheetScene(r.resolution)
                                             : sphScene(r.resolution);
    for (const auto& [key, value] : r.fixed) setPath(scene, key, paramValue(value));
    if (!r.key.empty()) setPath(scene, r.key, paramValue(r.value));
    return scene;
}

void checkRung(const Rung& r)
{
    const CaseInfo& c = findCase(r.caseName);
    const int lo = c.name == "dam_break" ? 4 : 8, hi = 1024;
    if (r.resolution < lo || r.resolution > hi)
        throw InputError("--resolutions: " + c.name + " takes N in [" + std::to_string(lo) + ", " +
                         std::to_string(hi) + "] (" + c.resolutionMeaning + "), got " +
                         std::to_string(r.resolution));
    if (!c.sceneBased) {
        for (const auto& [key, value] : r.fixed) applyVerifySetting(c.name, key, value, nullptr);
        applyVerifySetting(c.name, r.key, r.value, nullptr);
        return;
    }
    const Scene scene = parseRungScene(r);
    if (c.name == "sph_targeting") {
        if (scene.spray.targetDensity.type != TargetDensitySpec::Type::Constant)
            throw InputError("spray.target_density: the sph_targeting reference needs a constant "
                             "target");
    } else {
        gravityDown(scene, c.name);
        if (c.name == "hydrostatic" && !(hydrostaticDepth(scene) > 0))
            throw InputError("liquid.initial: the hydrostatic water must be above the floor");
    }
}

Measures runRung(const Rung& r)
{
    const CaseInfo& c = findCase(r.caseName);
    if (!c.sceneBased) return runVerifyCase(r);
    const Scene scene = parseRungScene(r);
    if (c.name == "hydrostatic") return runHydrostatic(scene);
    if (c.name == "standing_wave") return runStandingWave(scene);
    if (c.name == "dam_break") return runDamBreak(scene, r.dataFile);
    if (c.name == "splash_volume" || c.name == "sheet_volume") return runVolumeLoss(scene);
    return runSphTargeting(scene);
}

} // namespace spindrift::sweepcases
