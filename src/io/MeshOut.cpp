// SPDX-License-Identifier: Apache-2.0
/// @file MeshOut.cpp
/// @brief The per-frame surface mesh (output.mesh) for tools that want meshes (see Cache.h).
#include <spindrift/Cache.h>

#include <spindrift/Simulation.h>

#include "io/ClosedSurface.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/VolumeToMesh.h>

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

void writeSurfaceMesh(const Scene& scene, const SimState& state, const std::string& dir)
{
    std::vector<Vec3s> points;
    std::vector<Vec3I> triangles;
    std::vector<Vec4I> quads;
    tools::volumeToMesh(*closedSurface(state), points, triangles, quads, 0.0, 0.0);

    const std::string path = meshFramePath(dir, scene.name, state.frame, scene.output.mesh);
    const fs::path target(path);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
    {
        std::ofstream out(tmp, std::ios::binary);
        if (scene.output.mesh == OutputSpec::Mesh::Obj) {
            out << "# spindrift surface, frame " << state.frame << ", t = " << state.time
                << " s (velocity per vertex: use output.mesh \"ply\")\n";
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
            out << "ply\nformat binary_little_endian 1.0\ncomment spindrift surface, frame "
                << state.frame << "\nelement vertex " << points.size()
                << "\nproperty float x\nproperty float y\nproperty float z\n"
                   "property float vx\nproperty float vy\nproperty float vz\nelement face "
                << triangles.size() + quads.size()
                << "\nproperty list uchar int vertex_indices\nend_header\n";
            auto vel = state.velocity->getConstAccessor();
            for (const Vec3s& p : points) {
                const Vec3d ijk = state.xform->worldToIndex(Vec3d(p));
                const Vec3f v = tools::StaggeredBoxSampler::sample(vel, ijk);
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

} // namespace spindrift
