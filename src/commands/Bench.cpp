// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Bench.h>

#include <spindrift/Simulation.h>

#include "commands/BenchScenes.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/PointIndexGrid.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

namespace spindrift {

std::string cornerColumnScene(const char* size, int frames)
{
    char text[800];
    std::snprintf(text, sizeof(text), R"({ "name": "column",
        "domain": { "min": [0,0,0], "max": [%s], "voxel_size": 0.01 },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.1,0.2,0.1] } ] },
        "output": { "channels": ["surface", "vel"] } })",
                  size, frames);
    return text;
}

namespace {

/// The default scene's dam break with @a cells across x, in a domain @a scale times longer and
/// taller (x, y). The column spans the domain's depth (z) either way, so it touches the same
/// walls and, for the 6 bench frames, reaches neither the far wall nor the top: the water and its
/// motion are identical, only the empty box grows.
Scene damBreak(int cells, double scale, int frames, bool pls = true,
               const char* coupling = "off")
{
    char text[1400];
    const double dx = 1.6 / cells;
    std::snprintf(text, sizeof(text), R"({ "name": "bench_dam",
        "domain": { "min": [0,0,0], "max": [%g,%g,%g], "voxel_size": %.17g },
        "time": { "fps": 24, "frames": %d },
        "particle_level_set": { "enabled": %s },
        "spray": { "coupling": "%s" },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.4,0.4,0.4] } ] } })",
                  1.6 * scale, 0.6 * scale, 0.4, dx, frames, pls ? "true" : "false", coupling);
    return parseScene(text, "/");
}

/// A cube of @a cells^3 liquid cells in a tank open at the top, for the CG measurements.
Scene liquidCube(int cells, const char* preconditioner)
{
    char text[1024];
    const double dx = 1.0 / cells;
    std::snprintf(text, sizeof(text), R"({ "name": "bench_cg",
        "domain": { "min": [0,0,0], "max": [1,%.17g,1], "voxel_size": %.17g },
        "time": { "fps": 1000, "frames": 1 },
        "solver": { "preconditioner": "%s", "pressure_tolerance": 1e-6,
                    "pressure_max_iterations": 20000 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [1,1,1] } ] } })",
                  1.0 + 4 * dx, dx, preconditioner);
    return parseScene(text, "/");
}

/// A 1 x 1 m patch of sea @a depth deep under two linear waves (2.5 cm cells), simulated whole or
/// only @a activeDepth under its level.
Scene seaPatch(double depth, double activeDepth)
{
    char text[1400];
    std::snprintf(text, sizeof(text), R"({ "name": "bench_sea",
        "domain": { "min": [0,0,0], "max": [1,%.17g,1], "voxel_size": 0.025 },
        "time": { "fps": 24, "frames": 1 },
        "liquid": { "initial": [ { "type": "ocean", "level": %.17g, "waves": [
            { "type": "linear", "height": 0.03, "wavelength": 0.5, "direction": [1, 0, 0.4] } ] } ],
            "active_depth": %.17g } })",
                  depth + 0.2, depth, activeDepth);
    return parseScene(text, "/");
}

struct DamResult {
    double secondsPerFrame = 0, stateMB = 0;
    uint64_t liquidVoxels = 0;
    std::map<std::string, double> stageShare;
    std::vector<std::string> stageOrder;
    double plsSeconds = 0;        ///< advectParticles + correctLevelSet, all frames
    double markerSubsteps = 0;    ///< sum over substeps of the markers moved and corrected
    double particleBytes = 0;     ///< ParticleSet memory at the end
    uint64_t markers = 0;
    uint64_t spray = 0;           ///< most SPH particles in a frame
    double sortSeconds = 0;       ///< ParticleSet::sortByLeaf on the final particles
    double indexGridSeconds = 0;  ///< tools::createPointIndexGrid on the same positions
};

/// The PointArray interface OpenVDB's point partitioner reads.
struct PositionArray {
    using PosType = openvdb::Vec3R;
    const std::vector<openvdb::Vec3f>* positions;
    size_t size() const { return positions->size(); }
    void getPos(size_t n, PosType& xyz) const { xyz = (*positions)[n]; }
};

/// Seconds per call of @a f, the best of three (the machine is shared and noisy).
template<typename F>
double bestOfThree(F&& f)
{
    double best = 1e30;
    for (int k = 0; k < 3; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        f();
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                                  .count());
    }
    return best;
}

DamResult runDam(int cells, double scale, int frames, bool pls = true,
                 const char* coupling = "off")
{
    const Scene scene = damBreak(cells, scale, frames, pls, coupling);
    Simulation sim(scene);
    DamResult r;
    double total = 0;
    std::map<std::string, double> stage;
    for (int f = 0; f < frames; ++f) {
        const FrameStats st = sim.advanceFrame();
        total += st.wallSeconds;
        for (const auto& [name, sec] : st.stageSeconds) {
            if (!stage.count(name)) r.stageOrder.push_back(name);
            stage[name] += sec;
            if (name == "advectParticles" || name == "correctLevelSet") r.plsSeconds += sec;
        }
        r.markerSubsteps += double(st.markerParticles) * st.substeps;
        r.markers = st.markerParticles + st.sprayParticles + st.bubbleParticles;
        r.spray = std::max<uint64_t>(r.spray, st.sprayParticles);
        r.liquidVoxels = st.liquidVoxels + st.velocityVoxels;
    }
    r.secondsPerFrame = total / frames;
    for (const auto& [name, sec] : stage) r.stageShare[name] = 100.0 * sec / total;
    r.stateMB = stateMemoryMB(sim.state());
    r.particleBytes = double(sim.state().particles.memoryBytes());
    if (pls) {
        // Finding a leaf's particles: our leaf-sorted arrays against OpenVDB's PointIndexGrid.
        // The sort runs every substep on markers that moved by up to a cell since the last
        // one: time it on copies jittered by up to +-0.5 dx (a sorted input would be free).
        const openvdb::math::Transform& xform = *sim.state().xform;
        const float dx = float(sim.state().voxelSize());
        ParticleSet copy;
        r.sortSeconds = 1e30;
        for (int k = 0; k < 3; ++k) {
            copy = sim.state().particles;
            for (size_t i = 0; i < copy.size(); ++i) {
                const uint64_t h = (i + 1) * 0x9E3779B97F4A7C15ull * uint64_t(k + 1);
                copy.position[i] += dx * (openvdb::Vec3f(float(h & 0xFF), float((h >> 8) & 0xFF),
                                                         float((h >> 16) & 0xFF)) / 255.0f -
                                          openvdb::Vec3f(0.5f));
            }
            const auto t0 = std::chrono::steady_clock::now();
            copy.sortByLeaf(xform);  // once per copy: a second call would see sorted input
            r.sortSeconds = std::min(
                r.sortSeconds,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        const PositionArray array{&copy.position};
        r.indexGridSeconds = bestOfThree([&] {
            auto grid = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(
                array, xform);
            (void)grid;
        });
    }
    return r;
}

struct ChildRun {
    bool ok = false;
    double secondsPerFrame = 0, peakMB = 0;
    int substeps = 0;
    uint64_t voxels = 0;  ///< level set and velocity active voxels, last frame
};

/// `spindrift run` on @a scene in a child process of this executable, so the peak memory in its
/// report is its own (this process's peak already holds the larger cases above). Frames
/// written and all.
ChildRun runInChild(const std::string& scene)
{
    namespace fs = std::filesystem;
    ChildRun r;
    std::string tmpl = (fs::temp_directory_path() / "spindrift_bench_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) return r;
    const fs::path dir(tmpl);
    std::ofstream(dir / "scene.json") << scene;
    std::vector<std::string> args{"/proc/self/exe", "run", (dir / "scene.json").string(), "--out",
                                  (dir / "out").string()};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = -1;
    int status = 1;
    if (posix_spawn(&pid, "/proc/self/exe", &fa, nullptr, argv.data(), environ) == 0)
        waitpid(pid, &status, 0);
    posix_spawn_file_actions_destroy(&fa);
    std::ifstream in(dir / "out" / "report.json");
    if (status == 0 && in) {
        const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
        if (!report.is_discarded() && !report["frames"].empty()) {
            double wall = 0;
            for (const auto& f : report["frames"]) {
                wall += f["wall_seconds"].get<double>();
                r.substeps += f["substeps"].get<int>();
                r.peakMB = std::max(r.peakMB, f["peak_memory_mb"].get<double>());
            }
            const auto& last = report["frames"].back();
            r.voxels = last["liquid_voxels"].get<uint64_t>() + last["velocity_voxels"].get<uint64_t>();
            r.secondsPerFrame = wall / double(report["frames"].size());
            r.ok = true;
        }
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
    return r;
}

} // namespace

namespace {

/// An SPH-only block of @a cellsAcross^3 cells at 8 particles per cell (2 cm cells), in a closed
/// tank @a scale times the block's size per axis (block in its lower corner).
std::string sphBlockScene(int cellsAcross, double scale)
{
    const double dx = 0.02, side = cellsAcross * dx, tank = (side + 4 * dx) * scale;
    char text[900];
    std::snprintf(text, sizeof(text), R"({ "name": "sphbench",
        "domain": { "min": [0,0,0], "max": [%.6g,%.6g,%.6g], "voxel_size": %.6g,
                    "boundary": {"y+": "wall"} },
        "time": { "fps": 1000, "frames": 3 },
        "particle_level_set": { "enabled": false },
        "spray": { "coupling": "sph_only", "target_particles_per_cell": 8,
                   "initial": [ { "type": "box", "min": [%.6g,0,%.6g], "max": [%.6g,%.6g,%.6g],
                                  "particles_per_cell": 8 } ] } })",
                  tank, tank, tank, dx, 2 * dx, 2 * dx, side + 2 * dx, side, side + 2 * dx);
    return text;
}

struct SphBench {
    size_t particles = 0;
    double secondsPerSubstep = 0, bytesPerParticle = 0;
    std::map<std::string, double> stage; ///< s per substep
};

/// One substep of SPH at a time (1 ms frames): the mean of frames 2 and 3 (frame 1 pays the
/// first allocation of every grid).
SphBench runSph(int cellsAcross, double scale)
{
    Simulation sim(parseScene(sphBlockScene(cellsAcross, scale), "/tmp"));
    SphBench r;
    r.particles = sim.state().particles.size();
    sim.advanceFrame();
    int substeps = 0;
    for (int f = 0; f < 2; ++f) {
        const FrameStats st = sim.advanceFrame();
        substeps += st.substeps;
        for (const auto& [name, sec] : st.stageSeconds) r.stage[name] += sec;
    }
    for (auto& [name, sec] : r.stage) {
        sec /= std::max(1, substeps);
        r.secondsPerSubstep += sec;
    }
    r.bytesPerParticle = stateMemoryMB(sim.state()) * 1048576.0 / double(std::max<size_t>(1, r.particles));
    return r;
}

} // namespace

int runBenchmarks(const BenchOptions& options, std::FILE* out)
{
    const int frames = 6;
    std::fprintf(out, "## Dam break (default scene geometry), %d frames at 24 fps, wall time\n\n",
                 frames);
    std::fprintf(out, "| cells across | level set | s/frame | state MB | advect %% | forces %% | "
                      "project %% | extrapolate %% | particle level set %% |\n"
                      "|---|---|---|---|---|---|---|---|---|\n");
    std::vector<int> sizes{64};
    if (!options.quick) sizes.push_back(128);
    std::vector<std::pair<int, DamResult>> withPls;
    for (int n : sizes)
        for (bool pls : {false, true}) {
            const DamResult r = runDam(n, 1.0, frames, pls);
            auto share = [&](const char* s) {
                return r.stageShare.count(s) ? r.stageShare.at(s) : 0.0;
            };
            std::fprintf(out, "| %d | %s | %.3f | %.1f | %.0f | %.0f | %.0f | %.0f | %.0f |\n", n,
                         pls ? "particle" : "plain", r.secondsPerFrame, r.stateMB, share("advect"),
                         share("applyForces"), share("project"), share("extrapolate"),
                         share("advectParticles") + share("correctLevelSet"));
            std::fflush(out);
            if (pls) withPls.emplace_back(n, r);
        }

    std::fprintf(out, "\n## Particle level set throughput (the dam breaks above)\n\n"
                      "| cells across | particles | particles/s (advected + corrected) | "
                      "bytes/particle | leaf sort ms | PointIndexGrid build ms |\n"
                      "|---|---|---|---|---|---|\n");
    for (const auto& [n, r] : withPls)
        std::fprintf(out, "| %d | %llu | %.3g | %.1f | %.1f | %.1f |\n", n,
                     (unsigned long long)r.markers,
                     r.markerSubsteps / std::max(1e-9, r.plsSeconds),
                     r.particleBytes / double(std::max<uint64_t>(1, r.markers)),
                     1e3 * r.sortSeconds, 1e3 * r.indexGridSeconds);

    std::fprintf(out, "\n## Sparse scaling: the same water in a domain of 8x the box volume "
                      "(64 cells across the tight box; 2.83x longer and taller)\n\n");
    // Run both after the tables above so neither pays the process's warm-up.
    const DamResult tight = runDam(64, 1.0, frames);
    const DamResult wide = runDam(64, std::sqrt(8.0), frames);
    std::fprintf(out, "| domain | s/frame | state MB | active voxels |\n|---|---|---|---|\n");
    std::fprintf(out, "| tight | %.3f | %.1f | %llu |\n", tight.secondsPerFrame, tight.stateMB,
                 (unsigned long long)tight.liquidVoxels);
    std::fprintf(out, "| 8x volume | %.3f | %.1f | %llu |\n", wide.secondsPerFrame, wide.stateMB,
                 (unsigned long long)wide.liquidVoxels);
    std::fprintf(out, "| ratio | %.2f | %.2f | |\n\n", wide.secondsPerFrame / tight.secondsPerFrame,
                 wide.stateMB / tight.stateMB);

    // The same column in a tight tank and in a huge, empty domain (1.2e10 cells in its box):
    // each run in a fresh process, its peak memory its own. Until frame 5 the water is the same
    // in both; after it the tight tank's walls stop the spreading sheet, the huge domain's do
    // not, so the huge run carries more liquid voxels: compare per voxel too.
    const int columnFrames = options.quick ? 5 : 12;
    std::fprintf(out, "## Sparse scaling: a 0.1 x 0.2 x 0.1 m column at 1 cm, particle level set, "
                      "%d frames, in a 0.6 x 0.6 x 0.3 m tank and a 40 x 30 x 10 m domain\n\n",
                 columnFrames);
    std::fprintf(out, "| domain | s/frame | peak MB | substeps | active voxels | "
                      "us / voxel / substep |\n|---|---|---|---|---|---|\n");
    const ChildRun small = runInChild(cornerColumnScene("0.6,0.6,0.3", columnFrames));
    const ChildRun huge = runInChild(cornerColumnScene("40,30,10", columnFrames));
    auto perVoxel = [&](const ChildRun& r) {
        return 1e6 * r.secondsPerFrame * columnFrames / std::max(1, r.substeps) /
               double(std::max<uint64_t>(1, r.voxels));
    };
    for (const auto& [name, r] : {std::pair<const char*, const ChildRun&>{"0.6 x 0.6 x 0.3 m", small},
                                  {"40 x 30 x 10 m", huge}}) {
        if (!r.ok) { std::fprintf(out, "| %s | failed | | | | |\n", name); continue; }
        std::fprintf(out, "| %s | %.3f | %.0f | %d | %llu | %.2f |\n", name, r.secondsPerFrame,
                     r.peakMB, r.substeps, (unsigned long long)r.voxels, perVoxel(r));
    }
    if (small.ok && huge.ok)
        std::fprintf(out, "| ratio | %.2f | %.2f | | %.2f | %.2f |\n\n",
                     huge.secondsPerFrame / small.secondsPerFrame, huge.peakMB / small.peakMB,
                     double(huge.voxels) / double(small.voxels), perVoxel(huge) / perVoxel(small));
    std::fflush(out);

    std::fprintf(out, "## Pressure CG to 1e-6 relative residual (|r|inf/|b|inf), liquid cube, "
                      "open top\n\n");
    std::fprintf(out, "| liquid cells | preconditioner | iterations | solve s | ns / iteration / "
                      "cell |\n|---|---|---|---|---|\n");
    std::vector<int> cubes{64};
    if (!options.quick) cubes.push_back(128);
    for (int n : cubes)
        for (const char* pc : {"ic", "jacobi"}) {
            Simulation sim(liquidCube(n, pc));
            const FrameStats st = sim.advanceFrame();
            const double perIt = st.pressureSolveSeconds /
                                 std::max(1, st.pressureIterationsTotal) /
                                 double(std::max<uint64_t>(1, st.pressureUnknowns)) * 1e9;
            std::fprintf(out, "| %llu (%d^3) | %s | %d | %.2f | %.1f |\n",
                         (unsigned long long)st.pressureUnknowns, n, pc,
                         st.pressureIterationsTotal, st.pressureSolveSeconds, perIt);
            std::fflush(out);
        }
    std::fprintf(out, "\n");

    // The dam break's splash two-way coupled against the same run with spray off: the front
    // hits the far wall near frame 12, so 16 frames.
    const int splashFrames = 16;
    std::fprintf(out, "## Two-way coupled splash: the dam break above, %d frames, spray "
                      "\"two_way\" against \"off\"\n\n"
                      "| cells across | spray | s/frame | spray particles (max) | advect %% | "
                      "particle level set %% | project %% | SPH stages %% | share spray adds |\n"
                      "|---|---|---|---|---|---|---|---|---|\n",
                 splashFrames);
    for (int n : sizes) {
        const DamResult off = runDam(n, 1.0, splashFrames, true, "off");
        const DamResult two = runDam(n, 1.0, splashFrames, true, "two_way");
        for (const DamResult* r : {&off, &two}) {
            auto share = [&](const char* k) { return r->stageShare.count(k) ? r->stageShare.at(k) : 0.0; };
            const double sph = share("sphMove") + share("sphWeights") + share("sphRasterise") +
                               share("sphGather") + share("convertSpray") + share("foam");
            std::fprintf(out, "| %d | %s | %.3f | %llu | %.0f | %.0f | %.0f | %.0f | %s |\n", n,
                         r == &off ? "off" : "two_way", r->secondsPerFrame,
                         (unsigned long long)r->spray, share("advect"),
                         share("advectParticles") + share("correctLevelSet"),
                         share("project") + share("coupledProject"), sph,
                         r == &off ? "" : (std::to_string(int(std::lround(
                                               100.0 * (two.secondsPerFrame / off.secondsPerFrame - 1)))) +
                                           " %").c_str());
            std::fflush(out);
        }
    }
    std::fprintf(out, "\n");
    {
        // Deep water: what one frame of a sea patch costs against its depth, whole and with
        // liquid.active_depth (a band of 0.25 m, half the wavelength, under the level).
        std::fprintf(out, "## Deep water: a 1 x 1 m patch of sea (2.5 cm cells, 0.5 m waves), one "
                          "frame, per m^2 of surface\n\n"
                          "| depth m | active_depth m | level-set voxels / m^2 | velocity faces / m^2 "
                          "| pressure unknowns / m^2 | s/frame | state MB |\n"
                          "|---|---|---|---|---|---|---|\n");
        std::vector<double> depths{0.5, 1.0, 2.0};
        if (!options.quick) depths.push_back(4.0);
        for (double active : {0.0, 0.25})
            for (double depth : depths) {
                Simulation sim(seaPatch(depth, active));
                const FrameStats st = sim.advanceFrame();
                std::fprintf(out, "| %.1f | %s | %llu | %llu | %llu | %.3f | %.0f |\n", depth,
                             active > 0 ? "0.25" : "whole", (unsigned long long)st.liquidVoxels,
                             (unsigned long long)st.velocityVoxels,
                             (unsigned long long)st.pressureUnknowns, st.wallSeconds,
                             stateMemoryMB(sim.state()));
                std::fflush(out);
            }
        std::fprintf(out, "\n");
    }
    {
        // Diffuse SPH last: its blocks are the run's largest allocations, and a child process
        // spawned after them would report the parent's peak memory as its own.
        std::fprintf(out, "## Diffuse SPH: one substep, a block at 8 particles per cell (2 cm "
                          "cells), no grid stages\n\n"
                          "| particles | tank | particles/s | s/substep | weights s | rasterise s | "
                          "solve s | gather s | move s | bytes/particle |\n"
                          "|---|---|---|---|---|---|---|---|---|---|\n");
        std::vector<std::pair<int, double>> cases{{50, 1.0}, {50, 2.0}};
        if (!options.quick) cases.push_back({80, 1.0});
        for (const auto& [n, scale] : cases) {
            const SphBench r = runSph(n, scale);
            auto st = [&](const char* k) { return r.stage.count(k) ? r.stage.at(k) : 0.0; };
            std::fprintf(out, "| %.2fM | %s | %.3g | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f |\n",
                         double(r.particles) / 1e6, scale > 1 ? "8x volume" : "tight",
                         double(r.particles) / std::max(1e-9, r.secondsPerSubstep),
                         r.secondsPerSubstep, st("sphWeights"), st("sphRasterise"),
                         st("sphSolve"), st("sphGather"), st("sphMove"), r.bytesPerParticle);
            std::fflush(out);
        }
    }

    return 0;
}

} // namespace spindrift
