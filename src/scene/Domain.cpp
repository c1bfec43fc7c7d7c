// SPDX-License-Identifier: Apache-2.0
/// @file Domain.cpp
/// @brief Scene sections `domain`, `time`, `physics` and `solver`.
#include "scene/SceneJson.h"

#include <algorithm>
#include <iterator>

namespace spindrift::scenejson {

namespace {
constexpr int kMinCellsPerAxis = 4;
} // namespace

DomainSpec parseDomain(const Json& root)
{
    const std::string path = "domain";
    const Json& j = getObject("", root, path, {"min", "max", "voxel_size", "boundary", "follow"});
    DomainSpec d;
    d.min = getVec3(path, j, "min", d.min);
    d.max = getVec3(path, j, "max", d.max);
    d.voxelSize = getNumber(path, j, "voxel_size", d.voxelSize, kPositive);
    const std::vector<std::string> sides(std::begin(kSideNames), std::end(kSideNames));
    const Json& b = getObject(path, j, "boundary", sides);
    for (int s = 0; s < 6; ++s) {
        d.boundary[s] =
            getEnum(child(path, "boundary"), b, sides[s], d.boundary[s], kBoundaryNames);
    }
    if (find(j, "follow")) {
        const std::string fp = child(path, "follow");
        const Json& f = getObject(path, j, "follow", {"translate", "collider"});
        d.follow.translate = parseKeys<4>(child(fp, "translate"), find(f, "translate"), "[t, x, y, z]");
        d.follow.collider = getString(fp, f, "collider", "");
        if (find(f, "collider") && d.follow.collider.empty())
            failValue(child(fp, "collider"), "expected a collider's name", *find(f, "collider"));
        if (d.follow.translate.empty() == d.follow.collider.empty())
            fail(fp, "give either \"translate\" keys or a \"collider\" name");
    }
    checkBox(path, d.min, d.max);
    for (int a = 0; a < 3; ++a) {
        const double extent = d.max[a] - d.min[a], cells = extent / d.voxelSize;
        if (cells < kMinCellsPerAxis * (1 - 1e-9)) { // tolerate 0.04 / 0.01 = 3.9999999999999996
            fail(path, "fewer than " + std::to_string(kMinCellsPerAxis) + " cells along " +
                           "xyz"[a] + " (extent " + formatNumber(extent, 6) + " / voxel_size " +
                           formatNumber(d.voxelSize) + " = " + formatNumber(cells, 6) + " cells)");
        }
        // OpenVDB indexes cells with 32-bit coordinates; bands and ghost cells need room too.
        constexpr double kMaxCellsPerAxis = double(1 << 28);
        if (!(cells <= kMaxCellsPerAxis)) {
            fail(path, "more than 2^28 cells along " + std::string(1, "xyz"[a]) + " (extent " +
                           formatNumber(extent, 6) + " / voxel_size " +
                           formatNumber(d.voxelSize) + "): beyond a 32-bit index space");
        }
    }
    return d;
}

TimeSpec parseTime(const Json& root)
{
    const std::string path = "time";
    const Json& j = getObject("", root, path, {"fps", "frames", "cfl", "max_substeps", "max_cfl",
                                                   "approach_cfl"});
    TimeSpec t;
    t.fps = getNumber(path, j, "fps", t.fps, kPositive);
    t.frames = getInt(path, j, "frames", t.frames, kAtLeastOne);
    t.cfl = getNumber(path, j, "cfl", t.cfl, kPositive);
    t.maxSubsteps = getInt(path, j, "max_substeps", t.maxSubsteps, kAtLeastOne);
    t.maxCfl = getNumber(path, j, "max_cfl", t.maxCfl, Limit{0, true, 100, false});
    t.approachCfl = getNumber(path, j, "approach_cfl", t.approachCfl, kNonNegative);
    return t;
}

PhysicsSpec parsePhysics(const Json& root)
{
    const std::string path = "physics";
    const Json& j = getObject("", root, path, {"gravity", "density", "vorticity", "wall_friction"});
    PhysicsSpec p;
    p.gravity = getVec3(path, j, "gravity", p.gravity);
    p.density = getNumber(path, j, "density", p.density, kPositive);
    p.vorticity = getNumber(path, j, "vorticity", p.vorticity, kNonNegative);
    p.wallFriction = getNumber(path, j, "wall_friction", p.wallFriction, kUnitInterval);
    return p;
}

SolverSpec parseSolver(const Json& root)
{
    const std::string path = "solver";
    const Json& j = getObject("", root, path,
                              {"velocity_advection", "maccormack_band", "pressure_tolerance",
                               "pressure_max_iterations", "preconditioner", "extrapolation_cells",
                               "trace_step_cells", "air_projection"});
    SolverSpec s;
    s.velocityAdvection =
        getEnum(path, j, "velocity_advection", s.velocityAdvection, kAdvectionNames);
    s.maccormackBand = getInt(path, j, "maccormack_band", s.maccormackBand, kNonNegative);
    s.pressureTolerance =
        getNumber(path, j, "pressure_tolerance", s.pressureTolerance, kOpenUnitInterval);
    s.pressureMaxIterations =
        getInt(path, j, "pressure_max_iterations", s.pressureMaxIterations, kAtLeastOne);
    s.preconditioner = getEnum(path, j, "preconditioner", s.preconditioner, kPreconditionerNames);
    s.extrapolationCells =
        getInt(path, j, "extrapolation_cells", s.extrapolationCells, kNonNegative);
    s.traceStepCells =
        getNumber(path, j, "trace_step_cells", s.traceStepCells, Limit{0, true, 8, false});
    s.airProjection = getBool(path, j, "air_projection", s.airProjection);
    return s;
}

Json domainToJson(const DomainSpec& d)
{
    Json boundary;
    for (int s = 0; s < 6; ++s)
        boundary[kSideNames[s]] =
            nameOf(d.seaSide[s] ? BoundaryType::Open : d.boundary[s], kBoundaryNames);
    Json j{{"min", d.min}, {"max", d.max}, {"voxel_size", d.voxelSize}, {"boundary", boundary}};
    if (!d.follow.translate.empty()) j["follow"] = {{"translate", d.follow.translate}};
    if (!d.follow.collider.empty()) j["follow"] = {{"collider", d.follow.collider}};
    return j;
}

Json timeToJson(const TimeSpec& t)
{
    return {{"fps", t.fps}, {"frames", t.frames}, {"cfl", t.cfl}, {"max_substeps", t.maxSubsteps},
            {"max_cfl", t.maxCfl}, {"approach_cfl", t.approachCfl}};
}

Json physicsToJson(const PhysicsSpec& p)
{
    return {{"gravity", p.gravity}, {"density", p.density}, {"vorticity", p.vorticity},
            {"wall_friction", p.wallFriction}};
}

Json solverToJson(const SolverSpec& s)
{
    return {{"velocity_advection", nameOf(s.velocityAdvection, kAdvectionNames)},
            {"maccormack_band", s.maccormackBand},
            {"pressure_tolerance", s.pressureTolerance},
            {"pressure_max_iterations", s.pressureMaxIterations},
            {"preconditioner", nameOf(s.preconditioner, kPreconditionerNames)},
            {"extrapolation_cells", s.extrapolationCells},
            {"trace_step_cells", s.traceStepCells},
            {"air_projection", s.airProjection}};
}

} // namespace spindrift::scenejson
