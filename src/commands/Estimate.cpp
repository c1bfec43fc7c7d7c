// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Estimate.h>

#include <spindrift/Assets.h>
#include <spindrift/Shapes.h>

#include "core/Colliders.h"
#include "core/Fields.h"
#include "sph/Sph.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace spindrift {

namespace {

constexpr double kPi = 3.14159265358979323846;
/// Bytes per liquid cell: phi, MAC velocity, pressure, index, 7-point matrix (84 B) and its IC
/// factor (96 B), five CG vectors; measured by the poisson probe at 84 + 96 B/row for A and IC.
constexpr double kBytesPerLiquidCell = 4 + 12 + 4 + 4 + 84 + 96 + 5 * 8;
/// Bytes per band cell: phi and velocity plus leaf overhead.
constexpr double kBytesPerBandCell = 24;
constexpr double kBandHalfWidth = 4;
/// Bytes per SPH particle: the store and the SPH grids (50 B measured by `spindrift bench`), the
/// substep's scratch (33 B), and a margin for the solve's vectors.
constexpr double kBytesPerSphParticle = 120;

struct VolumeArea {
    double volume = 0, area = 0;
};

VolumeArea clippedBox(const ShapeSpec& s, const DomainSpec& d)
{
    double e[3];
    for (int a = 0; a < 3; ++a)
        e[a] = std::max(0.0, std::min(s.max[a], d.max[a]) - std::max(s.min[a], d.min[a]));
    return {e[0] * e[1] * e[2], 2 * (e[0] * e[1] + e[1] * e[2] + e[0] * e[2])};
}

} // namespace

CellEstimate estimateScene(const Scene& scene)
{
    checkColliderInput(scene);
    // The SPH target mask is read now, so `check` and `run` refuse a missing file or grid before
    // any frame is simulated.
    if (scene.spray.enabled()) sph::TargetDensity mask(scene.spray.targetDensity);
    CellEstimate est;
    const DomainSpec& d = scene.domain;
    const double dx = d.voxelSize, cell = dx * dx * dx;
    est.domainCells = 1;
    for (int a = 0; a < 3; ++a) est.domainCells *= std::round((d.max[a] - d.min[a]) / dx);
    const double bandWidth = 2 * kBandHalfWidth + extrapolationCells(scene);

    auto accumulate = [&](const ShapeSpec& s, double& interior, double& band) {
        VolumeArea va;
        switch (s.type) {
        case ShapeSpec::Type::Box: va = clippedBox(s, d); break;
        case ShapeSpec::Type::Sphere:
            va = {4.0 / 3.0 * kPi * std::pow(s.radius, 3), 4 * kPi * s.radius * s.radius};
            break;
        case ShapeSpec::Type::Mesh: {
            const AssetInfo info = inspectMesh(s, &va.area);
            if (!info.worldBounds.empty()) va.volume = info.worldBounds.volume();
            break;
        }
        case ShapeSpec::Type::Ocean: {
            // Simulated cells: the sea's depth, or only its active band (liquid.active_depth).
            const double area = (d.max[0] - d.min[0]) * (d.max[2] - d.min[2]);
            double depth = s.ocean.level - d.min[1];
            if (scene.liquid.activeDepth > 0) depth = std::min(depth, scene.liquid.activeDepth);
            va = {area * depth, area};
            break;
        }
        case ShapeSpec::Type::Vdb: {
            // The asset's band voxels give its area; its bounds bound its volume from above.
            ShapeSpec first = s;
            first.file = s.sequenceFile(s.startFrame);
            const AssetInfo info = inspectAsset(first);
            const double adx = info.voxelSize;
            va.area = double(info.activeVoxels) * adx * adx * adx / (2 * kBandHalfWidth * adx);
            if (!info.worldBounds.empty()) va.volume = info.worldBounds.volume();
            break;
        }
        }
        interior += va.volume / cell;
        band += va.area / (dx * dx) * bandWidth;
    };
    for (const ShapeSpec& s : scene.liquid.initial) accumulate(s, est.liquidCells, est.bandCells);
    double colliderInterior = 0;
    for (const ShapeSpec& s : scene.colliders) accumulate(s, colliderInterior, est.colliderCells);

    if (scene.spray.enabled()) {
        const double duration = scene.time.frames / scene.time.fps;
        for (const SphShapeSpec& sp : scene.spray.initial) {
            if (sp.type == SphShapeSpec::Type::Points) {
                est.sphParticles += double(sp.positions.size());
                continue;
            }
            double interior = 0, band = 0;
            accumulate(sp.shape, interior, band);
            est.sphParticles += interior * sp.particlesPerCell;
        }
        for (const SphShapeSpec& sp : scene.spray.sources)
            est.sphParticles += sp.rate * std::max(0.0, std::min(sp.end, duration) - sp.start);
        est.sphCells = 2 * est.sphParticles / scene.spray.targetParticlesPerCell;
    }

    est.memoryMB = 1.3 * (est.liquidCells * kBytesPerLiquidCell +
                          (est.bandCells + est.colliderCells) * kBytesPerBandCell +
                          est.sphParticles * kBytesPerSphParticle) / 1048576.0 +
                   64.0;
    return est;
}

void checkLimits(const CellEstimate& e, double maxCells, double maxMemoryMB)
{
    if (maxMemoryMB <= 0) {
        const double pages = double(sysconf(_SC_PHYS_PAGES)), page = double(sysconf(_SC_PAGESIZE));
        maxMemoryMB = 0.8 * pages * page / 1048576.0;
    }
    char msg[256];
    // Written so that a NaN estimate is refused too.
    if (!(e.activeCells() <= maxCells)) {
        std::snprintf(msg, sizeof(msg),
                      "scene: estimated %.3g active cells (liquid %.3g, bands %.3g) exceed "
                      "--max-cells %.3g; coarsen domain.voxel_size or raise --max-cells",
                      e.activeCells(), e.liquidCells, e.bandCells + e.colliderCells, maxCells);
        throw InputError(msg);
    }
    if (!(e.memoryMB <= maxMemoryMB)) {
        std::snprintf(msg, sizeof(msg),
                      "scene: estimated memory %.0f MB exceeds the limit of %.0f MB; coarsen "
                      "domain.voxel_size or raise --max-memory",
                      e.memoryMB, maxMemoryMB);
        throw InputError(msg);
    }
}

} // namespace spindrift
