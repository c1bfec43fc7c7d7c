// SPDX-License-Identifier: Apache-2.0
#include "commands/BenchChild.h"

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>

extern char** environ;

namespace spindrift::bench {

namespace fs = std::filesystem;

TempDir::TempDir()
{
    std::string tmpl = (fs::temp_directory_path() / "spindrift_bench_XXXXXX").string();
    if (mkdtemp(tmpl.data())) path = tmpl;
}

TempDir::~TempDir()
{
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
}

ProcessRun runProcess(const std::vector<std::string>& args,
                      const std::map<std::string, std::string>& env,
                      const std::string& stdoutPath)
{
    ProcessRun r;
    std::vector<std::string> argStore = args, envStore;
    for (char** e = environ; *e; ++e) {
        const std::string entry(*e);
        const auto eq = entry.find('=');
        if (eq != std::string::npos && env.count(entry.substr(0, eq))) continue; // overridden
        envStore.push_back(entry);
    }
    for (const auto& [key, value] : env) envStore.push_back(key + "=" + value);
    std::vector<char*> argv, envp;
    for (auto& a : argStore) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : envStore) envp.push_back(e.data());
    envp.push_back(nullptr);

    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    const std::string out = stdoutPath.empty() ? "/dev/null" : stdoutPath;
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = -1;
    const auto start = std::chrono::steady_clock::now();
    if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data()) == 0) {
        r.started = true;
        int status = 0;
        struct rusage usage {};
        if (wait4(pid, &status, 0, &usage) == pid) {
            r.peakMB = double(usage.ru_maxrss) / 1024.0; // kB on Linux
            r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        }
    }
    r.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    posix_spawn_file_actions_destroy(&fa);
    return r;
}

std::string& spindriftExecutable()
{
    static std::string exe = "/proc/self/exe";
    return exe;
}

ChildRun runSceneInChild(const std::string& scenePath, const std::vector<std::string>& extra,
                         const fs::path& dir)
{
    ChildRun r;
    std::vector<std::string> args{spindriftExecutable(), "run", scenePath, "--out",
                                  (dir / "out").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const ProcessRun p = runProcess(args);
    r.wallSeconds = p.wallSeconds;
    std::ifstream in(dir / "out" / "report.json");
    if (p.exitCode != 0 || !in) return r;
    const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
    if (report.is_discarded() || report["frames"].empty()) return r;
    double wall = 0;
    for (const auto& f : report["frames"]) {
        r.peakMB = std::max(r.peakMB, f["peak_memory_mb"].get<double>());
        const int substeps = f["substeps"].get<int>();
        if (substeps == 0) continue; // the start state: cache frame 1, nothing simulated
        wall += f["wall_seconds"].get<double>();
        r.substeps += substeps;
        ++r.frames;
    }
    const auto& last = report["frames"].back();
    r.voxels = last["liquid_voxels"].get<uint64_t>() + last["velocity_voxels"].get<uint64_t>();
    r.secondsPerFrame = wall / double(std::max(1, r.frames));
    r.ok = r.frames > 0;
    return r;
}

ChildRun runInChild(const std::string& scene, const std::vector<std::string>& extra)
{
    TempDir dir;
    if (dir.path.empty()) return {};
    std::ofstream(dir.path / "scene.json") << scene;
    return runSceneInChild((dir.path / "scene.json").string(), extra, dir.path);
}

} // namespace spindrift::bench
