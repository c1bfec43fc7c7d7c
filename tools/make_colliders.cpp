// SPDX-License-Identifier: Apache-2.0
/// @file make_colliders.cpp
/// @brief Writes the collider assets of the paper's figures as level sets built from triangle
/// meshes with OpenVDB's mesh-to-volume (as a production asset would be):
///   bowl.vdb  (grid "bowl")  an upturned bowl, a hemispherical shell open at the bottom
///             (fig4_bowl.json);
///   glass.vdb (grid "glass") a drinking glass, an open cylinder with a thick base
///             (fig3_glass.json).
/// Each is a closed profile in (r, y) revolved about the vertical axis x = cx, z = cz.
///
/// Usage: make_colliders OUT_DIR   (writes OUT_DIR/bowl.vdb and OUT_DIR/glass.vdb)
#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using openvdb::Vec3I;
using openvdb::Vec3s;
using openvdb::Vec4I;

struct Mesh {
    std::vector<Vec3s> points;
    std::vector<Vec3I> triangles;
    std::vector<Vec4I> quads;
};

/// Revolve the closed polygon @a profile ((r, y) pairs, r >= 0; points on the axis have r = 0)
/// about the vertical axis through (cx, cz) in @a segments steps.
Mesh revolve(const std::vector<std::pair<double, double>>& profile, double cx, double cz,
             int segments)
{
    Mesh m;
    const int n = int(profile.size());
    for (int s = 0; s < segments; ++s) {
        const double a = 2.0 * M_PI * s / segments;
        for (const auto& [r, y] : profile)
            m.points.emplace_back(float(cx + r * std::cos(a)), float(y), float(cz + r * std::sin(a)));
    }
    auto idx = [&](int s, int k) { return unsigned((s % segments) * n + (k % n)); };
    for (int s = 0; s < segments; ++s)
        for (int k = 0; k < n; ++k) {
            const bool axis0 = profile[k].first == 0, axis1 = profile[(k + 1) % n].first == 0;
            if (axis0 && axis1) continue;
            if (axis0) m.triangles.emplace_back(idx(s, k), idx(s, k + 1), idx(s + 1, k + 1));
            else if (axis1) m.triangles.emplace_back(idx(s, k), idx(s, k + 1), idx(s + 1, k));
            else m.quads.emplace_back(idx(s, k), idx(s, k + 1), idx(s + 1, k + 1), idx(s + 1, k));
        }
    return m;
}

bool write(const Mesh& m, const std::string& name, const std::string& path, double voxel)
{
    auto xform = openvdb::math::Transform::createLinearTransform(voxel);
    openvdb::FloatGrid::Ptr grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(
        *xform, m.points, m.triangles, m.quads, 3.0f);
    grid->setName(name);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    try {
        openvdb::io::File(path).write({grid});
    } catch (const std::exception& e) {
        std::fprintf(stderr, "make_colliders: cannot write %s (%s)\n", path.c_str(), e.what());
        return false;
    }
    std::printf("%s: %s, %llu active voxels at %g m\n", path.c_str(), name.c_str(),
                (unsigned long long)grid->activeVoxelCount(), voxel);
    return true;
}

} // namespace

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_colliders OUT_DIR\n");
        return 2;
    }
    openvdb::initialize();
    const std::string dir = argv[1];
    const double voxel = 0.01; // finer than the scenes' cells; the solver resamples

    // Upturned bowl: outer radius 0.16 m, 3 cm shell, rim at y = 0 (on the floor),
    // centred at (0.4, 0.4) in x, z.
    std::vector<std::pair<double, double>> bowl;
    const double R = 0.16, t = 0.03;
    const int arc = 24;
    for (int i = 0; i <= arc; ++i) { // outer arc, rim to pole
        const double a = 0.5 * M_PI * i / arc;
        bowl.emplace_back(i == arc ? 0.0 : R * std::cos(a), R * std::sin(a));
    }
    for (int i = arc; i >= 0; --i) { // inner arc, pole to rim
        const double a = 0.5 * M_PI * i / arc;
        bowl.emplace_back(i == arc ? 0.0 : (R - t) * std::cos(a), (R - t) * std::sin(a));
    }
    // Glass: outer radius 0.11 m, height 0.24 m, 3.5 cm wall (the walls must outlast resampling
    // at the scene's 2 cm cells), 4 cm base, centred at (0.3, 0.3).
    const std::vector<std::pair<double, double>> glass = {
        {0.0, 0.0}, {0.11, 0.0}, {0.11, 0.24}, {0.075, 0.24}, {0.075, 0.04}, {0.0, 0.04}};

    const bool ok = write(revolve(bowl, 0.4, 0.4, 64), "bowl", dir + "/bowl.vdb", voxel) &&
                    write(revolve(glass, 0.3, 0.3, 64), "glass", dir + "/glass.vdb", voxel);
    return ok ? 0 : 1;
}
