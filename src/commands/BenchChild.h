// SPDX-License-Identifier: Apache-2.0
/// @file BenchChild.h
/// @brief The bench's child processes: `spindrift run` as a user runs it, or another program
/// (a peer solver), each timed whole, with its own peak memory.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace spindrift::bench {

/// A temporary folder for one child run, removed with it (empty path if it could not be made).
struct TempDir {
    std::filesystem::path path;
    TempDir();
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
};

/// A program run to its end as its own process.
struct ProcessRun {
    bool started = false;
    int exitCode = -1;       ///< -1: killed by a signal or never started
    double wallSeconds = 0;  ///< start to exit
    double peakMB = 0;       ///< the child's ru_maxrss (wait4)
};

/// Run @a argv (argv[0] the executable's path) with @a env added to this process's environment,
/// its stdout to @a stdoutPath (or /dev/null when empty) and its stderr to /dev/null.
/// The child's peak memory counts this process's resident set at the spawn (exec keeps the
/// parent's high-water mark): run children while this process is small.
ProcessRun runProcess(const std::vector<std::string>& argv,
                      const std::map<std::string, std::string>& env = {},
                      const std::string& stdoutPath = "");

/// The executable the `spindrift run` children start: this one (/proc/self/exe) unless set,
/// as a test that is not the CLI sets it to the CLI.
std::string& spindriftExecutable();

/// `spindrift run` in a child process of this executable, read back from its report.json.
struct ChildRun {
    bool ok = false;
    double secondsPerFrame = 0; ///< the frames' wall time (report.json), per frame simulated
    double peakMB = 0;          ///< the report's peak (the child's own ru_maxrss)
    double wallSeconds = 0;     ///< the whole child process: start-up, frames, writes
    int frames = 0;             ///< frames simulated (the start frame not counted)
    int substeps = 0;
    uint64_t voxels = 0; ///< level set and velocity active voxels, last frame
};

/// `spindrift run @a scenePath --out <dir>/out @a extra...` in a child process.
ChildRun runSceneInChild(const std::string& scenePath, const std::vector<std::string>& extra,
                         const std::filesystem::path& dir);

/// runSceneInChild on scene JSON @a scene, in a temporary folder.
ChildRun runInChild(const std::string& scene, const std::vector<std::string>& extra = {});

} // namespace spindrift::bench
