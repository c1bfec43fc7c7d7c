// SPDX-License-Identifier: Apache-2.0
/// @file Export.cpp
/// @brief `spindrift export`: a cache's points grids as per-frame PLY files (Export.h).
#include <spindrift/Export.h>

#include <spindrift/FrameData.h>

#include <spindrift/Cache.h>
#include <spindrift/Scene.h>
#include <spindrift/Simulation.h>

#include "io/CacheFrames.h"
#include "io/PointsIO.h"

#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

namespace spindrift {

using namespace openvdb;
namespace fs = std::filesystem;

namespace {

/// `DIR/<name>_<group>.<FFFF>.ply`.
std::string plyPath(const std::string& dir, const std::string& name, const std::string& group,
                    int frame)
{
    const std::string vdb = framePath(dir, name + "_" + group, frame);
    return vdb.substr(0, vdb.size() - 4) + ".ply";
}

/// The points grids of one file, by name (empty if it has none).
std::map<std::string, ParticleSet> readPoints(const std::string& path)
{
    std::map<std::string, ParticleSet> out;
    if (!fs::exists(path)) return out;
    try {
        io::File file(path);
        file.open(false);
        for (auto name = file.beginName(); name != file.endName(); ++name) {
            GridBase::Ptr grid = file.readGrid(name.gridName());
            if (auto points = GridBase::grid<points::PointDataGrid>(grid))
                out[name.gridName()] = fromPointsGrid(*points);
        }
        file.close();
    } catch (const openvdb::Exception& e) {
        throw InputError("export: cannot read " + path + ": " + e.what());
    }
    return out;
}

void writePly(const std::string& path, const ParticleSet& p, const std::string& comment)
{
    const fs::path target(path);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
    {
        std::ofstream out(tmp, std::ios::binary);
        out << "ply\nformat binary_little_endian 1.0\ncomment " << comment
            << "\nelement vertex " << p.size()
            << "\nproperty float x\nproperty float y\nproperty float z\nproperty float pscale\n"
               "property float vx\nproperty float vy\nproperty float vz\nproperty int id\n"
            << "property float age\nend_header\n";
        for (size_t i = 0; i < p.size(); ++i) {
            if (p.id[i] < 0 || p.id[i] > std::numeric_limits<int32_t>::max())
                throw InputError("export: particle id " + std::to_string(p.id[i]) + " in " + path +
                                 " does not fit a PLY int");
            const float row[7] = {p.position[i][0], p.position[i][1], p.position[i][2],
                                  p.radius[i],      p.velocity[i][0], p.velocity[i][1],
                                  p.velocity[i][2]};
            const int32_t id = int32_t(p.id[i]);
            out.write(reinterpret_cast<const char*>(row), sizeof row);
            out.write(reinterpret_cast<const char*>(&id), sizeof id);
            out.write(reinterpret_cast<const char*>(&p.age[i]), sizeof(float));
        }
        if (!out) throw InputError("export: cannot write " + tmp.string());
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw InputError("export: cannot write " + path + ": " + ec.message());
}

/// The names of the points grids in @a path (none if it does not exist), from its metadata.
std::set<std::string> pointsGrids(const std::string& path)
{
    std::set<std::string> out;
    if (!fs::exists(path)) return out;
    for (const auto& [name, type] : listGrids(path))
        if (type == points::PointDataGrid::gridType()) out.insert(name);
    return out;
}

} // namespace

ExportResult runExport(const ExportOptions& options)
{
    openvdb::initialize();
    if (options.points != "ply")
        throw InputError("export: --points " + options.points + " is not a known format (ply)");
    const CacheFrames cache =
        framesInRange("export", options.cacheDir, options.first, options.last);
    const std::vector<int>& frames = cache.frames;

    ExportResult result;
    result.name = cache.name;
    result.outDir = options.outDir.empty() ? (fs::path(options.cacheDir) / "points").string()
                                           : options.outDir;
    std::error_code ec;
    fs::create_directories(result.outDir, ec);
    if (ec) throw InputError("export: cannot create " + result.outDir + ": " + ec.message());

    // The groups of the whole range, so a group absent from a frame still gets its (empty) file.
    std::set<std::string> groups;
    for (int f : frames) {
        for (const std::string& g : pointsGrids(framePath(options.cacheDir, cache.name, f)))
            groups.insert(g);
        for (const std::string& g : pointsGrids(sprayFramePath(options.cacheDir, cache.name, f)))
            groups.insert(g);
    }
    result.groups.assign(groups.begin(), groups.end());
    const ParticleSet none;
    for (size_t k = 0; k < frames.size(); ++k) {
        if (options.interrupt && options.interrupt->load()) throw Interrupted();
        auto points = readPoints(framePath(options.cacheDir, cache.name, frames[k]));
        // `spindrift spray` writes its spray beside the frame; it stands in for the cache's.
        for (auto& [name, set] : readPoints(sprayFramePath(options.cacheDir, cache.name, frames[k])))
            points[name] = std::move(set);
        for (const std::string& g : result.groups) {
            const auto it = points.find(g);
            const ParticleSet& set = it == points.end() ? none : it->second;
            writePly(plyPath(result.outDir, cache.name, g, frames[k]), set,
                     "spindrift " + g + ", frame " + std::to_string(frames[k]));
            result.particles += set.size();
        }
        ++result.frames;
        if (options.onFrame) options.onFrame(int(k) + 1, int(frames.size()), frames[k]);
    }
    return result;
}

} // namespace spindrift
