// SPDX-License-Identifier: Apache-2.0
/// @file Spray.cpp
/// @brief Scene section `spray`: removed negative particles, and the diffuse SPH solver that
/// moves them (its particles, sources and density target).
#include "scene/SceneJson.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace spindrift::scenejson {

namespace {

SphShapeSpec parseSphShape(const std::string& path, const Json& j, const fs::path& baseDir,
                           bool source)
{
    SphShapeSpec s;
    s.jsonPath = path;
    s.type = getShapeType(path, j, kSphShapeNames);
    if (source && (s.type == SphShapeSpec::Type::Points || s.type == SphShapeSpec::Type::Vdb))
        failValue(child(path, "type"), "a source is a \"box\" or a \"sphere\"", j["type"]);

    if (s.type == SphShapeSpec::Type::Points) {
        checkUnknownKeys(j, path, {"type", "positions", "velocity"});
        const Json* list = find(j, "positions");
        const std::string lp = child(path, "positions");
        if (!list) fail(path, "missing key \"positions\" (required for points)");
        if (!list->is_array() || list->empty())
            failValue(lp, "expected a non-empty array of [x, y, z] positions", *list);
        for (std::size_t i = 0; i < list->size(); ++i) {
            Json holder = Json::object();
            holder["p"] = (*list)[i];
            s.positions.push_back(getVec3(element(lp, i), holder, "p", {}));
        }
    } else {
        const std::vector<std::string> extra =
            source ? std::vector<std::string>{"rate", "start", "end"}
                   : std::vector<std::string>{"particles_per_cell"};
        Json shape = j;
        if (s.type == SphShapeSpec::Type::Vdb && !find(j, "grid")) shape["grid"] = "surface";
        s.shape = parseShape(path, shape, baseDir, extra);
        if (source) {
            if (!find(j, "rate")) fail(path, "missing key \"rate\" (particles per second)");
            s.rate = getNumber(path, j, "rate", s.rate, kPositive);
            s.start = getNumber(path, j, "start", 0.0, kNonNegative);
            s.end = getNumber(path, j, "end", s.end, kNonNegative);
            // Without "end" (1e30 by default) a start at or past it is the key to name: there is
            // no "end" value to show.
            if (!(s.end > s.start) && !find(j, "end"))
                failValue(child(path, "start"),
                          "must be < end (" + formatNumber(s.end) + " when not given)",
                          *find(j, "start"));
            if (!(s.end > s.start))
                failValue(child(path, "end"), "must be > start (" + formatNumber(s.start) + ")",
                          *find(j, "end"));
        } else {
            s.particlesPerCell =
                getInt(path, j, "particles_per_cell", s.particlesPerCell, kAtLeastOne);
        }
    }
    s.velocity = getVec3(path, j, "velocity", s.velocity);
    s.shape.velocity = s.velocity;
    return s;
}

std::vector<SphShapeSpec> parseSphShapes(const std::string& path, const Json* list,
                                         const fs::path& baseDir, bool source)
{
    std::vector<SphShapeSpec> out;
    if (!list) return out;
    if (!list->is_array()) failValue(path, "expected an array", *list);
    for (std::size_t i = 0; i < list->size(); ++i)
        out.push_back(parseSphShape(element(path, i), (*list)[i], baseDir, source));
    return out;
}

TargetDensitySpec parseTargetDensity(const Json& spray, const fs::path& baseDir)
{
    TargetDensitySpec t;
    const std::string path = t.jsonPath;
    const Json* v = find(spray, "target_density");
    if (!v) return t;
    if (v->is_number()) {
        t.value = getNumber("spray", spray, "target_density", 1.0, kPositive);
    } else if (v->is_array()) {
        t.type = TargetDensitySpec::Type::Keyframes;
        if (v->empty()) failValue(path, "expected [[t, factor], ...] with at least one key", *v);
        for (std::size_t i = 0; i < v->size(); ++i) {
            const Json& k = (*v)[i];
            const std::string kp = element(path, i);
            if (!k.is_array() || k.size() != 2 || !k[0].is_number() || !k[1].is_number())
                failValue(kp, "expected [t, factor]", k);
            const double time = k[0].get<double>(), f = k[1].get<double>();
            if (!(f > 0)) failValue(kp, "factor must be > 0", k);
            if (!t.keys.empty() && !(time > t.keys.back()[0]))
                failValue(kp, "times must increase", k);
            t.keys.push_back({time, f});
        }
    } else if (v->is_object()) {
        t.type = TargetDensitySpec::Type::Grid;
        checkUnknownKeys(*v, path, {"file", "grid"});
        if (!find(*v, "file")) fail(path, "missing key \"file\" (a .vdb with a float grid)");
        t.file = resolvePath(baseDir, getString(path, *v, "file", ""));
        t.grid = getString(path, *v, "grid", "density");
    } else {
        failValue(path, "expected a number, [[t, factor], ...] or {\"file\": ..., \"grid\": ...}",
                  *v);
    }
    return t;
}

/// true | false | {"start": t0, "end": t1} (on inside the window).
TimeWindow parseWindow(const std::string& path, const Json& j, const std::string& key, bool def)
{
    TimeWindow w;
    w.on = def;
    const Json* v = find(j, key);
    if (!v) return w;
    const std::string p = child(path, key);
    if (v->is_boolean()) {
        w.on = v->get<bool>();
        return w;
    }
    if (!v->is_object()) failValue(p, "expected true, false or {\"start\": s, \"end\": s}", *v);
    checkUnknownKeys(*v, p, {"start", "end"});
    w.on = true;
    w.start = getNumber(p, *v, "start", 0.0, kNonNegative);
    w.end = getNumber(p, *v, "end", w.end, kNonNegative);
    if (!(w.end > w.start))
        failValue(child(p, "end"), "must be > start (" + formatNumber(w.start) + ")", *find(*v, "end"));
    return w;
}

SurfaceEmissionSpec parseSurfaceEmission(const Json& spray)
{
    SurfaceEmissionSpec e;
    const std::string path = "spray.surface_emission";
    const Json* v = find(spray, "surface_emission");
    if (!v) return e;
    e.given = true;
    if (v->is_boolean()) {
        e.enabled = v->get<bool>();
        return e;
    }
    if (!v->is_object()) failValue(path, "expected true, false or {\"speed\", \"thickness\", \"rate\"}", *v);
    checkUnknownKeys(*v, path, {"speed", "thickness", "rate"});
    e.enabled = true;
    e.speed = getNumber(path, *v, "speed", e.speed, kNonNegative);
    e.thickness = getInt(path, *v, "thickness", e.thickness, kAtLeastOne);
    e.rate = getNumber(path, *v, "rate", e.rate, kPositive);
    return e;
}

Json windowToJson(const TimeWindow& w)
{
    if (!w.on || (w.start == 0 && std::isinf(w.end))) return w.on;
    Json j = {{"start", w.start}};
    if (!std::isinf(w.end)) j["end"] = w.end;
    return j;
}

} // namespace

SpraySpec parseSpray(const Json& root, const fs::path& baseDir)
{
    const std::string path = "spray";
    const Json& j = getObject("", root, path,
                              {"coupling", "target_particles_per_cell", "dtau",
                               "ballistic_fraction", "target_density", "density_targeting",
                               "expansion_only", "variable_density", "flip_ratio",
                               "divergence_expansion", "pic_variance_speed",
                               "kernel_radius", "cfl", "initial", "sources", "surface_emission",
                               "reincorporation", "conversion", "foam_lifetime"});
    SpraySpec s;
    s.coupling = getEnum(path, j, "coupling", s.coupling, kCouplingNames);
    s.targetParticlesPerCell =
        getNumber(path, j, "target_particles_per_cell", s.targetParticlesPerCell, kPositive);
    s.dtau = getNumber(path, j, "dtau", s.dtau, kPositive);
    s.ballisticFraction =
        getNumber(path, j, "ballistic_fraction", s.ballisticFraction, Limit{0, false, 1, true});
    s.targetDensity = parseTargetDensity(j, baseDir);
    s.densityTargeting = getBool(path, j, "density_targeting", !s.targetDensity.isDefault());
    s.expansionOnly = getBool(path, j, "expansion_only", s.expansionOnly);
    s.variableDensity = getBool(path, j, "variable_density", s.variableDensity);
    s.flipRatio = getNumber(path, j, "flip_ratio", s.flipRatio, kUnitInterval);
    s.picVarianceSpeed = getNumber(path, j, "pic_variance_speed", s.picVarianceSpeed, kNonNegative);
    s.divergenceExpansion =
        getNumber(path, j, "divergence_expansion", s.divergenceExpansion, kNonNegative);
    s.kernelRadius = getNumber(path, j, "kernel_radius", s.kernelRadius, Limit{0.5, false, 4, false});
    s.cfl = getNumber(path, j, "cfl", s.cfl, kPositive);
    s.initial = parseSphShapes(child(path, "initial"), find(j, "initial"), baseDir, false);
    s.sources = parseSphShapes(child(path, "sources"), find(j, "sources"), baseDir, true);
    s.surfaceEmission = parseSurfaceEmission(j);
    s.reincorporation = parseWindow(path, j, "reincorporation", true);
    s.conversion = parseWindow(path, j, "conversion", s.twoWay());
    s.foamLifetime = getNumber(path, j, "foam_lifetime", s.foamLifetime, kNonNegative);
    if (s.conversion.on && !s.twoWay())
        fail(child(path, "conversion"), "needs \"coupling\": \"two_way\" (dense spray becomes "
                                        "liquid only when it shares the liquid's solve)");
    if (!s.enabled() && (!s.initial.empty() || !s.sources.empty()))
        fail(path, "\"initial\" and \"sources\" need an SPH coupling (\"sph_only\", \"one_way\" "
                   "or \"two_way\"), got \"off\"");
    return s;
}

namespace {
Json sphShapeToJson(const SphShapeSpec& s, bool source)
{
    Json j;
    if (s.type == SphShapeSpec::Type::Points) {
        j["type"] = "points";
        j["positions"] = s.positions;
        j["velocity"] = s.velocity;
        return j;
    }
    j = shapeToJson(s.shape);
    if (source) {
        j["rate"] = s.rate;
        j["start"] = s.start;
        j["end"] = s.end;
    } else {
        j["particles_per_cell"] = s.particlesPerCell;
    }
    return j;
}
} // namespace

Json sprayToJson(const SpraySpec& s)
{
    Json target;
    switch (s.targetDensity.type) {
    case TargetDensitySpec::Type::Constant: target = s.targetDensity.value; break;
    case TargetDensitySpec::Type::Keyframes: target = s.targetDensity.keys; break;
    case TargetDensitySpec::Type::Grid:
        target = {{"file", s.targetDensity.file}, {"grid", s.targetDensity.grid}};
        break;
    }
    Json initial = Json::array(), sources = Json::array();
    for (const auto& x : s.initial) initial.push_back(sphShapeToJson(x, false));
    for (const auto& x : s.sources) sources.push_back(sphShapeToJson(x, true));
    return {{"coupling", nameOf(s.coupling, kCouplingNames)},
            {"target_particles_per_cell", s.targetParticlesPerCell},
            {"dtau", s.dtau},
            {"ballistic_fraction", s.ballisticFraction},
            {"target_density", target},
            {"density_targeting", s.densityTargeting},
            {"expansion_only", s.expansionOnly},
            {"variable_density", s.variableDensity},
            {"flip_ratio", s.flipRatio},
            {"divergence_expansion", s.divergenceExpansion},
            {"pic_variance_speed", s.picVarianceSpeed},
            {"kernel_radius", s.kernelRadius},
            {"cfl", s.cfl},
            {"initial", initial},
            {"sources", sources},
            {"surface_emission",
             s.surfaceEmission.enabled
                 ? Json{{"speed", s.surfaceEmission.speed},
                        {"thickness", s.surfaceEmission.thickness},
                        {"rate", s.surfaceEmission.rate}}
                 : Json(false)},
            {"reincorporation", windowToJson(s.reincorporation)},
            {"conversion", windowToJson(s.conversion)},
            {"foam_lifetime", s.foamLifetime}};
}

} // namespace spindrift::scenejson
