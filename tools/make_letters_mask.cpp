// SPDX-License-Identifier: Apache-2.0
/// @file make_letters_mask.cpp
/// @brief Writes scenes/assets/letters.vdb: the target-density factor grid "density" of
/// scenes/fig2_letters.json (the paper's Fig. 2): 5 inside the strokes of the letters "SPH",
/// 1 elsewhere (the grid's background), with a one-voxel smooth edge.
///
/// Usage: make_letters_mask OUT.vdb   (built by CMake as the target of the same name)
#include <openvdb/openvdb.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

using Seg = std::array<double, 4>; // x0, y0, x1, y1 in letter units (0..0.6 wide, 0..1 tall)

/// Block capitals as strokes.
const std::vector<std::vector<Seg>> kLetters = {
    // S
    {{0.6, 1, 0, 1}, {0, 1, 0, 0.5}, {0, 0.5, 0.6, 0.5}, {0.6, 0.5, 0.6, 0}, {0.6, 0, 0, 0}},
    // P
    {{0, 0, 0, 1}, {0, 1, 0.6, 1}, {0.6, 1, 0.6, 0.5}, {0.6, 0.5, 0, 0.5}},
    // H
    {{0, 0, 0, 1}, {0.6, 0, 0.6, 1}, {0, 0.5, 0.6, 0.5}},
};

double segmentDistance(double px, double py, const Seg& s)
{
    const double dx = s[2] - s[0], dy = s[3] - s[1];
    const double len2 = dx * dx + dy * dy;
    double t = len2 > 0 ? ((px - s[0]) * dx + (py - s[1]) * dy) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    const double ex = s[0] + t * dx - px, ey = s[1] + t * dy - py;
    return std::sqrt(ex * ex + ey * ey);
}

} // namespace

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_letters_mask OUT.vdb\n");
        return 2;
    }
    openvdb::initialize();
    // World layout (m): letters 0.15 m tall, 0.09 m wide, 0.06 m apart, bottom-left at
    // (0.1, 0.1); strokes 0.024 m thick; the slab's full depth in z (0..0.1).
    const double voxel = 0.005, height = 0.15, x0 = 0.1, y0 = 0.1, pitch = 0.15,
                 halfThick = 0.012, depth = 0.1;
    auto grid = openvdb::FloatGrid::create(1.0f);
    grid->setName("density");
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
    grid->insertMeta("description", openvdb::StringMetadata(
                                        "target density factor: 5 in the letters SPH, 1 outside"));
    auto acc = grid->getAccessor();
    const int nx = int(std::ceil((x0 + pitch * 3 + 0.1) / voxel));
    const int ny = int(std::ceil((y0 + height + 0.1) / voxel));
    const int nz = int(std::ceil(depth / voxel));
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < ny; ++j) {
            const openvdb::Vec3d w = grid->indexToWorld(openvdb::Coord(i, j, 0));
            double d = 1e9;
            for (size_t l = 0; l < kLetters.size(); ++l) {
                const double lx = (w.x() - x0 - double(l) * pitch) / height;
                const double ly = (w.y() - y0) / height;
                for (const Seg& s : kLetters[l]) d = std::min(d, segmentDistance(lx, ly, s) * height);
            }
            // 1 outside, 5 inside, linear over one voxel across the stroke's edge.
            const double inside = std::clamp((halfThick - d) / voxel + 0.5, 0.0, 1.0);
            if (inside <= 0) continue;
            for (int k = 0; k <= nz; ++k)
                acc.setValue(openvdb::Coord(i, j, k), float(1.0 + 4.0 * inside));
        }
    grid->pruneGrid();
    openvdb::io::File(argv[1]).write({grid});
    std::printf("%s: grid \"density\", %llu active voxels\n", argv[1],
                (unsigned long long)grid->activeVoxelCount());
    return 0;
}
