// SPDX-License-Identifier: Apache-2.0
/// @file Stress.cpp
/// @brief `spindrift stress`: each case runs as `spindrift run` in a child process (so a crash
/// or a hang is seen, not suffered), then is judged from its exit code, its last line on stderr,
/// report.json and every cached frame read back (finite values, energy, volume).
#include <spindrift/Cache.h>
#include <spindrift/Scene.h>
#include <spindrift/Stress.h>
#include <spindrift/Simulation.h>

#include "commands/StressCases.h"

#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>
#include <openvdb/points/PointDataGrid.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

namespace spindrift {

namespace fs = std::filesystem;
using nlohmann::json;
using stresscases::StressCase;

namespace {

/// What one cached frame holds, as the stress suite judges it.
struct FrameCheck {
    bool finite = true;
    std::string nonFinite;  ///< the first grid with a NaN or inf
    double kinetic = 0, maxSpeed = 0;
    /// Liquid and SPH volume (m^3) and its potential energy (J) as cached.
    double volume = 0, potential = 0;
    /// Potential energy of the reference volume @a v at this frame's centroid height: volume
    /// control's additions and the grid's losses are no energy.
    double potentialOf(double v) const { return volume > 0 ? potential / volume * v : 0.0; }
};

template<typename GridT>
bool allFinite(const GridT& grid)
{
    using V = typename GridT::ValueType;
    auto finite = [](const V& v) {
        if constexpr (std::is_floating_point_v<V>) return std::isfinite(v);
        else return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
    };
    if (!finite(grid.background())) return false;
    for (auto it = grid.cbeginValueAll(); it; ++it)
        if (!finite(*it)) return false;
    return true;
}

bool pointsFinite(const openvdb::points::PointDataGrid& grid)
{
    using namespace openvdb;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        for (const char* name : {"P", "v"}) {
            const size_t index = leaf->attributeSet().find(name);
            if (index == points::AttributeSet::INVALID_POS) continue;
            points::AttributeHandle<Vec3f> h(leaf->constAttributeArray(index));
            for (Index i = 0; i < h.size(); ++i) {
                const Vec3f v = h.get(i);
                if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
                    return false;
            }
        }
    }
    return true;
}

/// Read a frame back: every grid finite; the liquid's kinetic and potential energy from
/// `surface` and `vel_mac` (cell-centred velocity, liquid fraction 1/2 - phi/dx clamped, cells
/// inside `collider` left out) plus the SPH particles' (each rho dx^3 / n_t).
FrameCheck checkFrame(const std::string& file, const Scene& scene)
{
    using namespace openvdb;
    FrameCheck c;
    io::File f(file);
    f.open();
    GridPtrVecPtr grids = f.getGrids();
    f.close();
    FloatGrid::Ptr phi, solid;
    Vec3fGrid::Ptr mac;
    points::PointDataGrid::Ptr spray;
    for (const GridBase::Ptr& g : *grids) {
        bool ok = true;
        if (auto fg = gridPtrCast<FloatGrid>(g)) {
            ok = allFinite(*fg);
            if (g->getName() == "surface") phi = fg;
            if (g->getName() == "collider") solid = fg;
        } else if (auto vg = gridPtrCast<Vec3fGrid>(g)) {
            ok = allFinite(*vg);
            if (g->getName() == "vel_mac") mac = vg;
        } else if (auto pg = gridPtrCast<points::PointDataGrid>(g)) {
            ok = pointsFinite(*pg);
            if (g->getName() == "spray") spray = pg;
        }
        if (!ok && c.finite) {
            c.finite = false;
            c.nonFinite = g->getName();
        }
    }
    if (!c.finite) return c;

    const double rho = scene.physics.density;
    const Vec3d g(scene.physics.gravity[0], scene.physics.gravity[1], scene.physics.gravity[2]);
    const Vec3d floor(scene.domain.min[0], scene.domain.min[1], scene.domain.min[2]);
    const double dx = scene.domain.voxelSize, cell = dx * dx * dx;
    if (phi && mac) {
        auto p = phi->getConstAccessor();
        auto u = mac->getConstAccessor();
        std::optional<FloatGrid::ConstAccessor> s;
        if (solid) s.emplace(solid->getConstAccessor());
        // Ghost cells beyond the walls carry phi too (a copy of the wall's row): not liquid.
        Coord cells;
        for (int a = 0; a < 3; ++a)
            cells[a] = int(std::lround((scene.domain.max[a] - scene.domain.min[a]) / dx));
        const CoordBBox domain(Coord(0), cells - Coord(1));
        for (auto it = mac->cbeginValueOn(); it; ++it) {
            const Coord ijk = it.getCoord();
            if (!domain.isInside(ijk)) continue;
            const double fraction = std::clamp(0.5 - p.getValue(ijk) / dx, 0.0, 1.0);
            if (fraction == 0 || (s && s->getValue(ijk) < 0)) continue;
            const Vec3f u0 = *it;
            const Vec3d uc(0.5 * (u0[0] + u.getValue(ijk.offsetBy(1, 0, 0))[0]),
                           0.5 * (u0[1] + u.getValue(ijk.offsetBy(0, 1, 0))[1]),
                           0.5 * (u0[2] + u.getValue(ijk.offsetBy(0, 0, 1))[2]));
            const Vec3d x = mac->indexToWorld(ijk);
            c.kinetic += 0.5 * rho * fraction * uc.lengthSqr() * cell;
            c.potential += -rho * fraction * g.dot(x - floor) * cell;
            c.volume += fraction * cell;
            c.maxSpeed = std::max(c.maxSpeed, uc.length());
        }
    }
    if (spray) {
        const double mass = rho * cell / scene.spray.targetParticlesPerCell;
        for (auto leaf = spray->tree().cbeginLeaf(); leaf; ++leaf) {
            const size_t vi = leaf->attributeSet().find("v");
            if (vi == points::AttributeSet::INVALID_POS) continue;
            points::AttributeHandle<Vec3f> P(leaf->constAttributeArray("P"));
            points::AttributeHandle<Vec3f> v(leaf->constAttributeArray(vi));
            for (auto idx = leaf->beginIndexOn(); idx; ++idx) {
                const Vec3d x = spray->indexToWorld(idx.getCoord().asVec3d() + P.get(*idx));
                const Vec3d vel = v.get(*idx);
                c.kinetic += 0.5 * mass * vel.lengthSqr();
                c.potential += -mass * g.dot(x - floor);
                c.volume += mass / rho;
                c.maxSpeed = std::max(c.maxSpeed, vel.length());
            }
        }
    }
    return c;
}

std::string lastLine(const std::string& file)
{
    std::ifstream in(file);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    return last;
}

/// Run @a args with stdout and stderr into files; kill it after @a timeout s. Returns the exit
/// code, -signal when killed by one, or -SIGKILL with @a hung set on a timeout.
int runChild(const std::vector<std::string>& args, const std::string& out, const std::string& err,
             double timeout, bool& hung)
{
    hung = false;
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error("stress: fork failed");
    if (pid == 0) {
        const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (o >= 0) dup2(o, STDOUT_FILENO);
        if (e >= 0) dup2(e, STDERR_FILENO);
        std::vector<char*> argv;
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(argv[0], argv.data());
        _exit(127);
    }
    const auto start = std::chrono::steady_clock::now();
    int status = 0;
    for (;;) {
        const pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) break;
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            timeout) {
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            hung = true;
            return -SIGKILL;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (WIFSIGNALED(status)) return -WTERMSIG(status);
    return WEXITSTATUS(status);
}

StressRow runCase(const StressCase& sc, const StressOptions& options)
{
    StressRow row;
    row.name = sc.name;
    row.description = sc.description;
    row.volumeLo = sc.volumeLo;
    row.volumeHi = sc.volumeHi;

    json sceneJson = sc.scene;
    if (options.quick && sc.quickFrames > 0) sceneJson["time"]["frames"] = sc.quickFrames;
    // Frame 1, the start, is cached too (Simulation.h's clock).
    row.expectedFrames = cacheFrame(sceneJson["time"].value("frames", 48));
    const fs::path dir = fs::path(options.outDir) / sc.name;
    std::error_code ec;
    fs::remove_all(dir, ec);
    fs::create_directories(dir);
    const fs::path scenePath = dir / "scene.json";
    std::ofstream(scenePath) << sceneJson.dump(2) << "\n";
    const Scene scene = parseScene(sceneJson.dump(), dir.string());
    const fs::path cache = dir / "cache";

    std::vector<std::string> args{options.cli, "run", scenePath.string(), "--out", cache.string()};
    if (options.threads > 0) {
        args.push_back("--threads");
        args.push_back(std::to_string(options.threads));
    }
    const auto t0 = std::chrono::steady_clock::now();
    bool hung = false;
    const std::string log = (dir / "run.log").string();
    row.exitCode = runChild(args, (dir / "run.out").string(), log, options.timeoutSeconds, hung);
    row.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string last = lastLine(log);

    // Every frame on disk is read back, whatever the outcome.
    std::vector<FrameCheck> frames;
    for (int f = 1;; ++f) {
        const std::string file = framePath(cache.string(), scene.name, f);
        if (!fs::exists(file)) break;
        try {
            frames.push_back(checkFrame(file, scene));
        } catch (const std::exception& e) {
            FrameCheck bad;
            bad.finite = false;
            bad.nonFinite = std::string("unreadable: ") + e.what();
            frames.push_back(bad);
        }
    }
    row.frames = int(frames.size());
    for (size_t i = 0; i < frames.size(); ++i)
        if (!frames[i].finite) {
            row.outcome = hung ? "hung" : row.exitCode < 0 ? "crashed" : "finished";
            row.reason = "frame " + std::to_string(i + 1) + ": " + frames[i].nonFinite +
                         " is not finite";
            return row;
        }

    if (hung) {
        row.outcome = "hung";
        row.reason = "still running after " + std::to_string(int(options.timeoutSeconds)) + " s";
        return row;
    }
    if (row.exitCode < 0) {
        row.outcome = "crashed";
        row.reason = std::string("killed by signal ") + std::to_string(-row.exitCode);
        return row;
    }
    if (row.exitCode == 2) {
        row.outcome = "refused";
        row.reason = last;
        row.passed = sc.mayRefuse && row.frames == 0 && last.rfind("spindrift: ", 0) == 0;
        if (!sc.mayRefuse) row.reason = "refused a scene it should run: " + last;
        return row;
    }
    // A clean stop (exit 1, one line) passes if the frames written before it pass.
    const bool stopped = row.exitCode == 1;
    if (stopped) {
        row.outcome = "stopped";
        row.reason = last;
        if (last.rfind("spindrift: run failed:", 0) != 0) return row;
    } else {
        row.outcome = "finished";
        if (row.exitCode != 0) {
            row.reason = "exit code " + std::to_string(row.exitCode) + ": " + last;
            return row;
        }
        if (row.frames != row.expectedFrames) {
            row.reason = "exit 0 but " + std::to_string(row.frames) + " of " +
                         std::to_string(row.expectedFrames) + " frames cached";
            return row;
        }
    }
    row.passed = true;
    if (row.frames == 0) return row;

    // report.json: the volumes, the volume target (sources), substeps.
    json report;
    std::ifstream(cache / "report.json") >> report;
    const json& rf = report.at("frames");
    double worstVolume = 0;
    std::vector<double> changes;  // each frame's volume change against the case's reference
    for (size_t i = 0; i < frames.size() && i < rf.size(); ++i) {
        const double volume = rf[i].value("total_volume", 0.0);
        const double target = rf[i]["volume_control"].value("target", 0.0);
        row.maxSubsteps = std::max(row.maxSubsteps, rf[i].value("substeps", 0));
        const double reference = sc.volumeFromTarget ? target : sc.initialVolume;
        double change = 0;
        if (reference > 0) change = volume / reference - 1;
        else if (volume > 1e-9) change = 1;  // liquid where none can be
        if (std::abs(change) >= std::abs(worstVolume)) worstVolume = change;
        if (i + 1 == frames.size()) row.volumeChange = change;
        changes.push_back(change);

        const FrameCheck& fc = frames[i];
        row.maxSpeed = std::max(row.maxSpeed, fc.maxSpeed);
        row.maxKineticEnergy = std::max(row.maxKineticEnergy, fc.kinetic);
        const double added = sc.sourceEnergyPerVolume * std::max(0.0, target - sc.initialVolume) +
                             sc.extraEnergy;
        // The velocity of a frame's last step has not yet moved the surface: the potential
        // energy it releases shows a step later, so the next frame's counts too.
        const double mass = sc.volumeFromTarget ? target : sc.initialVolume;
        double potential = fc.potentialOf(mass);
        if (i + 1 < frames.size()) potential = std::min(potential, frames[i + 1].potentialOf(mass));
        const double budget =
            std::max(0.0, sc.initialKinetic + sc.initialPotential - potential + added);
        const double allowed =
            budget * (1 + sc.energyTolerance) + 1e-3 * sc.initialPotential + 1e-9;
        row.worstEnergyMargin = i == 0 ? fc.kinetic - allowed
                                       : std::max(row.worstEnergyMargin, fc.kinetic - allowed);
        if (fc.kinetic > allowed && row.passed) {
            row.passed = false;
            char buf[200];
            std::snprintf(buf, sizeof(buf),
                          "frame %zu: kinetic energy %.3g J above what was released or put in "
                          "(%.3g J, tolerance included)", i + 1, fc.kinetic, allowed);
            row.reason = buf;
        }
    }
    row.worstVolumeChange = worstVolume;
    for (size_t i = 0; i < changes.size() && row.passed; ++i) {
        const double change = changes[i];
        const bool last = i + 1 == changes.size() && !stopped;  // a stopped run has no end
        const double lo = last ? std::max(sc.volumeLo, sc.endLo) : sc.volumeLo;
        const double hi = last ? std::min(sc.volumeHi, sc.endHi) : sc.volumeHi;
        if (change < lo || change > hi) {
            row.passed = false;
            char buf[200];
            std::snprintf(buf, sizeof(buf), "frame %zu: volume %+.1f %% outside [%+.0f %%, %+.0f %%]",
                          i + 1, 100 * change, 100 * lo, 100 * hi);
            row.reason = buf;
        }
    }
    if (!row.passed && !sc.knownLimit.empty()) row.knownLimit = sc.knownLimit;
    return row;
}

json rowToJson(const StressRow& r)
{
    return {{"case", r.name},
            {"description", r.description},
            {"outcome", r.outcome},
            {"passed", r.passed},
            {"known_limit", r.knownLimit},
            {"reason", r.reason},
            {"exit_code", r.exitCode},
            {"frames", r.frames},
            {"expected_frames", r.expectedFrames},
            {"max_speed", r.maxSpeed},
            {"max_kinetic_energy", r.maxKineticEnergy},
            {"worst_energy_margin", r.worstEnergyMargin},
            {"volume_change", r.volumeChange},
            {"worst_volume_change", r.worstVolumeChange},
            {"volume_bounds", {r.volumeLo, r.volumeHi}},
            {"max_substeps_in_a_frame", r.maxSubsteps},
            {"wall_seconds", r.wallSeconds}};
}

} // namespace

std::vector<std::string> stressCaseNames(bool quick)
{
    std::vector<std::string> names;
    for (const StressCase& c : stresscases::allStressCases())
        if (!quick || c.quick) names.push_back(c.name);
    return names;
}

StressResult runStress(const StressOptions& options)
{
    if (options.cli.empty() || access(options.cli.c_str(), X_OK) != 0)
        throw InputError("stress: cannot run the spindrift executable \"" + options.cli + "\"");
    const auto& cases = stresscases::allStressCases();
    for (const std::string& name : options.only)
        if (std::none_of(cases.begin(), cases.end(),
                         [&](const StressCase& c) { return c.name == name; })) {
            std::string known;
            for (const StressCase& c : cases) known += (known.empty() ? "" : ", ") + c.name;
            throw InputError("stress: unknown case \"" + name + "\" (cases: " + known + ")");
        }
    openvdb::initialize();

    StressResult result;
    result.outDir = options.outDir;
    fs::create_directories(options.outDir);
    std::vector<const StressCase*> todo;
    for (const StressCase& c : cases) {
        const bool picked = options.only.empty()
                                ? (!options.quick || c.quick)
                                : std::find(options.only.begin(), options.only.end(), c.name) !=
                                      options.only.end();
        if (picked) todo.push_back(&c);
    }
    for (size_t i = 0; i < todo.size(); ++i) {
        if (options.progress)
            options.progress("stress " + std::to_string(i + 1) + "/" +
                             std::to_string(todo.size()) + ": " + todo[i]->name + " (" +
                             todo[i]->description + ") ...");
        StressRow row = runCase(*todo[i], options);
        if (options.progress) {
            char buf[256];
            std::snprintf(buf, sizeof(buf), "stress %zu/%zu: %s %s%s%s (%.1f s)", i + 1,
                          todo.size(), row.name.c_str(),
                          row.passed ? "PASS" : row.knownLimit.empty() ? "FAIL" : "KNOWN LIMIT",
                          row.reason.empty() ? "" : ": ", row.reason.c_str(), row.wallSeconds);
            options.progress(buf);
        }
        result.allPassed = result.allPassed && (row.passed || !row.knownLimit.empty());
        result.rows.push_back(std::move(row));
    }
    json doc = {{"quick", options.quick}, {"all_passed", result.allPassed}, {"cases", json::array()}};
    for (const StressRow& r : result.rows) doc["cases"].push_back(rowToJson(r));
    std::ofstream(fs::path(options.outDir) / "stress.json") << doc.dump(2) << "\n";
    return result;
}

void printStressTable(const StressResult& result, std::FILE* out)
{
    std::fprintf(out, "%-22s %-9s %-5s %9s %10s %9s %9s %15s %5s %8s\n", "case", "outcome",
                 "pass", "max|u|", "max KE", "dV end", "dV worst", "dV bounds", "subst",
                 "wall s");
    for (const StressRow& r : result.rows) {
        char bounds[40];
        std::snprintf(bounds, sizeof(bounds), "[%+.0f, %+.0f] %%", 100 * r.volumeLo,
                      100 * r.volumeHi);
        std::fprintf(out, "%-22s %-9s %-5s %7.3g/s %8.3g J %+8.2f%% %+8.2f%% %15s %5d %8.1f\n",
                     r.name.c_str(), r.outcome.c_str(),
                     r.passed ? "yes" : r.knownLimit.empty() ? "NO" : "known", r.maxSpeed,
                     r.maxKineticEnergy, 100 * r.volumeChange, 100 * r.worstVolumeChange, bounds,
                     r.maxSubsteps, r.wallSeconds);
    }
    for (const StressRow& r : result.rows) {
        if (!r.reason.empty()) std::fprintf(out, "  %s: %s\n", r.name.c_str(), r.reason.c_str());
        if (!r.knownLimit.empty())
            std::fprintf(out, "  %s: known limit: %s\n", r.name.c_str(), r.knownLimit.c_str());
    }
    std::fprintf(out, "%s: %zu cases, %s\n", result.outDir.c_str(), result.rows.size(),
                 result.allPassed ? "all passed (known limits aside)" : "FAILURES above");
}

} // namespace spindrift
