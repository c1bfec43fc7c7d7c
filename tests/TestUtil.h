// SPDX-License-Identifier: Apache-2.0
/// @file TestUtil.h
/// @brief Temporary folders, tiny scenes and child processes for the tests.
#pragma once

#include <spindrift/Scene.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

namespace spindrift::test {

namespace fs = std::filesystem;

/// A fresh folder under the system temp dir, removed on destruction.
struct TempDir {
    fs::path path;
    explicit TempDir(const std::string& tag)
    {
        std::string tmpl = (fs::temp_directory_path() / ("spindrift_" + tag + "_XXXXXX")).string();
        path = mkdtemp(tmpl.data());
    }
    ~TempDir()
    {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string write(const std::string& name, const std::string& text) const
    {
        const fs::path p = path / name;
        fs::create_directories(p.parent_path());
        std::ofstream(p) << text;
        return p.string();
    }
};

/// The parser's one-line error for scene @a text, or "accepted".
inline std::string sceneErrorOf(const std::string& text)
{
    try {
        parseScene(text, "/");
    } catch (const SceneError& e) {
        return e.what();
    }
    return "accepted";
}

/// A small dam break: 8 x 8 x 8 cells of 4 cm, a 4 x 4 x 8 column of water.
inline std::string tinyScene(const std::string& name, int frames, const std::string& extra = "")
{
    return R"({ "name": ")" + name + R"(",
      "domain": { "min": [0,0,0], "max": [0.32,0.32,0.32], "voxel_size": 0.04 },
      "time": { "fps": 24, "frames": )" + std::to_string(frames) + R"( },
      "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.16,0.16,0.32] } ] },
      "output": { "dir": "cache", "channels": ["surface", "vel", "pressure", "vel_mac"] } )" +
           extra + "}";
}

/// Start program @a args[0] with @a args, stdout and stderr to @a log, stdin from /dev/null;
/// its pid, or -1 if it could not start.
inline pid_t spawnLogged(std::vector<std::string> args, const fs::path& log)
{
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    pid_t pid = -1;
    if (posix_spawn(&pid, args[0].c_str(), &fa, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    return pid;
}

/// A child process running the spindrift CLI, stdout/stderr captured to files.
struct Child {
    pid_t pid = -1;
    fs::path log;
    Child(const std::vector<std::string>& args, const fs::path& logFile) : log(logFile)
    {
        std::vector<std::string> all{SPINDRIFT_CLI};
        all.insert(all.end(), args.begin(), args.end());
        pid = spawnLogged(all, log);
    }
    /// Wait for exit; returns the exit code, or 128 + signal.
    int wait()
    {
        int status = 0;
        waitpid(pid, &status, 0);
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::string output() const
    {
        std::ifstream in(log);
        return std::string(std::istreambuf_iterator<char>(in), {});
    }
    ~Child()
    {
        if (pid > 0) { kill(pid, SIGKILL); int s; waitpid(pid, &s, 0); }
    }
};

/// Run the CLI to completion; returns the exit code and fills @a out with its output.
inline int runCli(const std::vector<std::string>& args, std::string& out, const fs::path& logDir)
{
    Child c(args, logDir / "cli.log");
    const int code = c.wait();
    out = c.output();
    return code;
}

} // namespace spindrift::test
