// SPDX-License-Identifier: Apache-2.0
/// @file make_colliders.cpp
/// @brief Writes the collider assets of the paper's figures as level sets built from triangle
/// meshes with OpenVDB's mesh-to-volume (as a production asset would be):
///   bowl.vdb  (grid "bowl")  an upturned bowl, a hemispherical shell open at the bottom
///             (fig4_bowl.json);
///   glass.vdb (grid "glass") a drinking glass, an open cylinder with a thick base
///             (fig3_glass.json).
/// Each is a closed profile in (r, y) revolved about the vertical axis x = cx, z = cz.
/// For paddle_rock.json, the production-asset scene:
///   flap.0001.vdb ... flap.0049.vdb (grid "flap") a hinged wave-maker flap, one level set per
///             frame at 24 fps: 20 degrees * sin(2 pi t / 1.2 s) about a hinge on the floor;
///   rock.obj  a lumpy closed rock mesh (an icosphere with a fixed bump pattern), written as a
///             mesh for the solver's mesh reader.
/// For boat_wake.json:
///   hull.obj  a 1.6 m boat hull, 0.4 m beam, 0.35 m deep: parallel-sided aft, its waterlines
///             narrowing to a point and its keel rising toward the bow, round-bilged sections;
///             stern at x = 0, keel at y = 0, centreline z = 0 (the scene's motion places it).
///
/// Usage: make_colliders OUT_DIR
#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace {

using openvdb::Index;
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

/// A box of half extents @a h centred at @a c, rotated by @a angle about z through @a hinge.
Mesh rotatedBox(const openvdb::Vec3d& c, const openvdb::Vec3d& h, double angle,
                const openvdb::Vec3d& hinge)
{
    Mesh m;
    for (int i = 0; i < 8; ++i) {
        const openvdb::Vec3d p(c[0] + (i & 1 ? h[0] : -h[0]), c[1] + (i & 2 ? h[1] : -h[1]),
                               c[2] + (i & 4 ? h[2] : -h[2]));
        const openvdb::Vec3d r = p - hinge;
        m.points.emplace_back(float(hinge[0] + r[0] * std::cos(angle) - r[1] * std::sin(angle)),
                              float(hinge[1] + r[0] * std::sin(angle) + r[1] * std::cos(angle)),
                              float(p[2]));
    }
    m.quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    return m;
}

/// An icosphere of radius @a r at @a c, subdivided @a levels times, its radius modulated by a
/// fixed sum of sines so it reads as a rock.
Mesh rock(const openvdb::Vec3d& c, double r, int levels)
{
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<openvdb::Vec3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                     {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                     {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    std::vector<Vec3I> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                            {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                            {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                            {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (auto& p : v) p.normalize();
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<unsigned, unsigned>, unsigned> mid;
        auto middle = [&](unsigned a, unsigned b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            openvdb::Vec3d p = v[a] + v[b];
            p.normalize();
            v.push_back(p);
            return mid[key] = unsigned(v.size() - 1);
        };
        std::vector<Vec3I> next;
        for (const Vec3I& tri : f) {
            const unsigned a = middle(tri[0], tri[1]), b = middle(tri[1], tri[2]),
                           d = middle(tri[2], tri[0]);
            next.insert(next.end(), {{tri[0], a, d}, {tri[1], b, a}, {tri[2], d, b}, {a, b, d}});
        }
        f = next;
    }
    Mesh m;
    for (const auto& p : v) {
        const double bump = 1.0 + 0.12 * std::sin(3.1 * p[0] + 1.3) * std::sin(2.3 * p[1] + 0.4) +
                            0.08 * std::sin(5.7 * p[2] + 2.1);
        m.points.emplace_back(float(c[0] + r * bump * p[0]), float(c[1] + 0.7 * r * bump * p[1]),
                              float(c[2] + r * bump * p[2]));
    }
    m.triangles = f;
    return m;
}

/// The hull: stations along x, each a half-ellipse section under a flat deck; quads between
/// stations, the transom and the bow closed by fans (the bow's section is a vertical line).
Mesh hull(double length, double beam, double depth)
{
    Mesh m;
    const int stations = 32, around = 16; // points per section: around + 1, deck edge to deck edge
    for (int i = 0; i <= stations; ++i) {
        const double s = double(i) / stations, x = s * length;
        const double f = s > 0.65 ? (s - 0.65) / 0.35 : 0.0; // 0 aft, 1 at the bow
        const double half = 0.5 * beam * (1 - f * f);
        const double keel = 0.6 * depth * f * f;
        for (int j = 0; j <= around; ++j) {
            const double phi = M_PI * j / around;
            m.points.emplace_back(float(x), float(depth - (depth - keel) * std::sin(phi)),
                                  float(-half * std::cos(phi)));
        }
    }
    const int ring = around + 1;
    auto at = [&](int i, int j) { return Index(i * ring + (j % ring)); };
    for (int i = 0; i < stations; ++i)
        for (int j = 0; j < ring; ++j) { // j = around -> 0: the deck's edge
            const Index a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            m.triangles.emplace_back(a, b, c);
            m.triangles.emplace_back(a, c, d);
        }
    for (int end : {0, stations}) { // transom and bow: fans from the section's centroid
        Vec3s c(0.0f);
        for (int j = 0; j < ring; ++j) c += m.points[at(end, j)];
        m.points.push_back(c / float(ring));
        const Index centre = Index(m.points.size() - 1);
        for (int j = 0; j < ring; ++j) {
            if (end == 0) m.triangles.emplace_back(centre, at(end, j + 1), at(end, j));
            else m.triangles.emplace_back(centre, at(end, j), at(end, j + 1));
        }
    }
    return m;
}

bool writeObj(const Mesh& m, const std::string& path, const char* what)
{
    std::ofstream out(path);
    out << "# " << what << ", written by make_colliders\n";
    for (const Vec3s& p : m.points) out << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
    for (const Vec3I& t : m.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
    if (!out) {
        std::fprintf(stderr, "make_colliders: cannot write %s\n", path.c_str());
        return false;
    }
    std::printf("%s: %zu vertices, %zu triangles\n", path.c_str(), m.points.size(), m.triangles.size());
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

    bool ok = write(revolve(bowl, 0.4, 0.4, 64), "bowl", dir + "/bowl.vdb", voxel) &&
              write(revolve(glass, 0.3, 0.3, 64), "glass", dir + "/glass.vdb", voxel);

    // The flap: 4 cm thick, 0.5 m tall, across the 0.6 m tank, hinged on the floor at x = 1.3.
    for (int n = 1; ok && n <= 49; ++n) {
        const double time = (n - 1) / 24.0;
        const double angle = 20.0 * M_PI / 180.0 * std::sin(2 * M_PI * time / 1.2);
        char name[64];
        std::snprintf(name, sizeof name, "/flap.%04d.vdb", n);
        ok = write(rotatedBox({1.3, 0.25, 0.3}, {0.02, 0.25, 0.36}, angle, {1.3, 0.0, 0.3}),
                   "flap", dir + name, 0.02);
    }
    ok = ok && writeObj(rock({0.8, 0.08, 0.3}, 0.13, 3), dir + "/rock.obj",
                        "rock for scenes/paddle_rock.json");
    ok = ok && writeObj(hull(1.6, 0.4, 0.35), dir + "/hull.obj", "hull for scenes/boat_wake.json");
    return ok ? 0 : 1;
}
