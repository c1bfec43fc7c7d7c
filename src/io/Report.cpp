// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Report.h>

#include <spindrift/Version.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace spindrift {

namespace fs = std::filesystem;
using nlohmann::json;

struct RunReport::Impl {
    std::string dir;
    json doc;
};

RunReport::RunReport(const Scene& scene, const std::string& dir, int resumeAfterFrame)
    : mImpl(std::make_unique<Impl>())
{
    mImpl->dir = dir;
    json frames = json::array();
    json warnings = json::array();
    if (resumeAfterFrame >= 0) {
        std::ifstream in(path());
        json old = json::parse(in, nullptr, /*allow_exceptions=*/false);
        if (old.is_object() && old.contains("frames")) {
            for (const json& f : old["frames"])
                if (f.value("frame", 0) <= resumeAfterFrame) frames.push_back(f);
            if (old.contains("warnings")) warnings = old["warnings"];
        }
    }
    mImpl->doc = {{"scene", scene.name},
                  {"scene_file", scene.sourceFile},
                  {"solver_version", version()},
                  {"voxel_size", scene.domain.voxelSize},
                  {"fps", scene.time.fps},
                  {"warnings", warnings},
                  {"frames", frames}};
}

RunReport::~RunReport() = default;

std::string RunReport::path() const { return (fs::path(mImpl->dir) / "report.json").string(); }

void RunReport::addFrame(const FrameStats& s)
{
    json stages = json::object();
    for (const auto& [name, seconds] : s.stageSeconds) stages[name] = seconds;
    mImpl->doc["frames"].push_back({
        {"frame", s.frame},
        {"time", s.time},
        {"wall_seconds", s.wallSeconds},
        {"stage_seconds", stages},
        {"substeps", s.substeps},
        {"substeps_limited", s.substepsLimited},
        {"substeps_raised", s.substepsRaised},
        {"substeps_raised_for_approach", s.raisedForApproach},
        {"max_velocity", s.maxVelocity},
        {"max_cfl", s.maxCfl},
        {"liquid_volume", s.liquidVolume},
        {"spray_volume", s.sprayVolume},
        {"total_volume", s.liquidVolume + s.sprayVolume},
        {"sph", {{"unknowns", s.sphUnknowns}, {"iterations", s.sphIterations}}},
        {"volume_control", {{"target", s.volumeTarget},
                            {"max_divergence", s.maxVolumeDivergence}}},
        {"liquid_voxels", s.liquidVoxels},
        {"velocity_voxels", s.velocityVoxels},
        {"particles", {{"markers", s.markerParticles},
                       {"spray", s.sprayParticles},
                       {"bubbles", s.bubbleParticles},
                       {"foam", s.foamParticles},
                       {"mist", s.mistParticles}}},
        {"pressure", {{"iterations", s.pressureIterations},
                      {"iterations_total", s.pressureIterationsTotal},
                      {"residual", s.pressureResidual},
                      {"failed_solves", s.pressureFailures}}},
        {"peak_memory_mb", s.peakMemoryMB},
    });
    if (!s.stageVolumes.empty()) {
        json volumes = json::object();
        for (const auto& v : s.stageVolumes)
            volumes[v.stage] = {{"liquid", v.liquid}, {"spray", v.spray}};
        mImpl->doc["frames"].back()["stage_volume_change"] = volumes;
    }
    if (s.substepsLimited)
        addWarning("frame " + std::to_string(s.frame) + ": time.max_substeps limited the step; " +
                   "CFL reached " + std::to_string(s.maxCfl));
    if (s.substepsRaised) addWarning(substepsRaisedReason(s));
    if (!s.volumeWarning.empty()) addWarning(s.volumeWarning);
    if (s.pressureFailures > 0)
        addWarning("frame " + std::to_string(s.frame) + ": " + std::to_string(s.pressureFailures) +
                   " pressure solve(s) did not converge");
}

void RunReport::addWarning(const std::string& message)
{
    mImpl->doc["warnings"].push_back(message);
}

void RunReport::write() const
{
    const fs::path target(path());
    const fs::path tmp = target.parent_path() / ".report.json.tmp";
    {
        std::ofstream out(tmp);
        out << mImpl->doc.dump(2) << '\n';
    }
    fs::rename(tmp, target);
}

} // namespace spindrift
