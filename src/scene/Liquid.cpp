// SPDX-License-Identifier: Apache-2.0
/// @file Liquid.cpp
/// @brief Scene sections `liquid`, `colliders` and `particle_level_set`, and the shapes they list.
#include "scene/SceneJson.h"

#include "core/Ocean.h"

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
    {ShapeSpec::Type::Ocean, {"level"}, {"waves"}},
};

Vec3 horizontalDirection(const std::string& path, const Json& j, const char* key, Vec3 def)
{
    Vec3 d = getVec3(path, j, key, def);
    if (d[1] != 0) failValue(child(path, key), "must be horizontal (y = 0)", *find(j, key));
    const double n = std::hypot(d[0], d[2]);
    if (!(n > 0)) failValue(child(path, key), "must not be zero", *find(j, key));
    return {d[0] / n, 0.0, d[2] / n};
}

SpectrumSpec parseSpectrum(const std::string& path, const Json& j)
{
    checkUnknownKeys(j, path,
                     {"type", "model", "wind_speed", "wind_direction", "fetch", "peak_period",
                      "gamma", "spreading", "significant_height", "patch_size", "resolution",
                      "seed", "chop", "min_wavelength", "max_wavelength"});
    SpectrumSpec s;
    s.model = getEnum(path, j, "model", s.model, kSpectrumModelNames);
    s.windSpeed = getNumber(path, j, "wind_speed", s.windSpeed, kPositive);
    if (find(j, "wind_direction"))
        s.windDirection = horizontalDirection(path, j, "wind_direction", s.windDirection);
    s.fetch = getNumber(path, j, "fetch", s.fetch, kNonNegative);
    s.peakPeriod = getNumber(path, j, "peak_period", s.peakPeriod, kNonNegative);
    if (s.model == SpectrumSpec::Model::Jonswap && s.fetch == 0 && s.peakPeriod == 0)
        fail(path, "a jonswap spectrum needs \"fetch\" or \"peak_period\"");
    s.gamma = getNumber(path, j, "gamma", s.gamma, kAtLeastOne);
    s.spreading = getNumber(path, j, "spreading", s.spreading, kPositive);
    s.significantHeight = getNumber(path, j, "significant_height", s.significantHeight, kNonNegative);
    s.patchSize = getNumber(path, j, "patch_size", s.patchSize, kNonNegative);
    s.resolution = getInt(path, j, "resolution", s.resolution, Limit{8, false, 1024, false});
    if (s.resolution % 2 != 0)
        failValue(child(path, "resolution"), "must be even", *find(j, "resolution"));
    s.seed = std::uint64_t(getInt(path, j, "seed", int(s.seed), kNonNegative));
    s.chop = getNumber(path, j, "chop", s.chop, kUnitInterval);
    s.minWavelength = getNumber(path, j, "min_wavelength", s.minWavelength, kNonNegative);
    s.maxWavelength = getNumber(path, j, "max_wavelength", s.maxWavelength, kNonNegative);
    if (s.maxWavelength > 0 && !(s.maxWavelength > s.minWavelength))
        failValue(child(path, "max_wavelength"), "must exceed min_wavelength",
                  *find(j, "max_wavelength"));
    return s;
}

WaveSpec parseWave(const std::string& path, const Json& j)
{
    WaveSpec w;
    w.type = getShapeType(path, j, kWaveTypeNames);
    if (w.type == WaveSpec::Type::Spectrum) {
        w.spectrum = parseSpectrum(path, j);
        return w;
    }
    const bool solitary = w.type == WaveSpec::Type::Solitary;
    if (solitary) checkUnknownKeys(j, path, {"type", "height", "x0", "direction"});
    else checkUnknownKeys(j, path, {"type", "height", "wavelength", "direction", "phase"});
    for (const char* key : solitary ? std::vector<const char*>{"height"}
                                    : std::vector<const char*>{"height", "wavelength"})
        if (!find(j, key)) fail(path, std::string("missing key \"") + key + "\"");
    w.height = getNumber(path, j, "height", w.height, kPositive);
    w.x0 = getNumber(path, j, "x0", w.x0);
    w.wavelength = getNumber(path, j, "wavelength", w.wavelength, kPositive);
    w.phase = getNumber(path, j, "phase", w.phase);
    if (find(j, "direction")) w.direction = horizontalDirection(path, j, "direction", w.direction);
    return w;
}

OceanSpec parseOcean(const std::string& path, const Json& j)
{
    OceanSpec o;
    o.level = getNumber(path, j, "level", o.level);
    const std::string wp = child(path, "waves");
    if (const Json* waves = find(j, "waves")) {
        if (!waves->is_array()) failValue(wp, "expected an array of waves", *waves);
        for (std::size_t i = 0; i < waves->size(); ++i)
            o.waves.push_back(parseWave(element(wp, i), (*waves)[i]));
    }
    return o;
}

} // namespace

ShapeSpec parseShape(const std::string& path, const Json& j, const fs::path& baseDir,
                     const std::vector<std::string>& extraKeys)
{
    ShapeSpec s;
    s.jsonPath = path;
    // An ocean is an initial liquid only: elsewhere the type is not offered.
    s.type = path.rfind("liquid.initial", 0) == 0 ? getShapeType(path, j, kShapeTypeNames)
                                                  : getShapeType(path, j, kSolidShapeTypeNames);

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
    case ShapeSpec::Type::Ocean:
        if (find(j, "velocity"))
            fail(child(path, "velocity"), "an ocean's velocity comes from its waves");
        s.ocean = parseOcean(path, j);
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
    const Json& j = getObject("liquid", liquid, "volume_control", {"enabled", "time_constant", "max_error", "warn_error"});
    VolumeControlSpec v;
    v.enabled = getBool(path, j, "enabled", v.enabled);
    v.timeConstant = getNumber(path, j, "time_constant", v.timeConstant, kPositive);
    v.maxError = getNumber(path, j, "max_error", v.maxError, kNonNegative);
    v.warnError = getNumber(path, j, "warn_error", v.warnError, kNonNegative);
    return v;
}

constexpr const char* kLayerSideNames[] = {"x-", "x+", "z-", "z+"};

BoundaryLayerSpec parseBoundaryLayer(const Json& liquid)
{
    const std::string path = "liquid.boundary_layer";
    BoundaryLayerSpec b;
    if (!find(liquid, "boundary_layer")) return b;
    const Json& j = getObject("liquid", liquid, "boundary_layer", {"width", "sides", "time_constant"});
    b.width = getNumber(path, j, "width", b.width, kPositive);
    if (!find(j, "width")) fail(child(path, "width"), "missing (the layer's width, m)");
    b.timeConstant = getNumber(path, j, "time_constant", b.timeConstant, kPositive);
    const Json* sides = find(j, "sides");
    const std::string sp = child(path, "sides");
    if (!sides) fail(sp, "missing (any of \"x-\", \"x+\", \"z-\", \"z+\")");
    if (!sides->is_array() || sides->empty())
        failValue(sp, "a non-empty array of \"x-\", \"x+\", \"z-\", \"z+\"", *sides);
    for (std::size_t i = 0; i < sides->size(); ++i) {
        const Json& v = (*sides)[i];
        int found = -1;
        for (int k = 0; k < 4; ++k)
            if (v.is_string() && v.get<std::string>() == kLayerSideNames[k]) found = k;
        if (found < 0) failValue(element(sp, i), "one of \"x-\", \"x+\", \"z-\", \"z+\"", v);
        if (b.sides[found]) fail(element(sp, i), "names a side twice");
        b.sides[found] = true;
    }
    return b;
}

Json boundaryLayerToJson(const BoundaryLayerSpec& b)
{
    Json sides = Json::array();
    for (int k = 0; k < 4; ++k)
        if (b.sides[k]) sides.push_back(kLayerSideNames[k]);
    return {{"width", b.width}, {"sides", sides}, {"time_constant", b.timeConstant}};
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
    case ShapeSpec::Type::Ocean: {
        j["level"] = s.ocean.level;
        Json waves = Json::array();
        for (const WaveSpec& w : s.ocean.waves) {
            if (w.type == WaveSpec::Type::Spectrum) {
                const SpectrumSpec& p = w.spectrum;
                waves.push_back({{"type", nameOf(w.type, kWaveTypeNames)},
                                 {"model", nameOf(p.model, kSpectrumModelNames)},
                                 {"wind_speed", p.windSpeed},
                                 {"wind_direction", p.windDirection},
                                 {"fetch", p.fetch},
                                 {"peak_period", p.peakPeriod},
                                 {"gamma", p.gamma},
                                 {"spreading", p.spreading},
                                 {"significant_height", p.significantHeight},
                                 {"patch_size", p.patchSize},
                                 {"resolution", p.resolution},
                                 {"seed", p.seed},
                                 {"chop", p.chop},
                                 {"min_wavelength", p.minWavelength},
                                 {"max_wavelength", p.maxWavelength}});
                continue;
            }
            Json jw{{"type", nameOf(w.type, kWaveTypeNames)}, {"height", w.height},
                    {"direction", w.direction}};
            if (w.type == WaveSpec::Type::Solitary) jw["x0"] = w.x0;
            else { jw["wavelength"] = w.wavelength; jw["phase"] = w.phase; }
            waves.push_back(jw);
        }
        j["waves"] = waves;
        return j;
    }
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
    const Json& liquid = getObject("", root, "liquid",
                                   {"initial", "sources", "sinks", "volume_control", "active_depth",
                                    "boundary_layer"});
    LiquidSpec l;
    l.initial = parseShapes("liquid.initial", find(liquid, "initial"), baseDir);
    l.sources = parseTimedShapes("liquid.sources", find(liquid, "sources"), baseDir, true);
    l.sinks = parseTimedShapes("liquid.sinks", find(liquid, "sinks"), baseDir, false);
    l.volumeControl = parseVolumeControl(liquid);
    l.activeDepth = getNumber("liquid", liquid, "active_depth", l.activeDepth, kNonNegative);
    l.boundaryLayer = parseBoundaryLayer(liquid);
    return l;
}

bool hasOcean(const LiquidSpec& liquid)
{
    return std::any_of(liquid.initial.begin(), liquid.initial.end(),
                       [](const ShapeSpec& s) { return s.type == ShapeSpec::Type::Ocean; });
}

void resolveOceans(LiquidSpec& liquid, DomainSpec& domain, const PhysicsSpec& physics)
{
    const auto& g = physics.gravity;
    if (liquid.activeDepth > 0 && !hasOcean(liquid))
        fail("liquid.active_depth", "needs an ocean in liquid.initial (the band lies under its "
                                    "still level)");
    if (liquid.boundaryLayer.enabled()) {
        const BoundaryLayerSpec& b = liquid.boundaryLayer;
        if (!hasOcean(liquid))
            fail("liquid.boundary_layer", "needs an ocean in liquid.initial (the layers relax "
                                          "toward its sea)");
        // An open side behind a layer opens onto the sea (p = 0 beyond it would drain the sea
        // out through the layer): a wall whose faces move with the sea.
        constexpr int kDomainSide[4] = {0, 1, 4, 5}; // x-, x+, z-, z+ in domain.boundary
        for (int k = 0; k < 4; ++k)
            if (b.sides[k] && domain.boundary[kDomainSide[k]] == BoundaryType::Open) {
                domain.boundary[kDomainSide[k]] = BoundaryType::Wall;
                domain.seaSide[kDomainSide[k]] = true;
            }
        // Layers on opposite sides must leave a working zone between them.
        for (int axis : {0, 2}) {
            const int k = axis == 0 ? 0 : 2;
            const int n = int(b.sides[k]) + int(b.sides[k + 1]);
            const double extent = domain.max[axis] - domain.min[axis];
            if (n > 0 && !(n * b.width < extent))
                fail("liquid.boundary_layer.width",
                     "leaves no working zone along " + std::string(axis == 0 ? "x" : "z") +
                         " (the domain is " + formatNumber(extent) + " m; " + std::to_string(n) +
                         " layer(s) of " + formatNumber(b.width) + " m)");
        }
    }
    for (ShapeSpec& s : liquid.initial) {
        if (s.type != ShapeSpec::Type::Ocean) continue;
        OceanSpec& o = s.ocean;
        if (g[0] != 0 || g[2] != 0 || !(g[1] < 0))
            fail(child(s.jsonPath, "type"), "an ocean needs gravity along -y (physics.gravity)");
        if (!(o.level > domain.min[1] && o.level < domain.max[1]))
            fail(child(s.jsonPath, "level"), "must lie inside the domain's y range (" +
                                                 formatNumber(domain.min[1]) + ", " +
                                                 formatNumber(domain.max[1]) + ")");
        o.floor = domain.min[1];
        o.gravity = -g[1];
        const double h = o.level - o.floor;
        for (std::size_t i = 0; i < o.waves.size(); ++i) {
            const WaveSpec& w = o.waves[i];
            const std::string wp = element(child(s.jsonPath, "waves"), i);
            // McCowan's limit: a solitary wave higher than 0.78 h breaks at once.
            if (w.type == WaveSpec::Type::Solitary && w.height > 0.78 * h)
                fail(child(wp, "height"), "must be at most 0.78 x the depth (" + formatNumber(h) +
                                              " m): higher solitary waves break at once");
            if ((w.type == WaveSpec::Type::Linear || w.type == WaveSpec::Type::Stokes) &&
                w.height > w.wavelength / 7)
                fail(child(wp, "height"), "must be at most wavelength / 7 (the steepest "
                                          "Stokes wave)");
        }
        if (liquid.activeDepth > 0) {
            // The band must hold the troughs, with two cells to spare above its floor.
            const double trough = o.level + OceanField(o).minElevation();
            if (!(trough - (o.level - liquid.activeDepth) >= 2 * domain.voxelSize))
                fail("liquid.active_depth", "must exceed the deepest trough (" +
                                                formatNumber(o.level - trough) +
                                                " m under the level) by two cells");
        }
        // The sea spans the domain horizontally and rises from the floor; the clip to the domain
        // (and the extension through walls) treats it as this box.
        s.min = {domain.min[0], domain.min[1], domain.min[2]};
        s.max = {domain.max[0], domain.max[1], domain.max[2]};
    }
}

Json liquidToJson(const LiquidSpec& l)
{
    Json j = {{"initial", shapesToJson(l.initial)},
            {"sources", timedShapesToJson(l.sources, true)},
            {"sinks", timedShapesToJson(l.sinks, false)},
            {"volume_control", {{"enabled", l.volumeControl.enabled},
                                {"time_constant", l.volumeControl.timeConstant},
                                {"max_error", l.volumeControl.maxError},
                                {"warn_error", l.volumeControl.warnError}}},
            {"active_depth", l.activeDepth}};
    if (l.boundaryLayer.enabled()) j["boundary_layer"] = boundaryLayerToJson(l.boundaryLayer);
    return j;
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
