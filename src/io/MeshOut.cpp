// SPDX-License-Identifier: Apache-2.0
/// @file MeshOut.cpp
/// @brief The per-frame surface mesh (output.mesh) for tools that want meshes (see Cache.h).
#include <spindrift/Cache.h>

#include <spindrift/Simulation.h>

#include "io/ClosedSurface.h"
#include "io/MeshOut.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace spindrift {

using namespace openvdb;
namespace fs = std::filesystem;

std::string meshFramePath(const std::string& dir, const std::string& name, int frame,
                          OutputSpec::Mesh format)
{
    char num[16];
    std::snprintf(num, sizeof(num), "%04d", frame);
    const char* ext = format == OutputSpec::Mesh::Obj ? ".obj" : ".ply";
    return (fs::path(dir) / (name + "." + num + ext)).string();
}

namespace {

/// Drop the faces whose centroid @a keep refuses, then the vertices no face uses.
void keepFaces(std::vector<Vec3s>& points, std::vector<Vec3I>& triangles,
               std::vector<Vec4I>& quads, const std::function<bool(const Vec3s&)>& keep)
{
    auto centroid = [&](const auto& f, int n) {
        Vec3s c(0.0f);
        for (int i = 0; i < n; ++i) c += points[f[i]];
        return c / float(n);
    };
    triangles.erase(std::remove_if(triangles.begin(), triangles.end(),
                                   [&](const Vec3I& t) { return !keep(centroid(t, 3)); }),
                    triangles.end());
    quads.erase(std::remove_if(quads.begin(), quads.end(),
                               [&](const Vec4I& q) { return !keep(centroid(q, 4)); }),
                quads.end());
    std::vector<int32_t> index(points.size(), -1);
    for (const Vec3I& t : triangles) for (int i = 0; i < 3; ++i) index[t[i]] = 0;
    for (const Vec4I& q : quads) for (int i = 0; i < 4; ++i) index[q[i]] = 0;
    std::vector<Vec3s> used;
    for (size_t i = 0; i < points.size(); ++i)
        if (index[i] == 0) {
            index[i] = int32_t(used.size());
            used.push_back(points[i]);
        }
    for (Vec3I& t : triangles) for (int i = 0; i < 3; ++i) t[i] = index[t[i]];
    for (Vec4I& q : quads) for (int i = 0; i < 4; ++i) q[i] = index[q[i]];
    points.swap(used);
}

} // namespace

void writeLevelSetMesh(const FloatGrid& levelSet, const std::string& path, OutputSpec::Mesh format,
                       const std::string& comment,
                       const std::function<Vec3f(const Vec3s&)>& velocity,
                       const std::function<bool(const Vec3s&)>& keep)
{
    std::vector<Vec3s> points;
    std::vector<Vec3I> triangles;
    std::vector<Vec4I> quads;
    tools::volumeToMesh(levelSet, points, triangles, quads, 0.0, 0.0);
    if (keep) keepFaces(points, triangles, quads, keep);

    const fs::path target(path);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
    {
        std::ofstream out(tmp, std::ios::binary);
        if (format == OutputSpec::Mesh::Obj) {
            out << "# " << comment << " (velocity per vertex: use output.mesh \"ply\")\n";
            char line[96];
            for (const Vec3s& p : points) {
                std::snprintf(line, sizeof line, "v %.7g %.7g %.7g\n", p[0], p[1], p[2]);
                out << line;
            }
            // volumeToMesh winds faces clockwise seen from outside; OBJ expects the reverse.
            for (const Vec3I& t : triangles) out << "f " << t[2] + 1 << ' ' << t[1] + 1 << ' ' << t[0] + 1 << '\n';
            for (const Vec4I& q : quads)
                out << "f " << q[3] + 1 << ' ' << q[2] + 1 << ' ' << q[1] + 1 << ' ' << q[0] + 1 << '\n';
        } else {
            out << "ply\nformat binary_little_endian 1.0\ncomment " << comment
                << "\nelement vertex " << points.size()
                << "\nproperty float x\nproperty float y\nproperty float z\n"
                   "property float vx\nproperty float vy\nproperty float vz\nelement face "
                << triangles.size() + quads.size()
                << "\nproperty list uchar int vertex_indices\nend_header\n";
            for (const Vec3s& p : points) {
                const Vec3f v = velocity(p);
                const float row[6] = {p[0], p[1], p[2], v[0], v[1], v[2]};
                out.write(reinterpret_cast<const char*>(row), sizeof row);
            }
            for (const Vec3I& t : triangles) {
                const unsigned char n = 3;
                const int32_t idx[3] = {int32_t(t[2]), int32_t(t[1]), int32_t(t[0])};
                out.write(reinterpret_cast<const char*>(&n), 1);
                out.write(reinterpret_cast<const char*>(idx), sizeof idx);
            }
            for (const Vec4I& q : quads) {
                const unsigned char n = 4;
                const int32_t idx[4] = {int32_t(q[3]), int32_t(q[2]), int32_t(q[1]), int32_t(q[0])};
                out.write(reinterpret_cast<const char*>(&n), 1);
                out.write(reinterpret_cast<const char*>(idx), sizeof idx);
            }
        }
        if (!out) throw SimulationError("cannot write " + tmp.string());
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw SimulationError("cannot write " + path + ": " + ec.message());
}

void writeSurfaceMesh(const Scene& scene, const SimState& state, const std::string& dir)
{
    auto vel = state.velocity->getConstAccessor();
    writeLevelSetMesh(*closedSurface(state),
                      meshFramePath(dir, scene.name, cacheFrame(state.frame), scene.output.mesh),
                      scene.output.mesh,
                      "spindrift surface, frame " + std::to_string(cacheFrame(state.frame)) + ", t = " +
                          std::to_string(state.time) + " s",
                      [&](const Vec3s& p) {
                          const Vec3d ijk = state.xform->worldToIndex(Vec3d(p));
                          return tools::StaggeredBoxSampler::sample(vel, ijk);
                      });
}

} // namespace spindrift
