// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Bench.h>

#include <spindrift/Simulation.h>

#include "commands/BenchChild.h"
#include "commands/BenchPeers.h"
#include "commands/BenchScenes.h"
#include "commands/BenchTable.h"
#include "io/FarField.h"
#include "io/PointsIO.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/PointIndexGrid.h>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>


#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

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

std::string peerTankJson(int cells, int frames)
{
    char text[800];
    std::snprintf(text, sizeof(text), R"({ "name": "bench_peer",
        "domain": { "min": [0,0,0], "max": [1,1,1], "voxel_size": %.17g,
                    "boundary": {"y+": "wall"} },
        "time": { "fps": 30, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.25,0.5,1] } ] } })",
                  1.0 / cells, frames);
    return text;
}

namespace {

constexpr double kBytesPerMB = 1048576.0; ///< stateMemoryMB's unit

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
Scene liquidCube(int cells, const char* preconditioner, int frames = 1)
{
    char text[1024];
    const double dx = 1.0 / cells;
    std::snprintf(text, sizeof(text), R"({ "name": "bench_cg",
        "domain": { "min": [0,0,0], "max": [1,%.17g,1], "voxel_size": %.17g },
        "time": { "fps": 1000, "frames": %d },
        "solver": { "preconditioner": "%s", "pressure_tolerance": 1e-6,
                    "pressure_max_iterations": 20000 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [1,1,1] } ] } })",
                  1.0 + 4 * dx, dx, frames, preconditioner);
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

/// seaPatch 1 m deep with active_depth 0.25 m, with boundary layers @a width wide on all four
/// sides (0: none); walls on every side, as layers need.
Scene layeredSeaPatch(double width)
{
    Scene scene = seaPatch(1.0, 0.25);
    if (width > 0) {
        scene.liquid.boundaryLayer.width = width;
        scene.liquid.boundaryLayer.sides = {true, true, true, true};
    }
    return scene;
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

/// Seconds per call of @a f, the best of @a runs (the machine is shared and noisy).
template<typename F>
double bestOf(int runs, F&& f)
{
    double best = 1e30;
    for (int k = 0; k < runs; ++k) {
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
    r.particleBytes =
        double(sim.state().particles.memoryBytes() + sim.state().spray.memoryBytes());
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
        r.indexGridSeconds = bestOf(3, [&] {
            auto grid = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(
                array, xform);
            (void)grid;
        });
    }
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
    r.particles = sim.state().spray.size(); // the SPH particles' own set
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

namespace {

using bench::Cell;
using bench::ChildRun;
using bench::TempDir;
using bench::runInChild;
using bench::runSceneInChild;
using bench::Report;
using bench::Table;
using bench::integer;
using bench::num;

size_t activeThreads()
{
    return tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
}

/// Memory bandwidth (GB/s) by STREAM's triad a[i] = b[i] + s c[i] on 3 x 2^24 doubles (3 x 128
/// MB, far past any cache), the best of 5 runs. 24 bytes an element: two reads and a write; the
/// write-allocate read of a that most caches add is not counted.
double streamTriadGBs()
{
    const size_t n = size_t(1) << 24;
    std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
    const double s = 3.0;
    const double seconds = bestOf(5, [&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n),
                          [&](const tbb::blocked_range<size_t>& r) {
                              for (size_t i = r.begin(); i != r.end(); ++i) a[i] = b[i] + s * c[i];
                          });
    });
    if (a[n / 2] != 7.0) return 0; // reads the result, so the loop cannot be dropped
    return 24.0 * double(n) / seconds / 1e9;
}

/// Bytes one PCG iteration must stream for @a n unknowns, the floor memory bandwidth sets on its
/// time. A model of what the code touches (a matrix-free or single-precision solver moves
/// less), not a measurement; 8-byte values, 4-byte indices.
/// - OpenVDB's CG: the 7-point product reads 7 entries a row (value and column) and the row's
///   size; 17 vector streams pass through the product's input and output, the two dot products,
///   the three axpys, and the l2 and max norms of the residual.
/// - The V-cycle's finest level, per row (each colour's passes count whole cache lines of the
///   vectors they gather from or scatter to): the red pre-sweep 22 (no matrix), the black
///   pre-sweep with its residuals 70, the red residuals 56, restriction 12, the correction 10,
///   each post-sweep 64 (six off-diagonal entries a row, 72 bytes, read once a pass).
///   A coarser level is the same less the finest level's gather and scatter (about 244), with
///   an eighth of the rows: x 1/7 in all.
double pcgBytesPerIteration(uint64_t n, bool multigrid)
{
    const double cg = 7 * (8 + 4) + 4 + 17 * 8;
    if (!multigrid) return double(n) * cg;
    const double finest = 22 + 70 + 56 + 12 + 10 + 2 * 64, coarser = 244;
    return double(n) * (cg + finest + coarser / 7.0);
}

Scene peerTank(int cells, int frames) { return parseScene(peerTankJson(cells, frames), "/"); }

/// Sums over the frames of one peer run.
/// One holder of memory at a run's end: its items (active voxels, particles) and bytes.
struct MemoryRow {
    std::string what, unit; ///< unit: what `items` counts
    double items = 0, bytes = 0;
};

/// What the state's grids and particles hold at the end of a run, and the copy of the markers
/// a frame's checkpoint holds while the next frame runs.
std::vector<MemoryRow> memoryRows(const SimState& s)
{
    std::vector<MemoryRow> rows;
    const auto grid = [&](const char* name, const openvdb::GridBase* g) {
        if (g) rows.push_back({name, "active voxels", double(g->activeVoxelCount()),
                               double(g->memUsage())});
    };
    grid("surface (level set)", s.surface.get());
    grid("velocity (MAC faces)", s.velocity.get());
    grid("pressure", s.pressure.get());
    grid("collider", s.collider.get());
    const auto particles = [&](const char* name, const ParticleSet& p) {
        if (!p.empty()) rows.push_back({name, "particles", double(p.size()),
                                        double(p.memoryBytes())});
    };
    particles("markers and bubbles", s.particles);
    particles("spray", s.spray);
    // The checkpoint's copy of the markers, as copyCheckpoint makes it (its grids are copies of
    // the rows above).
    const auto points = toPointsGrid(s.particles, *s.xform, "particles",
                                     [](ParticleKind) { return true; }, true);
    rows.push_back({"checkpoint copy: markers as points", "particles", double(s.particles.size()),
                    double(points->memUsage())});
    return rows;
}

struct PeerResult {
    double seconds = 0, substeps = 0, cgIterations = 0;
    std::vector<MemoryRow> memory; ///< at the run's end
    std::map<std::string, double> stage; ///< seconds by stage name
    /// % of the wall time spent in stage @a name.
    double share(const std::string& name) const
    {
        const auto it = stage.find(name);
        return it == stage.end() || seconds <= 0 ? 0.0 : 100.0 * it->second / seconds;
    }
};

PeerResult runPeer(int cells, int frames)
{
    Simulation sim(peerTank(cells, frames));
    PeerResult r;
    for (int f = 0; f < frames; ++f) {
        const FrameStats st = sim.advanceFrame();
        r.seconds += st.wallSeconds;
        r.substeps += st.substeps;
        r.cgIterations += st.pressureIterationsTotal;
        for (const auto& [name, sec] : st.stageSeconds) r.stage[name] += sec;
    }
    r.memory = memoryRows(sim.state());
    return r;
}

using PeerRuns = std::vector<std::pair<PeerCase, PeerResult>>;

/// Each peer run's share of wall time per stage, stages sorted by their summed share, at most
/// ten; "other" holds the remaining stages and the time outside any stage.
void peerStageSplit(Report& report, const PeerRuns& runs)
{
    std::map<std::string, double> total;
    for (const auto& [c, r] : runs)
        for (const auto& [name, sec] : r.stage) total[name] += r.share(name);
    std::vector<std::string> names;
    for (const auto& [name, sum] : total) names.push_back(name);
    std::stable_sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
        return total.at(a) > total.at(b);
    });
    if (names.size() > 10) names.resize(10);
    std::vector<std::string> columns{"scene"};
    for (const std::string& name : names) columns.push_back(name + " %");
    columns.push_back("other %");
    Table& t = report.table("Peer stage split: % of wall time per stage, all frames", columns);
    for (const auto& [c, r] : runs) {
        std::vector<Cell> row{c.name};
        double shown = 0;
        for (const std::string& name : names) {
            shown += r.share(name);
            row.push_back(num(r.share(name), "%.1f"));
        }
        row.push_back(num(100.0 - shown, "%.1f"));
        t.add(std::move(row));
    }
}

/// Where each peer run's memory is at its end: per grid and particle set, and the checkpoint's
/// copy; beside them @a idleMB, the resident set of this executable with no scene.
void peerMemory(Report& report, const PeerRuns& runs, double idleMB)
{
    Table& t = report.table("Peer memory at the run's end (MB, and bytes per active voxel or "
                            "particle); the executable with no scene holds " +
                                num(idleMB, "%.0f").text + " MB (its libraries)",
                            {"scene", "held by", "items", "MB", "bytes each"});
    for (const auto& [c, r] : runs)
        for (const MemoryRow& m : r.memory)
            t.add({c.name, m.what, Cell(num(m.items, "%.0f").text + " " + m.unit),
                   num(m.bytes / kBytesPerMB, "%.1f"),
                   num(m.bytes / std::max(1.0, m.items), "%.1f")});
}

void peerJson(Report& report, const PeerRuns& runs)
{
    nlohmann::json peer = nlohmann::json::object();
    for (const auto& [c, r] : runs) {
        nlohmann::json share = nlohmann::json::object();
        for (const auto& [name, sec] : r.stage) share[name] = r.share(name);
        peer[c.name] = {{"frames", c.frames},
                        {"seconds_per_frame", r.seconds / c.frames},
                        {"substeps_per_frame", r.substeps / c.frames},
                        {"cg_iterations_per_frame", r.cgIterations / c.frames},
                        {"stage_share", share}};
    }
    report.extra["peer"] = peer;
}

/// The peer cases in this process, stage by stage (the side-by-side table times them against
/// Mantaflow as whole processes).
void benchPeers(Report& report, const BenchOptions& options, double idleMB)
{
    std::vector<PeerCase> cases{kPeerCases[0]};
    if (options.quick) cases[0].frames = 8;
    else cases.push_back(kPeerCases[1]);
    std::string title = "Peer cases in this process: 1 m tank walled on all six sides, "
                        "0.25 x 0.5 x 1 m dam, 30 fps, default settings, the frames' wall time";
    if (options.quick) title += " (quick: peer64 only, its first 8 frames)";
    Table& t = report.table(title, {"scene", "frames", "s/frame", "substeps/frame",
                                    "s/substep", "CG iterations/frame"});
    PeerRuns runs;
    for (const PeerCase& c : cases) {
        report.progress(std::string(c.name) + ", " + std::to_string(c.frames) + " frames");
        const PeerResult r = runPeer(c.cells, c.frames);
        t.add({c.name, integer(c.frames), num(r.seconds / c.frames, "%.3f"),
               num(r.substeps / c.frames, "%.2f"),
               num(r.seconds / std::max(1.0, r.substeps), "%.3f"),
               num(r.cgIterations / c.frames, "%.0f")});
        runs.emplace_back(c, r);
    }
    peerStageSplit(report, runs);
    peerMemory(report, runs, idleMB);
    peerJson(report, runs);
}

void printBandwidth(Report& report, double bandwidthGBs)
{
    Table& t = report.table("Memory bandwidth (STREAM triad): a[i] = b[i] + s c[i] on 3 x 2^24 "
                            "doubles, TBB parallel_for, best of 5; 24 bytes/element, "
                            "write-allocate not counted",
                            {"threads", "GB/s"});
    t.add({integer(activeThreads()), num(bandwidthGBs, "%.2f")});
    report.extra["bandwidth_gb_s"] = bandwidthGBs;
}

/// A small slab, the kind of shot whose serial part shows: a 0.3 x 0.4 m dam break in a
/// 1.2 x 0.6 m tank 8 cells deep, 1 cm cells (120 x 60 x 8), particle level set on.
std::string smallSlabJson(int frames)
{
    char text[600];
    std::snprintf(text, sizeof(text), R"({ "name": "bench_slab",
        "domain": { "min": [0,0,0], "max": [1.2,0.6,0.08], "voxel_size": 0.01 },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.3,0.4,0.08] } ] } })",
                  frames);
    return text;
}

/// Seconds per frame of @a json's first @a frames with TBB held to @a threads for the run.
double secondsPerFrame(const std::string& json, int frames, size_t threads)
{
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    Simulation sim(parseScene(json, "/"));
    double seconds = 0;
    for (int f = 0; f < frames; ++f) seconds += sim.advanceFrame().wallSeconds;
    return seconds / frames;
}

void benchThreadScaling(Report& report, const BenchOptions& options)
{
    const size_t all = activeThreads(); // all cores, or --threads
    struct Case {
        std::string name, json;
        int frames;
    };
    const int peerCells = options.quick ? 64 : 128, slabFrames = options.quick ? 20 : 50;
    const std::vector<Case> cases{
        {"peer" + std::to_string(peerCells) + ", first 4 frames", peerTankJson(peerCells, 4), 4},
        {"small slab (120 x 60 x 8 cells), " + std::to_string(slabFrames) + " frames",
         smallSlabJson(slabFrames), slabFrames}};
    Table& t = report.table(
        "Thread scaling: 1 thread against " + std::to_string(all) +
            ", two runs each, alternating; the serial fraction f from Amdahl's law, "
            "speed-up = 1 / (f + (1 - f) / threads)",
        {"scene", "threads", "s/frame (the faster run)", "runs", "speed-up", "serial fraction"});
    for (const Case& c : cases) {
        // A shared machine's slow spells stretch a run by a third (one bench read 1.58x, the
        // next 2.37x): alternate the two and keep each one's faster run, the least disturbed.
        double runs[2][2];
        for (int round = 0; round < 2; ++round)
            for (int k = 0; k < 2; ++k) {
                const size_t threads = k == 0 ? 1 : all;
                report.progress("thread scaling, " + c.name + ", " + std::to_string(threads) +
                                " thread" + (threads > 1 ? "s" : "") + ", run " +
                                std::to_string(round + 1));
                runs[k][round] = secondsPerFrame(c.json, c.frames, threads);
            }
        const double one = std::min(runs[0][0], runs[0][1]);
        for (int k = 0; k < 2; ++k) {
            const double best = std::min(runs[k][0], runs[k][1]);
            const double speedUp = one / best, p = double(k == 0 ? 1 : all);
            char both[64];
            std::snprintf(both, sizeof both, "%.3f, %.3f", runs[k][0], runs[k][1]);
            t.add({c.name, integer(k == 0 ? 1 : all), num(best, "%.3f"), Cell(both),
                   num(speedUp, "%.2f"),
                   k == 0 || p < 2 ? Cell("")
                                   : num(std::max(0.0, (p / speedUp - 1) / (p - 1)), "%.2f")});
        }
    }
}

std::vector<int> damSizes(const BenchOptions& options)
{
    if (options.quick) return {64};
    return {64, 128};
}

/// The dam break with and without the particle level set, and the particles' throughput.
void benchDamBreak(Report& report, const BenchOptions& options)
{
    const int frames = 6;
    Table& t = report.table("Dam break (default scene geometry), " + std::to_string(frames) +
                                " frames at 24 fps, wall time",
                            {"cells across", "level set", "s/frame", "state MB",
                             "grid bytes / active voxel", "advect %", "forces %", "project %",
                             "extrapolate %", "particle level set %"});
    std::vector<std::pair<int, DamResult>> withPls;
    for (int n : damSizes(options))
        for (bool pls : {false, true}) {
            report.progress("dam break " + std::to_string(n) + (pls ? " particle" : " plain"));
            const DamResult r = runDam(n, 1.0, frames, pls);
            auto share = [&](const char* s) {
                return r.stageShare.count(s) ? r.stageShare.at(s) : 0.0;
            };
            // The grids' bytes (the state less its particles) per level-set and velocity
            // active voxel: what the sparse trees cost, their pressure and topology included.
            const double gridBytes = r.stateMB * kBytesPerMB - r.particleBytes;
            t.add({integer(n), pls ? "particle" : "plain", num(r.secondsPerFrame, "%.3f"),
                   num(r.stateMB, "%.1f"),
                   num(gridBytes / double(std::max<uint64_t>(1, r.liquidVoxels)), "%.0f"),
                   num(share("advect"), "%.0f"),
                   num(share("applyForces"), "%.0f"), num(share("project"), "%.0f"),
                   num(share("extrapolate"), "%.0f"),
                   num(share("advectParticles") + share("correctLevelSet"), "%.0f")});
            if (pls) withPls.emplace_back(n, r);
        }

    Table& p = report.table("Particle level set throughput (the dam breaks above)",
                            {"cells across", "particles", "particles/s (advected + corrected)",
                             "bytes/particle", "leaf sort ms", "PointIndexGrid build ms"});
    for (const auto& [n, r] : withPls)
        p.add({integer(n), integer(r.markers),
               num(r.markerSubsteps / std::max(1e-9, r.plsSeconds), "%.3g"),
               num(r.particleBytes / double(std::max<uint64_t>(1, r.markers)), "%.1f"),
               num(1e3 * r.sortSeconds, "%.1f"), num(1e3 * r.indexGridSeconds, "%.1f")});
}

void benchSparseBox(Report& report)
{
    const int frames = 6;
    Table& t = report.table("Sparse scaling: the same water in a domain of 8x and 64x the box "
                            "volume (64 cells across the tight box; 2.83x and 8x longer and "
                            "taller)",
                            {"domain", "s/frame", "state MB", "active voxels", "time ratio",
                             "memory ratio"});
    // Run all after the tables above so none pays the process's warm-up.
    report.progress("sparse scaling, tight, 8x and 64x volume");
    const DamResult tight = runDam(64, 1.0, frames);
    for (const auto& [name, scale] : {std::pair<const char*, double>{"tight", 1.0},
                                      {"8x volume", std::sqrt(8.0)},
                                      {"64x volume", 8.0}}) {
        const DamResult r = scale == 1.0 ? tight : runDam(64, scale, frames);
        t.add({name, num(r.secondsPerFrame, "%.3f"), num(r.stateMB, "%.1f"),
               integer(r.liquidVoxels), num(r.secondsPerFrame / tight.secondsPerFrame, "%.2f"),
               num(r.stateMB / tight.stateMB, "%.2f")});
    }
}

struct ColumnRuns {
    int frames = 0;
    ChildRun tank, huge;
};

/// The same column in a tight tank and in a huge, empty domain (1.2e10 cells in its box), each
/// `spindrift run` in a child process.
ColumnRuns runColumns(const BenchOptions& options, const Report& report)
{
    ColumnRuns r;
    r.frames = options.quick ? 5 : 12;
    report.progress("column in a tank and in a huge domain (child processes)");
    r.tank = runInChild(cornerColumnScene("0.6,0.6,0.3", r.frames));
    r.huge = runInChild(cornerColumnScene("40,30,10", r.frames));
    return r;
}

double usPerVoxelSubstep(const ChildRun& r, int frames)
{
    return 1e6 * r.secondsPerFrame * frames / std::max(1, r.substeps) /
           double(std::max<uint64_t>(1, r.voxels));
}

/// Until frame 5 the water is the same in both; after it the tight tank's walls stop the
/// spreading sheet, the huge domain's do not, so the huge run carries more liquid voxels:
/// compare per voxel too.
void printColumns(Report& report, const ColumnRuns& c)
{
    Table& t = report.table("Sparse scaling: a 0.1 x 0.2 x 0.1 m column at 1 cm, particle level "
                            "set, " + std::to_string(c.frames) + " frames, in a 0.6 x 0.6 x "
                            "0.3 m tank and a 40 x 30 x 10 m domain",
                            {"domain", "s/frame", "peak MB", "substeps", "active voxels",
                             "us / voxel / substep"});
    for (const auto& [name, r] : {std::pair<const char*, const ChildRun&>{"0.6 x 0.6 x 0.3 m",
                                                                          c.tank},
                                  {"40 x 30 x 10 m", c.huge}}) {
        if (!r.ok) {
            t.add({name, "failed", "", "", "", ""});
            continue;
        }
        t.add({name, num(r.secondsPerFrame, "%.3f"), num(r.peakMB, "%.0f"), integer(r.substeps),
               integer(r.voxels), num(usPerVoxelSubstep(r, c.frames), "%.2f")});
    }
    if (c.tank.ok && c.huge.ok)
        t.add({"ratio", num(c.huge.secondsPerFrame / c.tank.secondsPerFrame, "%.2f"),
               num(c.huge.peakMB / c.tank.peakMB, "%.2f"), "",
               num(double(c.huge.voxels) / double(c.tank.voxels), "%.2f"),
               num(usPerVoxelSubstep(c.huge, c.frames) / usPerVoxelSubstep(c.tank, c.frames),
                   "%.2f")});
}

/// CG cost per preconditioner, against the floor the machine's bandwidth sets per iteration.
void benchCg(Report& report, const BenchOptions& options, double bandwidthGBs)
{
    Table& t = report.table("Pressure CG to 1e-6 relative residual (|r|inf/|b|inf), liquid "
                            "cube, open top, the faster of two warm solves",
                            {"liquid cells", "preconditioner", "iterations", "solve s", "setup s",
                             "ns / iteration / cell", "bytes/iteration floor", "STREAM GB/s",
                             "x floor (iterations)", "x floor (setup included)"});
    std::vector<int> cubes{64};
    if (!options.quick) cubes.insert(cubes.end(), {128, 256});
    for (int n : cubes)
        for (const char* pc : {"mg", "ic", "jacobi"}) {
            if (n > 128 && std::string(pc) != "mg") continue;  // minutes each: mg only
            report.progress("CG " + std::to_string(n) + "^3 " + pc);
            // The second and third frames' solves, the faster kept (as STREAM keeps its
            // fastest run): the first pays for fresh memory (page faults, a third of the
            // multigrid's setup at 64^3), which a running simulation does not.
            Simulation sim(liquidCube(n, pc, 3));
            sim.advanceFrame();
            const auto perIteration = [](const FrameStats& f) {
                return (f.pressureSolveSeconds - f.pressureSetupSeconds) /
                       std::max(1, f.pressureIterationsTotal);
            };
            const FrameStats second = sim.advanceFrame();
            const FrameStats third = sim.advanceFrame();
            const FrameStats& st = perIteration(third) < perIteration(second) ? third : second;
            const uint64_t cells = std::max<uint64_t>(1, st.pressureUnknowns);
            const int its = std::max(1, st.pressureIterationsTotal);
            // The iterations alone, and with the preconditioner's setup spread over them.
            const double perIt = (st.pressureSolveSeconds - st.pressureSetupSeconds) / its;
            const double perItSetup = st.pressureSolveSeconds / its;
            const double bytes =
                pcgBytesPerIteration(st.pressureUnknowns, std::string(pc) == "mg");
            // The bandwidth again beside the solve, the faster reading kept: a shared
            // machine's bandwidth swings within minutes (one bench's first reading was 49
            // GB/s, which put Jacobi under its floor), and the faster one is the stricter floor.
            const double gbs = std::max(bandwidthGBs, streamTriadGBs());
            const double floorSeconds = gbs > 0 ? bytes / (gbs * 1e9) : 0.0;
            t.add({std::to_string(st.pressureUnknowns) + " (" + std::to_string(n) + "^3)", pc,
                   integer(uint64_t(st.pressureIterationsTotal)),
                   num(st.pressureSolveSeconds, "%.2f"), num(st.pressureSetupSeconds, "%.3f"),
                   num(perIt / double(cells) * 1e9, "%.1f"), num(bytes, "%.3g"),
                   num(gbs, "%.1f"), floorSeconds > 0 ? num(perIt / floorSeconds, "%.1f") : Cell(""),
                   floorSeconds > 0 ? num(perItSetup / floorSeconds, "%.1f") : Cell("")});
        }
}

/// The dam break's splash two-way coupled against the same run with spray off: the front hits
/// the far wall near frame 12, so 16 frames.
void benchSplash(Report& report, const BenchOptions& options)
{
    const int frames = 16;
    Table& t = report.table("Two-way coupled splash: the dam break above, " +
                                std::to_string(frames) +
                                " frames, spray \"two_way\" against \"off\"",
                            {"cells across", "spray", "s/frame", "spray particles (max)",
                             "advect %", "particle level set %", "project %", "SPH stages %",
                             "share spray adds"});
    for (int n : damSizes(options)) {
        report.progress("splash " + std::to_string(n) + ", off and two_way");
        const DamResult off = runDam(n, 1.0, frames, true, "off");
        const DamResult two = runDam(n, 1.0, frames, true, "two_way");
        for (const DamResult* r : {&off, &two}) {
            auto share = [&](const char* k) {
                return r->stageShare.count(k) ? r->stageShare.at(k) : 0.0;
            };
            const double sph = share("sphMove") + share("sphWeights") + share("sphRasterise") +
                               share("sphGather") + share("convertSpray") + share("foam");
            t.add({integer(n), r == &off ? "off" : "two_way", num(r->secondsPerFrame, "%.3f"),
                   integer(r->spray), num(share("advect"), "%.0f"),
                   num(share("advectParticles") + share("correctLevelSet"), "%.0f"),
                   num(share("project") + share("coupledProject"), "%.0f"), num(sph, "%.0f"),
                   r == &off ? Cell("")
                             : num(100.0 * (two.secondsPerFrame / off.secondsPerFrame - 1),
                                   "%.0f %%")});
        }
    }
}

/// Deep water: what one frame of a sea patch costs against its depth, whole and with
/// liquid.active_depth (a band of 0.25 m, half the wavelength, under the level).
void benchDeepWater(Report& report, const BenchOptions& options)
{
    Table& t = report.table("Deep water: a 1 x 1 m patch of sea (2.5 cm cells, 0.5 m waves), one "
                            "frame, per m^2 of surface",
                            {"depth m", "active_depth m", "level-set voxels / m^2",
                             "velocity faces / m^2", "pressure unknowns / m^2", "s/frame",
                             "state MB"});
    std::vector<double> depths{0.5, 1.0, 2.0};
    if (!options.quick) depths.push_back(4.0);
    for (double active : {0.0, 0.25})
        for (double depth : depths) {
            report.progress("deep water " + num(depth, "%.1f").text + " m" +
                            (active > 0 ? ", active 0.25 m" : ""));
            Simulation sim(seaPatch(depth, active));
            const FrameStats st = sim.advanceFrame();
            t.add({num(depth, "%.1f"), active > 0 ? "0.25" : "whole", integer(st.liquidVoxels),
                   integer(st.velocityVoxels), integer(st.pressureUnknowns),
                   num(st.wallSeconds, "%.3f"), num(stateMemoryMB(sim.state()), "%.0f")});
        }
}

/// The paper's Fig. 6 ocean ran on a 560 x 120 x 320 grid at 30 s to 3 min a frame on four
/// Opteron machines: ocean_lighthouse (two-way spray, mist) refined to the same cell count in
/// its box, a few frames in a child process.
/// Boundary layers: what relaxing the sea's sides costs a frame, per m^2 of the layers' band.
void benchBoundaryLayers(Report& report)
{
    Table& t = report.table("Boundary layers: the 1 m deep patch with active_depth 0.25 m, one "
                            "frame, layers on all four sides; last row: the window following a "
                            "target at 2 m/s",
                            {"layer width m", "layer area m^2", "s/frame", "boundaryLayer s",
                             "boundaryLayer s / m^2 of layer", "followWindow s", "state MB"});
    struct Case {
        double width;
        bool follow;
    };
    for (const Case c : {Case{0.0, false}, Case{0.125, false}, Case{0.25, false}, Case{0.25, true}}) {
        const double width = c.width;
        report.progress("boundary layers " + num(width, "%.3f").text + " m" +
                        (c.follow ? ", following" : ""));
        Scene scene = layeredSeaPatch(width);
        // 2 m/s along x: two cells of 2.5 cm about every other substep.
        if (c.follow) scene.domain.follow.translate = {{0, 0, 0, 0}, {1, 2, 0, 0}};
        Simulation sim(scene);
        const FrameStats st = sim.advanceFrame();
        double layer = 0, follow = 0;
        for (const auto& [stage, seconds] : st.stageSeconds) {
            if (stage == "boundaryLayer") layer = seconds;
            if (stage == "followWindow") follow = seconds;
        }
        const double area = 1.0 - (1.0 - 2 * width) * (1.0 - 2 * width);
        t.add({num(width, "%.3f"), num(area, "%.2f"), num(st.wallSeconds, "%.3f"),
               num(layer, "%.4f"), width > 0 ? num(layer / area, "%.4f") : Cell(""),
               c.follow ? num(follow, "%.4f") : Cell(""),
               num(stateMemoryMB(sim.state()), "%.0f")});
    }
}

/// output.far_field around the layered patch's 1 m^2 window: building `ocean` (the frame's sea
/// as a narrow band over the window grown by the extent) and `window_mask`, as every frame's
/// writer does. Best of three.
void benchFarField(Report& report)
{
    Table& t = report.table("Far field: the sea around the 1 m^2 patch (layers 0.25 m), one frame's "
                            "ocean and window_mask",
                            {"sea", "extent m", "voxel m", "area m^2", "ocean voxels",
                             "ocean s", "ocean s / 1000 m^2", "window_mask s", "MB"});
    struct Case {
        const char* sea;
        double extent, voxel;
    };
    const std::string jonswap = R"({ "type": "spectrum", "wind_speed": 8, "fetch": 20000,
        "significant_height": 0.3, "patch_size": 40, "resolution": 128, "chop": 0.5 })";
    for (const Case& c : {Case{"linear", 5, 0.05}, Case{"linear", 20, 0.1},
                          Case{"jonswap", 20, 0.1}}) {
        report.progress(std::string("far field ") + c.sea + " " + num(c.extent, "%.0f").text + " m");
        Scene scene = layeredSeaPatch(0.25);
        if (std::string(c.sea) == "jonswap") {
            const std::string text = R"({ "domain": { "min": [0,0,0], "max": [1,1.2,1], "voxel_size": 0.025 },
                "liquid": { "initial": [ { "type": "ocean", "level": 1, "waves": [)" + jonswap +
                                     "] } ] } }";
            scene.liquid.initial = parseScene(text, "/").liquid.initial;
        }
        scene.output.farField.extent = c.extent;
        scene.output.farField.voxelSize = c.voxel;
        const Window window{scene.domain.min, scene.domain.max};
        double oceanS = 1e30, maskS = 1e30;
        openvdb::FloatGrid::Ptr ocean, mask;
        for (int rep = 0; rep < 3; ++rep) {
            auto t0 = std::chrono::steady_clock::now();
            ocean = farFieldOcean(scene, window, 0.5);
            auto t1 = std::chrono::steady_clock::now();
            mask = windowMask(scene, window);
            auto t2 = std::chrono::steady_clock::now();
            oceanS = std::min(oceanS, std::chrono::duration<double>(t1 - t0).count());
            maskS = std::min(maskS, std::chrono::duration<double>(t2 - t1).count());
        }
        const double area = (1 + 2 * c.extent) * (1 + 2 * c.extent);
        t.add({c.sea, num(c.extent, "%.0f"), num(c.voxel, "%.2f"), num(area, "%.0f"),
               integer(ocean->activeVoxelCount()), num(oceanS, "%.3f"),
               num(1000 * oceanS / area, "%.4f"), num(maskS, "%.4f"),
               num(double(ocean->memUsage() + mask->memUsage()) / 1048576.0, "%.1f")});
    }
}

void benchPaperScale(Report& report, const BenchOptions& options)
{
    const int frames = 2;
    const double paperCells = 560.0 * 120.0 * 320.0;
    const std::string path = options.scenesDir + "/ocean_lighthouse.json";
    Table& t = report.table("Paper scale: scenes/ocean_lighthouse.json at the Fig. 6 grid's " +
                                std::string("cell count (560 x 120 x 320 = 21.5 M), two-way ") +
                                "spray, first " + std::to_string(frames) + " frames",
                            {"grid", "cells in the box", "s/frame", "substeps/frame",
                             "active voxels", "peak MB", "target s/frame"});
    Scene scene;
    try {
        scene = loadScene(path);
    } catch (const std::exception& e) {
        t.add({"not run", e.what(), "", "", "", "", "180"});
        return;
    }
    const std::array<double, 3> size{scene.domain.max[0] - scene.domain.min[0],
                                     scene.domain.max[1] - scene.domain.min[1],
                                     scene.domain.max[2] - scene.domain.min[2]};
    const double cells0 = size[0] * size[1] * size[2] / std::pow(scene.domain.voxelSize, 3);
    const double scale = std::cbrt(paperCells / cells0);
    const double dx = scene.domain.voxelSize / scale;
    char grid[80];
    std::snprintf(grid, sizeof(grid), "%.0f x %.0f x %.0f", size[0] / dx, size[1] / dx,
                  size[2] / dx);
    report.progress("paper scale: ocean_lighthouse at " + std::string(grid) + " (child process)");
    TempDir dir;
    char scaleText[32];
    std::snprintf(scaleText, sizeof(scaleText), "%.6f", scale);
    const ChildRun r =
        dir.path.empty()
            ? ChildRun{}
            : runSceneInChild(path, {"--resolution-scale", scaleText, "--frames",
                                     std::to_string(frames), "--max-cells", "1e9"},
                              dir.path);
    if (!r.ok) {
        t.add({grid, num(size[0] * size[1] * size[2] / (dx * dx * dx), "%.3g"), "failed", "", "",
               "", "180"});
        return;
    }
    t.add({grid, num(size[0] * size[1] * size[2] / (dx * dx * dx), "%.3g"),
           num(r.secondsPerFrame, "%.1f"), num(double(r.substeps) / frames, "%.1f"),
           integer(r.voxels), num(r.peakMB, "%.0f"), "180"});
}

/// Diffuse SPH last: its blocks are the run's largest allocations, and a child process spawned
/// after them would report the parent's peak memory as its own.
void benchSph(Report& report, const BenchOptions& options)
{
    Table& t = report.table("Diffuse SPH: one substep, a block at 8 particles per cell (2 cm "
                            "cells), no grid stages",
                            {"particles", "tank", "particles/s", "s/substep", "weights s",
                             "rasterise s", "solve s", "gather s", "move s", "bytes/particle"});
    std::vector<std::pair<int, double>> cases{{50, 1.0}, {50, 2.0}};
    if (!options.quick) cases.push_back({80, 1.0});
    for (const auto& [n, scale] : cases) {
        report.progress("SPH block " + std::to_string(n) + (scale > 1 ? ", 8x volume" : ""));
        const SphBench r = runSph(n, scale);
        auto st = [&](const char* k) { return r.stage.count(k) ? r.stage.at(k) : 0.0; };
        Cell particles = num(double(r.particles) / 1e6, "%.2fM");
        particles.value = uint64_t(r.particles);
        t.add({particles, scale > 1 ? "8x volume" : "tight",
               num(double(r.particles) / std::max(1e-9, r.secondsPerSubstep), "%.3g"),
               num(r.secondsPerSubstep, "%.3f"), num(st("sphWeights"), "%.3f"),
               num(st("sphRasterise"), "%.3f"), num(st("sphSolve"), "%.3f"),
               num(st("sphGather"), "%.3f"), num(st("sphMove"), "%.3f"),
               num(r.bytesPerParticle, "%.0f")});
    }
}

} // namespace

int runBenchmarks(const BenchOptions& options, std::FILE* out)
{
    Report report(out, options.json);
    // The child runs first, while this process is small: exec keeps the parent's high-water
    // mark in a spawned child's ru_maxrss, so later children would report our peak.
    if (options.peersOnly) {
        benchSideBySide(report, options);
        report.finish();
        return 0;
    }
    // First of all: a child's peak counts ours at its spawn.
    const double idleMB = bench::runProcess({"/proc/self/exe", "--version"}).peakMB;
    benchSideBySide(report, options);
    const ColumnRuns column = runColumns(options, report);
    // Also starts TBB's workers, so the first peer run does not pay for it.
    report.progress("STREAM triad");
    const double bandwidthGBs = streamTriadGBs();

    benchPeers(report, options, idleMB);
    printBandwidth(report, bandwidthGBs);
    benchThreadScaling(report, options);
    benchDamBreak(report, options);
    benchSparseBox(report);
    printColumns(report, column);
    benchCg(report, options, bandwidthGBs);
    benchSplash(report, options);
    benchDeepWater(report, options);
    benchBoundaryLayers(report);
    benchFarField(report);
    benchSph(report, options);
    if (options.full) benchPaperScale(report, options);
    report.finish();
    return 0;
}

} // namespace spindrift
