// SPDX-License-Identifier: Apache-2.0
/// @file Liquid.cpp
/// @brief Scene sections `liquid`, `colliders` and `particle_level_set`, and the shapes they list.
#include "scene/SceneJson.h"

#include <cmath>

#include <algorithm>
#include <iterator>

namespace spindrift::scenejson {

namespace {

/// Keys each shape type takes besides "type" and "velocity".
struct ShapeKeys {
    ShapeSpec::Type type;
    std::vector<std::string> required, optional;
};
const ShapeKeys kShapeKeys[] = {
    {ShapeSpec::Type::Box, {"min", "max"}, {}},
    {ShapeSpec::Type::Sphere, {"center", "radius"}, {}},
    {ShapeSpec::Type::Vdb, {"file"}, {"grid"}},
    {ShapeSpec::Type::Mesh, {"file"}, {"open", "thickness"}},
};

} // namespace

ShapeSpec parseShape(const std::string& path, const Json& j, const fs::path& baseDir,
                     const std::vector<std::string>& extraKeys)
{
    ShapeSpec s;
    s.jsonPath = path;
    s.type = getShapeType(path, j, kShapeTypeNames);

    const ShapeKeys& keys =
        *std::find_if(std::begin(kShapeKeys), std::end(kShapeKeys),
                      [&](const ShapeKeys& k) { return k.type == s.type; });
    std::vector<std::string> allowed{"type", "velocity"};
    allowed.insert(allowed.end(), keys.required.begin(), keys.required.end());
    allowed.insert(allowed.end(), keys.optional.begin(), keys.optional.end());
    allowed.insert(allowed.end(), extraKeys.begin(), extraKeys.end());
    checkUnknownKeys(j, path, allowed);
    for (const std::string& key : keys.required) {
        if (!find(j, key)) {
            fail(path, "missing key " + quoteString(key) + " (required for a " +
                           nameOf(s.type, kShapeTypeNames) + ")");
        }
    }

    switch (s.type) {
    case ShapeSpec::Type::Box:
        s.min = getVec3(path, j, "min", s.min);
        s.max = getVec3(path, j, "max", s.max);
        checkBox(path, s.min, s.max);
        break;
    case ShapeSpec::Type::Sphere:
        s.center = getVec3(path, j, "center", s.center);
        s.radius = getNumber(path, j, "radius", s.radius, kPositive);
        break;
    case ShapeSpec::Type::Vdb:
        s.file = resolvePath(baseDir, getString(path, j, "file", s.file));
        s.grid = getString(path, j, "grid", s.grid);
        break;
    case ShapeSpec::Type::Mesh:
        s.file = resolvePath(baseDir, getString(path, j, "file", s.file));
        s.openMesh = getEnum(path, j, "open", s.openMesh, kOpenMeshNames);
        s.thickness = getNumber(path, j, "thickness", s.thickness, kNonNegative);
        if (s.isSequence()) fail(child(path, "file"), "mesh sequences are not supported (give a "
                                                      "single file; VDB sequences are)");
        break;
    }
    s.velocityGiven = find(j, "velocity") != nullptr;
    s.velocity = getVec3(path, j, "velocity", s.velocity);
    return s;
}


namespace {

VolumeControlSpec parseVolumeControl(const Json& liquid)
{
    const std::string path = "liquid.volume_control";
    const Json& j = getObject("liquid", liquid, "volume_control", {"enabled", "time_constant"});
    VolumeControlSpec v;
    v.enabled = getBool(path, j, "enabled", v.enabled);
    v.timeConstant = getNumber(path, j, "time_constant", v.timeConstant, kPositive);
    return v;
}

/// Sources and sinks: shapes active while start <= t < end (sinks take no velocity).
std::vector<LiquidSourceSpec> parseTimedShapes(const std::string& path, const Json* list,
                                               const fs::path& baseDir, bool withVelocity)
{
    std::vector<LiquidSourceSpec> out;
    if (!list) return out;
    if (!list->is_array()) failValue(path, "expected an array", *list);
    for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string p = element(path, i);
        const Json& j = (*list)[i];
        LiquidSourceSpec src;
        src.shape = parseShape(p, j, baseDir, {"start", "end"});
        if (!withVelocity && src.shape.velocityGiven)
            fail(child(p, "velocity"), "a sink takes no velocity");
        src.start = getNumber(p, j, "start", 0.0, kNonNegative);
        src.end = getNumber(p, j, "end", src.end, kNonNegative);
        if (!(src.end > src.start))
            failValue(child(p, "end"), "must be > start (" + formatNumber(src.start) + ")",
                      *find(j, "end"));
        out.push_back(src);
    }
    return out;
}

Json timedShapesToJson(const std::vector<LiquidSourceSpec>& list, bool withVelocity)
{
    Json out = Json::array();
    for (const auto& src : list) {
        Json j = shapeToJson(src.shape);
        if (!withVelocity) j.erase("velocity");
        j["start"] = src.start;
        if (!std::isinf(src.end)) j["end"] = src.end;
        out.push_back(j);
    }
    return out;
}

} // namespace

Json shapeToJson(const ShapeSpec& s)
{
    Json j;
    j["type"] = nameOf(s.type, kShapeTypeNames);
    switch (s.type) {
    case ShapeSpec::Type::Box:
        j["min"] = s.min;
        j["max"] = s.max;
        break;
    case ShapeSpec::Type::Sphere:
        j["center"] = s.center;
        j["radius"] = s.radius;
        break;
    case ShapeSpec::Type::Vdb:
        j["file"] = s.file;
        j["grid"] = s.grid;
        break;
    case ShapeSpec::Type::Mesh:
        j["file"] = s.file;
        j["open"] = nameOf(s.openMesh, kOpenMeshNames);
        j["thickness"] = s.thickness;
        break;
    }
    j["velocity"] = s.velocity;
    return j;
}

std::vector<ShapeSpec> parseShapes(const std::string& path, const Json* list,
                                   const fs::path& baseDir)
{
    std::vector<ShapeSpec> shapes;
    if (!list) return shapes;
    if (!list->is_array()) failValue(path, "expected an array of shapes", *list);
    for (std::size_t i = 0; i < list->size(); ++i) {
        shapes.push_back(parseShape(element(path, i), (*list)[i], baseDir));
    }
    return shapes;
}

Json shapesToJson(const std::vector<ShapeSpec>& shapes)
{
    Json list = Json::array();
    for (const ShapeSpec& s : shapes) list.push_back(shapeToJson(s));
    return list;
}


LiquidSpec parseLiquid(const Json& root, const fs::path& baseDir)
{
    const Json& liquid =
        getObject("", root, "liquid", {"initial", "sources", "sinks", "volume_control"});
    LiquidSpec l;
    l.initial = parseShapes("liquid.initial", find(liquid, "initial"), baseDir);
    l.sources = parseTimedShapes("liquid.sources", find(liquid, "sources"), baseDir, true);
    l.sinks = parseTimedShapes("liquid.sinks", find(liquid, "sinks"), baseDir, false);
    l.volumeControl = parseVolumeControl(liquid);
    return l;
}

Json liquidToJson(const LiquidSpec& l)
{
    return {{"initial", shapesToJson(l.initial)},
            {"sources", timedShapesToJson(l.sources, true)},
            {"sinks", timedShapesToJson(l.sinks, false)},
            {"volume_control", {{"enabled", l.volumeControl.enabled},
                                {"time_constant", l.volumeControl.timeConstant}}}};
}

PlsSpec parsePls(const Json& root)
{
    const std::string path = "particle_level_set";
    const Json& j = getObject("", root, path,
                              {"enabled", "particles_per_cell", "reseed_frames",
                               "removed_particles"});
    PlsSpec s;
    s.enabled = getBool(path, j, "enabled", s.enabled);
    s.particlesPerCell = getInt(path, j, "particles_per_cell", s.particlesPerCell, kAtLeastOne);
    s.reseedFrames = getInt(path, j, "reseed_frames", s.reseedFrames, kNonNegative);
    s.removedParticles = getBool(path, j, "removed_particles", s.removedParticles);
    return s;
}

Json plsToJson(const PlsSpec& s)
{
    return {{"enabled", s.enabled},
            {"particles_per_cell", s.particlesPerCell},
            {"reseed_frames", s.reseedFrames},
            {"removed_particles", s.removedParticles}};
}

} // namespace spindrift::scenejson
