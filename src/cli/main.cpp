// SPDX-License-Identifier: Apache-2.0
/// @file main.cpp
/// @brief The `spindrift` command line: run, check, spray, render, export, bench, verify.
///
/// Exit codes: 0 success, 2 bad input (scene, files, flags), 1 a failure during the run,
/// 130 interrupted (the frame in progress is discarded; finished frames stay intact).
#include "Progress.h"

#include <spindrift/Bench.h>
#include <spindrift/Estimate.h>
#include <spindrift/Export.h>
#include <spindrift/Render.h>
#include <spindrift/Run.h>
#include <spindrift/SprayPost.h>
#include <spindrift/Stress.h>
#include <spindrift/Sweep.h>
#include <spindrift/Verify.h>
#include <spindrift/Version.h>

#include <CLI/CLI.hpp>

#include <malloc.h>
#include <unistd.h>
#include <tbb/global_control.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

namespace fs = std::filesystem;
using namespace spindrift;

namespace {

enum Exit { kOk = 0, kFailure = 1, kBadInput = 2, kInterrupted = 130 };

std::atomic<bool> gInterrupt{false};
extern "C" void onSignal(int) { gInterrupt.store(true); }

/// The default scene: a dam break striking a block, two-way coupled spray and foam, previews.
constexpr const char* kDefaultScene = "dam_break_spray.json";

/// The default scene from $SPINDRIFT_SCENES, the source tree's scenes/, or ../scenes or
/// ../share/spindrift/scenes beside the binary (an installed tree).
std::string defaultScenePath(const char* argv0)
{
    std::vector<fs::path> dirs;
    if (const char* env = std::getenv("SPINDRIFT_SCENES")) dirs.emplace_back(env);
    dirs.emplace_back(SPINDRIFT_SCENES_DIR);
    std::error_code ec;
    const fs::path exe = fs::canonical("/proc/self/exe", ec);
    if (!ec) {
        dirs.push_back(exe.parent_path().parent_path() / "scenes");
        dirs.push_back(exe.parent_path().parent_path() / "share" / "spindrift" / "scenes");
    }
    (void)argv0;
    for (const auto& d : dirs)
        if (fs::is_regular_file(d / kDefaultScene)) return (d / kDefaultScene).string();
    throw InputError(std::string("no scene given and the default scene scenes/") + kDefaultScene +
                     " was not found");
}

void printEstimate(const Scene& scene, const CellEstimate& e)
{
    std::printf("cells: domain %.0f (%g x %g x %g m at %g m), active estimate %.0f "
                "(liquid %.0f, bands %.0f, colliders %.0f)\n",
                e.domainCells, scene.domain.max[0] - scene.domain.min[0],
                scene.domain.max[1] - scene.domain.min[1], scene.domain.max[2] - scene.domain.min[2],
                scene.domain.voxelSize, e.activeCells(), e.liquidCells, e.bandCells,
                e.colliderCells);
    if (scene.spray.enabled())
        std::printf("SPH particles: at most %.0f (their kernels reach about %.0f cells)\n",
                    e.sphParticles, e.sphCells);
    std::printf("memory estimate: %.0f MB\n", e.memoryMB);
}

/// Run one verb's body and map what it throws to the exit codes every verb shares: an
/// interrupt 130, bad input 2 (one line naming the field or file), any other failure 1.
template<typename Fn>
int runGuarded(const char* verb, Fn&& body)
{
    try {
        return body();
    } catch (const Interrupted&) {
        std::fprintf(stderr, "spindrift: interrupted; finished frames are intact\n");
        return kInterrupted;
    } catch (const InputError& e) {
        std::fprintf(stderr, "spindrift: %s\n", e.what());
        return kBadInput;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "spindrift: %s failed: %s\n", verb, e.what());
        return kFailure;
    }
}

/// Keep freed memory in the process for the next substep instead of handing it back to the
/// kernel. Each substep frees and reallocates much the same buffers (the pressure system, the
/// markers' sort, the advected grids), and glibc by default serves the large ones with mmap,
/// returns them on free and trims the heap's top, so every substep faulted them in afresh,
/// page by page: 440,000 faults in peer128's first six frames, 2.3 s of system time (a fault
/// costs 5-9 us on the virtual machines we measure on). With neither, 160,000 (the growth to
/// the peak) and 14 % less wall time; the peak resident set is about 12 % higher.
void keepFreedMemory()
{
#ifdef __GLIBC__
    mallopt(M_MMAP_MAX, 0);                // every block from the heap, reused after free
    mallopt(M_TRIM_THRESHOLD, 0x7fffffff); // and the heap's top kept
#endif
}

/// Back the heap with transparent huge pages. A fault costs 5-9 us on the VMs here whatever
/// its size, and a 2 MB page also spares the TLB the misses of the solver's gathers (256^3
/// MG-PCG iteration -8 %). glibc reads glibc.malloc.hugetlb only at startup, from
/// GLIBC_TUNABLES, so the CLI runs itself again once with it appended. A tunable already
/// naming it (glibc.malloc.hugetlb=0 opts out), a kernel without THP, or a failed exec leave
/// the process as it is.
void useHugePages(char** argv)
{
#ifdef __GLIBC__
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    std::string value = tunables ? tunables : "";
    if (value.find("glibc.malloc.hugetlb") != std::string::npos) return;
    std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string modes;
    std::getline(thp, modes);
    if (modes.find("[always]") == std::string::npos && modes.find("[madvise]") == std::string::npos)
        return;
    value += std::string(value.empty() ? "" : ":") + "glibc.malloc.hugetlb=1";
    if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
    std::error_code ec;
    const std::string exe = fs::read_symlink("/proc/self/exe", ec).string();
    if (ec) return;
    execv(exe.c_str(), argv); // the real path, so ps and top name the process spindrift
    // Still here: the exec failed. Go on with the small pages (children inherit the tunable).
#endif
}

} // namespace

int main(int argc, char** argv)
{
    useHugePages(argv);
    keepFreedMemory();
    CLI::App app{"Spindrift: a sparse OpenVDB particle-level-set liquid solver"};
    app.set_version_flag("--version", std::string("spindrift ") + version());
    app.require_subcommand(1);

    std::string scenePath, outDir;
    int frames = 0, threads = 0;
    bool resume = false;
    double maxCells = kDefaultMaxCells, maxMemory = 0;

    CLI::App* run = app.add_subcommand("run", "Simulate a scene and write its VDB cache");
    run->add_option("scene", scenePath, "Scene file (default: scenes/dam_break_spray.json)");
    run->add_option("--out", outDir, "Cache folder (default: the scene's output.dir)");
    run->add_option("--frames", frames, "Frames to simulate (default: the scene's time.frames); the cache holds frame 1 (the start) to N + 1")
        ->check(CLI::PositiveNumber);
    run->add_option("--threads", threads, "Worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);
    run->add_flag("--resume", resume, "Continue from the last complete frame in the cache folder");
    double resolutionScale = 1.0;
    run->add_option("--resolution-scale", resolutionScale,
                    "Cells per metre times this (2: voxel_size halved, 8x the cells)")
        ->check(CLI::PositiveNumber);

    bool quick = false, benchJson = false;
    CLI::App* bench = app.add_subcommand("bench", "Measure seconds per frame against a peer, "
                                                  "bandwidth, sparse scaling and CG cost; prints "
                                                  "tables");
    bench->add_flag("--quick", quick, "Only the 64-cell cases");
    bench->add_flag("--json", benchJson, "Print the tables as one JSON object on stdout");
    bool benchFull = false;
    bench->add_flag("--full", benchFull,
                    "Also the paper-scale ocean: ocean_lighthouse at the paper's 560 x 120 x 320 "
                    "cells, two-way spray, 2 frames (about an hour)");
    bool benchPeers = false;
    bench->add_flag("--peers", benchPeers,
                    "Only the side-by-side table: the peer tank at 64, 128 and 256 cells, whole "
                    "processes, with Mantaflow in turn when MANTA names its executable");
    bench->add_option("--threads", threads, "Worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);

    VerifyOptions verifyOptions;
    std::string method = "pls";
    bool json = false;
    CLI::App* verify = app.add_subcommand(
        "verify", "Kinematic interface tests: zalesak (rigid rotation) or deformation (Enright)");
    verify->add_option("case", verifyOptions.caseName, "zalesak | deformation")
        ->required()
        ->check(CLI::IsMember({"zalesak", "deformation"}));
    verify->add_option("--resolution", verifyOptions.resolution, "Cells across the domain")
        ->check(CLI::Range(8, 1024));
    verify->add_option("--out", verifyOptions.outDir, "Folder for initial.vdb and final.vdb");
    verify->add_option("--method", method, "pls (particle level set) | ls (plain level set)")
        ->check(CLI::IsMember({"pls", "ls"}));
    verify->add_option("--particles-per-cell", verifyOptions.particlesPerCell, "Markers per cell")
        ->check(CLI::PositiveNumber);
    verify->add_option("--reseed-steps", verifyOptions.reseedSteps,
                       "Reseed the markers every N steps (0 = never)")
        ->check(CLI::NonNegativeNumber);
    verify->add_flag("--json", json, "Print the result as JSON");
    verify->add_option("--threads", threads, "Worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);

    // sweep: its own --threads (applied in each rung's child), so the parent never sets up TBB.
    SweepOptions sweepOptions;
    std::string sweepResolutions, sweepParam;
    std::vector<std::string> sweepSet;
    bool sweepJson = false;
    CLI::App* sweep = app.add_subcommand(
        "sweep", "Run a validation case over a ladder of resolutions (and of one setting): "
                 "errors against a reference, wall time, memory, convergence order; csv, json, plot");
    sweep->add_option("case", sweepOptions.caseName,
                      "zalesak | deformation | hydrostatic | standing_wave | dam_break | "
                      "splash_volume | sheet_volume | sph_targeting")
        ->required();
    sweep->add_option("--resolutions", sweepResolutions,
                      "N,N,...: the resolution ladder (default: the case's, see README)");
    sweep->add_option("--param", sweepParam,
                      "key=v1,v2,...: a scene key by its JSON path and the values to sweep");
    sweep->add_option("--set", sweepSet,
                      "key=value: a scene key held fixed on every rung (repeatable)");
    sweep->add_option("--out", sweepOptions.outDir,
                      "Folder for sweep.csv, sweep.json, sweep.png (default out/sweep/<case>)");
    sweep->add_flag("--json", sweepJson, "Print sweep.json on stdout instead of the table");
    sweep->add_option("--threads", sweepOptions.threads,
                      "Worker threads of each run (default: all cores)")
        ->check(CLI::PositiveNumber);

    StressOptions stressOptions;
    CLI::App* stress = app.add_subcommand(
        "stress", "Run scenes built to break solvers, each as `spindrift run` in its own process; "
                  "prints a table (exit 1 if a case fails)");
    stress->add_option("--out", stressOptions.outDir, "Folder for the cases (default out/stress)");
    stress->add_flag("--quick", stressOptions.quick, "The fast subset (CI)");
    stress->add_option("--case", stressOptions.only, "Run only these cases (repeatable)");
    stress->add_option("--threads", stressOptions.threads,
                       "Worker threads of each run (default: all cores)")
        ->check(CLI::PositiveNumber);
    stress->add_option("--timeout", stressOptions.timeoutSeconds,
                       "Seconds after which a run counts as hung (900)")
        ->check(CLI::PositiveNumber);

    std::string cacheDir;
    CLI::App* spray = app.add_subcommand(
        "spray", "Add one-way SPH spray to a finished cache (reads surface and vel_mac or vel)");
    spray->add_option("cache", cacheDir, "Cache folder with <name>.####.vdb")->required();
    spray->add_option("scene", scenePath, "Scene file the cache was made with")->required();
    spray->add_option("--out", outDir, "Folder for <name>_spray.####.vdb (default: the cache)");
    spray->add_option("--threads", threads, "Worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);

    RenderOptions renderOptions;
    std::string cameraText, frameRange;
    CLI::App* render = app.add_subcommand(
        "render", "Ray trace a cache's frames to PNGs (surface and points) and a contact sheet");
    render->add_option("cache", renderOptions.cacheDir, "Cache folder with <name>.####.vdb")
        ->required();
    render->add_option("--out", renderOptions.outDir,
                       "Folder for the PNGs (default: CACHE/render)");
    render->add_option("--camera", cameraText,
                       "ex,ey,ez,tx,ty,tz[,fov]: eye, target (m) and horizontal field of view "
                       "(degrees, default 40); default: framed on the run's liquid");
    render->add_option("--frames", frameRange, "A-B: the frames to render (default: all)");
    render->add_option("--width", renderOptions.width, "Image width in pixels (960)")
        ->check(CLI::Range(16, 16384));
    render->add_option("--height", renderOptions.height, "Image height in pixels (540)")
        ->check(CLI::Range(16, 16384));
    render->add_option("--threads", threads, "Worker threads (default: all cores)")
        ->check(CLI::PositiveNumber);

    ExportOptions exportOptions;
    std::string exportFrames;
    CLI::App* exporter = app.add_subcommand(
        "export", "Write a cache's particles (spray, foam, bubbles, mist) as per-frame PLY files");
    exporter->add_option("cache", exportOptions.cacheDir, "Cache folder with <name>.####.vdb")
        ->required();
    exporter->add_option("--points", exportOptions.points, "Format of the particles: ply (default)");
    exporter->add_option("--out", exportOptions.outDir,
                         "Folder for <name>_<group>.####.ply (default: CACHE/points)");
    exporter->add_option("--frames", exportFrames, "A-B: the frames to export (default: all)");

    CLI::App* check = app.add_subcommand("check", "Validate a scene, print it resolved, estimate cost");
    check->add_option("scene", scenePath, "Scene file")->required();

    for (CLI::App* sub : {run, check}) {
        sub->add_option("--max-cells", maxCells, "Refuse scenes estimated above this many active cells")
            ->check(CLI::PositiveNumber);
        sub->add_option("--max-memory", maxMemory, "Refuse scenes estimated above this many MB "
                                                   "(default: 80% of physical memory)")
            ->check(CLI::PositiveNumber);
    }

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "spindrift: %s (see spindrift --help)\n", e.what());
        return kBadInput;
    }

    std::optional<tbb::global_control> threadLimit;
    if (threads > 0) threadLimit.emplace(tbb::global_control::max_allowed_parallelism, threads);

    if (*bench) {
        BenchOptions options;
        options.quick = quick;
        options.json = benchJson;
        options.full = benchFull;
        options.peersOnly = benchPeers;
        options.threads = threads;
        if (benchFull) options.scenesDir = fs::path(defaultScenePath(argv[0])).parent_path().string();
        return runBenchmarks(options);
    }

    if (*verify) {
        verifyOptions.particleLevelSet = method == "pls";
        if (isatty(STDERR_FILENO) == 1)
            verifyOptions.progress = [](int step, int steps, double seconds) {
                std::fprintf(stderr, "\r\033[Kstep %d/%d  %.1f s  ETA %.0f s", step, steps,
                             seconds, seconds / step * (steps - step));
                if (step == steps) std::fprintf(stderr, "\n");
                std::fflush(stderr);
            };
        return runGuarded("verify", [&] {
            const VerifyResult r = runVerify(verifyOptions);
            if (json) {
                std::printf("{\"case\": \"%s\", \"method\": \"%s\", \"resolution\": %d, "
                            "\"volume_change\": %.6g, \"shape_error\": %.6g, "
                            "\"shape_error_relative\": %.6g, \"seconds\": %.3f, "
                            "\"steps\": %d, \"markers\": %zu}\n",
                            verifyOptions.caseName.c_str(), method.c_str(),
                            verifyOptions.resolution, r.volumeChange, r.shapeError,
                            r.shapeErrorRelative, r.seconds, r.steps, r.particles);
            } else {
                std::printf("%s (%s, %d^3): volume change %+.3f %%, shape error %.4g "
                            "(%.3f %% of the volume), %d steps, %.1f s, %zu markers; %s/"
                            "{initial,final}.vdb\n",
                            verifyOptions.caseName.c_str(), method.c_str(),
                            verifyOptions.resolution, 100 * r.volumeChange, r.shapeError,
                            100 * r.shapeErrorRelative, r.steps, r.seconds, r.particles,
                            r.outDir.c_str());
            }
            return int(kOk);
        });
    }

    if (*stress) {  // each case is a child `spindrift run`: no parallel work here
        return runGuarded("stress", [&] {
            std::error_code ec;
            stressOptions.cli = fs::canonical("/proc/self/exe", ec).string();
            stressOptions.progress = [](const std::string& line) {
                std::fprintf(stderr, "%s\n", line.c_str());
            };
            const StressResult r = runStress(stressOptions);
            printStressTable(r);
            return int(r.allPassed ? kOk : kFailure);
        });
    }

    if (*sweep) { // each rung runs in a forked child: no parallel work here before runSweep
        return runGuarded("sweep", [&] {
            if (!sweepResolutions.empty())
                sweepOptions.resolutions = parseResolutionList(sweepResolutions);
            if (!sweepParam.empty())
                parseParamOption(sweepParam, sweepOptions.paramKey, sweepOptions.paramValues);
            for (const std::string& text : sweepSet) sweepOptions.fixed.push_back(parseSetOption(text));
            sweepOptions.dataDir =
                (fs::path(SPINDRIFT_SCENES_DIR).parent_path() / "tests" / "data").string();
            const bool tty = isatty(STDERR_FILENO) == 1;
            sweepOptions.progress = [tty](const SweepProgress& p) {
                if (!tty && !p.finished && p.rungSeconds > 0) return; // logs: start and end only
                std::fprintf(stderr, "%srung %d/%d  %s%s%s  N=%d  %.1f s (sweep %.0f s)%s%s",
                             tty ? "\r\033[K" : "", p.rung, p.rungs, p.caseName.c_str(),
                             p.setting.empty() ? "" : "  ", p.setting.c_str(), p.resolution,
                             p.rungSeconds, p.totalSeconds,
                             p.finished ? (p.ok ? "  done" : "  FAILED") : "",
                             p.finished || !tty ? "\n" : "");
                std::fflush(stderr);
            };
            const SweepResult r = runSweep(sweepOptions);
            if (sweepJson) std::printf("%s\n", r.json.c_str());
            else printSweepTable(r);
            if (!r.warning.empty()) std::fprintf(stderr, "%s\n", r.warning.c_str());
            return int(r.failures() > 0 ? kFailure : kOk);
        });
    }

    if (*render) {  // needs no scene: everything comes from the cache
        std::signal(SIGINT, onSignal);
        std::signal(SIGTERM, onSignal);
        return runGuarded("render", [&] {
            if (!cameraText.empty()) renderOptions.camera = parseCamera(cameraText);
            if (!frameRange.empty())
                parseFrameRange(frameRange, renderOptions.first, renderOptions.last);
            renderOptions.interrupt = &gInterrupt;
            renderOptions.onFrame = [](int i, int n, const std::string& png) {
                std::fprintf(stderr, "render frame %d/%d -> %s\n", i, n, png.c_str());
            };
            const RenderResult r = runRender(renderOptions);
            std::printf("render: %s (%d frames of %s.####.png), contact sheet: %s\n",
                        r.outDir.c_str(), r.frames, r.name.c_str(), r.contactSheet.c_str());
            return int(kOk);
        });
    }

    if (*exporter) {  // needs no scene: everything comes from the cache
        std::signal(SIGINT, onSignal);
        std::signal(SIGTERM, onSignal);
        return runGuarded("export", [&] {
            if (!exportFrames.empty())
                parseFrameRange(exportFrames, exportOptions.first, exportOptions.last);
            exportOptions.interrupt = &gInterrupt;
            exportOptions.onFrame = [](int i, int n, int frame) {
                std::fprintf(stderr, "export frame %d (%d/%d)\n", frame, i, n);
            };
            const ExportResult r = runExport(exportOptions);
            std::string groups;
            for (const std::string& g : r.groups) groups += (groups.empty() ? "" : ", ") + g;
            std::printf("export: %s (%d frames of %s_<group>.####.ply; groups: %s; %llu "
                        "particles)\n",
                        r.outDir.c_str(), r.frames, r.name.c_str(),
                        groups.empty() ? "none" : groups.c_str(),
                        static_cast<unsigned long long>(r.particles));
            return int(kOk);
        });
    }

    cli::Progress progress;
    try {
        if (scenePath.empty()) scenePath = defaultScenePath(argv[0]);
        Scene scene = loadScene(scenePath);
        if (resolutionScale != 1.0) {
            scene.domain.voxelSize /= resolutionScale;
            if (scene.mist.enabled && scene.mist.radius > 0) scene.mist.radius /= resolutionScale;
        }
        const CellEstimate estimate = estimateScene(scene);
        if (scene.time.cfl > scene.time.maxCfl)
            std::fprintf(stderr, "spindrift: warning: time.cfl %g is above time.max_cfl %g: steps "
                                 "use %g (raise time.max_cfl, up to 100, to allow it)\n",
                         scene.time.cfl, scene.time.maxCfl, scene.time.maxCfl);

        if (*spray) {
            std::signal(SIGINT, onSignal);
            std::signal(SIGTERM, onSignal);
            SprayPostOptions options;
            options.cacheDir = cacheDir;
            options.outDir = outDir;
            options.interrupt = &gInterrupt;
            options.onFrame = [](int f, int n, size_t particles, const std::string& file) {
                std::fprintf(stderr, "spray frame %d/%d: %zu particles -> %s\n", f, n, particles,
                             file.c_str());
            };
            const SprayPostResult r = runSprayPost(scene, options);
            std::printf("spray: %s (frames 1..%d of %s_spray.####.vdb)\n", r.outDir.c_str(),
                        r.frames, scene.name.c_str());
            return kOk;
        }

        if (*check) {
            std::printf("%s\n", sceneToJson(scene).c_str());
            printEstimate(scene, estimate);
            checkLimits(estimate, maxCells, maxMemory);
            std::printf("scene OK\n");
            return kOk;
        }

        checkLimits(estimate, maxCells, maxMemory);
        std::signal(SIGINT, onSignal);
        std::signal(SIGTERM, onSignal);
        RunOptions options;
        options.outDir = outDir;
        options.frames = frames;
        options.resume = resume;
        options.interrupt = &gInterrupt;
        const int totalFrames = frames > 0 ? frames : scene.time.frames;
        options.onProgress = [&](int f, int n, int sub, double spf) { progress.update(f, n, sub, spf); };
        options.onFrame = [&](const FrameStats& s, const std::string& file) {
            progress.frameDone(s, cacheFrame(totalFrames), file);
        };
        std::fprintf(stderr, "spindrift %s: scene \"%s\" (%s), %d frames at %g fps (cache frames "
                             "1, the start, to %d)\n", version(),
                     scene.name.c_str(), scene.sourceFile.c_str(), totalFrames, scene.time.fps,
                     cacheFrame(totalFrames));
        const RunResult r = runScene(scene, options);
        progress.finish();
        if (r.lastFrame < r.firstFrame)
            std::fprintf(stderr, "nothing to do: frames 1..%d are already in %s\n", r.lastFrame,
                         r.outDir.c_str());
        std::printf("cache: %s (frames %d..%d of %s.####.vdb), report: %s/report.json\n",
                    r.outDir.c_str(), 1, r.lastFrame, scene.name.c_str(), r.outDir.c_str());
        if (!r.contactSheet.empty()) std::printf("contact sheet: %s\n", r.contactSheet.c_str());
        return kOk;
    } catch (const Interrupted&) {
        progress.finish();
        std::fprintf(stderr, "spindrift: interrupted; finished frames are intact, continue with "
                             "--resume\n");
        return kInterrupted;
    } catch (const InputError& e) {
        progress.finish();
        std::fprintf(stderr, "spindrift: %s\n", e.what());
        return kBadInput;
    } catch (const SimulationError& e) {
        progress.finish();
        std::fprintf(stderr, "spindrift: run failed: %s\n", e.what());
        return kFailure;
    } catch (const std::exception& e) {
        progress.finish();
        std::fprintf(stderr, "spindrift: run failed: %s\n", e.what());
        return kFailure;
    }
}
