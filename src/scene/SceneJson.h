// SPDX-License-Identifier: Apache-2.0
/// @file SceneJson.h
/// @brief The scene parser's toolkit: JSON-path-aware typed getters, error helpers and the
/// name <-> enum tables, shared by the parsers of each scene section (private to the library).
///
/// Every value is read through one small set of helpers (getNumber, getInt, getVec3, getString,
/// getEnum, getObject, checkUnknownKeys) that know the value's JSON path, so every error reads
/// "<json.path>: <what was expected>, got <value>" on a single line.
#pragma once

#include <spindrift/Scene.h>

#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace spindrift::scenejson {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json; // keeps file order, so the first unknown key is reported

// Formatting of values in messages
/// Shortest %g-style text that reads back as @a v, using at most @a digits significant digits
/// (0 = as many as needed). Locale independent.
std::string formatNumber(double v, int digits = 0);
std::string formatVec(const Vec3& v);
std::string quoteString(const std::string& s);
std::string formatValue(const Json& j);

// JSON paths and errors
std::string child(const std::string& path, const std::string& key);
std::string element(const std::string& path, std::size_t i);
[[noreturn]] void fail(const std::string& path, const std::string& what);
[[noreturn]] void failValue(const std::string& path, const std::string& expected, const Json& got);

/// Parse @a text; a non-finite number or a duplicate key is an error naming its JSON path.
Json parseJson(const std::string& text, const std::string& source);

// Typed, validated access to object members. @a path is the JSON path of @a obj.
const Json* find(const Json& obj, const std::string& key);
void checkUnknownKeys(const Json& obj, const std::string& path,
                      const std::vector<std::string>& allowedKeys);
/// @a obj[key] checked to be an object with only @a allowedKeys; an empty object if absent.
const Json& getObject(const std::string& path, const Json& obj, const std::string& key,
                      const std::vector<std::string>& allowedKeys);

/// An accepted interval for a number; each end is open, closed or absent (infinite).
struct Limit {
    double lo = -std::numeric_limits<double>::infinity();
    bool loOpen = false;
    double hi = std::numeric_limits<double>::infinity();
    bool hiOpen = false;
};
inline const Limit kPositive{0, true};
inline const Limit kNonNegative{0, false};
inline const Limit kAtLeastOne{1, false};
inline const Limit kOpenUnitInterval{0, true, 1, true};
inline const Limit kUnitInterval{0, false, 1, false};

void checkLimit(const std::string& path, const Json& v, double x, const Limit& limit);
double getNumber(const std::string& path, const Json& obj, const std::string& key, double def,
                 const Limit& check = Limit{});
/// Like getNumber, but the value must be integral (48 and 48.0 are, 2.5 is not).
int getInt(const std::string& path, const Json& obj, const std::string& key, int def,
           const Limit& check = Limit{});
Vec3 getVec3(const std::string& path, const Json& obj, const std::string& key, const Vec3& def);
std::string getString(const std::string& path, const Json& obj, const std::string& key,
                      const std::string& def);
bool getBool(const std::string& path, const Json& obj, const std::string& key, bool def);

/// @a p against @a base, absolute and lexically normal, without a trailing separator.
std::string resolvePath(const fs::path& base, const std::string& p);
std::string absolutePath(const std::string& p);
void checkBox(const std::string& path, const Vec3& min, const Vec3& max);

/// One row of a name <-> enum value table.
template<typename E>
struct Named {
    const char* name;
    E value;
};

inline constexpr Named<BoundaryType> kBoundaryNames[] = {
    {"wall", BoundaryType::Wall}, {"open", BoundaryType::Open}};
inline constexpr Named<ShapeSpec::Type> kShapeTypeNames[] = {{"box", ShapeSpec::Type::Box},
                                                      {"sphere", ShapeSpec::Type::Sphere},
                                                      {"vdb", ShapeSpec::Type::Vdb},
                                                      {"mesh", ShapeSpec::Type::Mesh},
                                                      {"ocean", ShapeSpec::Type::Ocean}};
/// Colliders, sources and sinks: every shape but the ocean (an initial liquid only).
inline constexpr Named<ShapeSpec::Type> kSolidShapeTypeNames[] = {{"box", ShapeSpec::Type::Box},
                                                           {"sphere", ShapeSpec::Type::Sphere},
                                                           {"vdb", ShapeSpec::Type::Vdb},
                                                           {"mesh", ShapeSpec::Type::Mesh}};
inline constexpr Named<WaveSpec::Type> kWaveTypeNames[] = {{"solitary", WaveSpec::Type::Solitary},
                                                    {"linear", WaveSpec::Type::Linear},
                                                    {"stokes", WaveSpec::Type::Stokes},
                                                    {"spectrum", WaveSpec::Type::Spectrum}};
inline constexpr Named<SpectrumSpec::Model> kSpectrumModelNames[] = {
    {"jonswap", SpectrumSpec::Model::Jonswap},
    {"pierson_moskowitz", SpectrumSpec::Model::PiersonMoskowitz},
    {"phillips", SpectrumSpec::Model::Phillips}};
inline constexpr Named<ShapeSpec::OpenMesh> kOpenMeshNames[] = {
    {"shell", ShapeSpec::OpenMesh::Shell}, {"refuse", ShapeSpec::OpenMesh::Refuse}};
inline constexpr Named<OutputSpec::Mesh> kMeshNames[] = {
    {"none", OutputSpec::Mesh::None}, {"ply", OutputSpec::Mesh::Ply}, {"obj", OutputSpec::Mesh::Obj}};
inline constexpr Named<SolverSpec::Advection> kAdvectionNames[] = {
    {"maccormack", SolverSpec::Advection::MacCormack},
    {"semi_lagrangian", SolverSpec::Advection::SemiLagrangian}};
inline constexpr Named<SolverSpec::Preconditioner> kPreconditionerNames[] = {
    {"ic", SolverSpec::Preconditioner::IncompleteCholesky},
    {"mg", SolverSpec::Preconditioner::Multigrid},
    {"jacobi", SolverSpec::Preconditioner::Jacobi}};
inline constexpr Named<SpraySpec::Coupling> kCouplingNames[] = {
    {"off", SpraySpec::Coupling::Off},
    {"sph_only", SpraySpec::Coupling::SphOnly},
    {"one_way", SpraySpec::Coupling::OneWay},
    {"two_way", SpraySpec::Coupling::TwoWay}};
inline constexpr Named<SphShapeSpec::Type> kSphShapeNames[] = {
    {"box", SphShapeSpec::Type::Box},
    {"sphere", SphShapeSpec::Type::Sphere},
    {"vdb", SphShapeSpec::Type::Vdb},
    {"points", SphShapeSpec::Type::Points}};
inline constexpr Named<OutputSpec::Compression> kCompressionNames[] = {
    {"blosc", OutputSpec::Compression::Blosc},
    {"zip", OutputSpec::Compression::Zip},
    {"none", OutputSpec::Compression::None}};

inline constexpr const char* kSideNames[6] = {"x-", "x+", "y-", "y+", "z-", "z+"};

/// `"a", "b", "c"`
template<typename Names>
std::string oneOf(const Names& names)
{
    std::string out = "expected one of ";
    for (const auto& n : names) {
        if (&n != &*std::begin(names)) out += ", ";
        out += quoteString(n);
    }
    return out;
}

template<typename E, std::size_t N>
std::vector<std::string> namesOf(const Named<E> (&table)[N])
{
    std::vector<std::string> names;
    for (const auto& row : table) names.push_back(row.name);
    return names;
}

template<typename E, std::size_t N>
const char* nameOf(E value, const Named<E> (&table)[N])
{
    for (const auto& row : table) {
        if (row.value == value) return row.name;
    }
    return "?";
}

template<typename E, std::size_t N>
E toEnum(const std::string& path, const Json& v, const Named<E> (&table)[N])
{
    if (v.is_string()) {
        for (const auto& row : table) {
            if (v.get_ref<const std::string&>() == row.name) return row.value;
        }
    }
    failValue(path, oneOf(namesOf(table)), v);
}

/// The enum value of @a j's required "type" key (@a j must be an object), for lists of shapes.
template<typename E, std::size_t N>
E getShapeType(const std::string& path, const Json& j, const Named<E> (&table)[N])
{
    if (!j.is_object()) failValue(path, "expected an object", j);
    const Json* type = find(j, "type");
    if (!type) fail(path, "missing key \"type\" (" + oneOf(namesOf(table)) + ")");
    return toEnum(child(path, "type"), *type, table);
}

template<typename E, std::size_t N>
E getEnum(const std::string& path, const Json& obj, const std::string& key, E def,
          const Named<E> (&table)[N])
{
    const Json* v = find(obj, key);
    return v ? toEnum(child(path, key), *v, table) : def;
}


/// Keyframes [[t, ...], ...] of N numbers each, times increasing; empty if @a list is null.
template<std::size_t N>
std::vector<std::array<double, N>> parseKeys(const std::string& path, const Json* list,
                                             const char* layout)
{
    std::vector<std::array<double, N>> keys;
    if (!list) return keys;
    const std::string expected = std::string("expected an array of ") + layout + " keys";
    if (!list->is_array() || list->empty()) failValue(path, expected, list ? *list : Json());
    for (std::size_t i = 0; i < list->size(); ++i) {
        const Json& k = (*list)[i];
        const std::string p = element(path, i);
        if (!k.is_array() || k.size() != N) failValue(p, std::string("expected ") + layout, k);
        std::array<double, N> key{};
        for (std::size_t c = 0; c < N; ++c) {
            if (!k[c].is_number()) failValue(p, std::string("expected ") + layout, k);
            key[c] = k[c].get<double>();
        }
        if (!keys.empty() && !(key[0] > keys.back()[0]))
            failValue(p, "times must increase (previous key at t = " +
                             formatNumber(keys.back()[0]) + ")", k);
        keys.push_back(key);
    }
    return keys;
}

// Scene sections: each reads its part of the file and writes it back with every default filled in.
DomainSpec parseDomain(const Json& root);
TimeSpec parseTime(const Json& root);
PhysicsSpec parsePhysics(const Json& root);
SolverSpec parseSolver(const Json& root);
PlsSpec parsePls(const Json& root);
LiquidSpec parseLiquid(const Json& root, const fs::path& baseDir);
/// True if liquid.initial holds an ocean.
bool hasOcean(const LiquidSpec& liquid);
/// Oceans take the domain's floor and extent and gravity's magnitude; checks they fit.
void resolveOceans(LiquidSpec& liquid, DomainSpec& domain, const PhysicsSpec& physics);
std::vector<ShapeSpec> parseShapes(const std::string& path, const Json* list,
                                   const fs::path& baseDir);
/// One liquid or collider shape; @a extraKeys are allowed beside the shape's own (the caller
/// reads them).
ShapeSpec parseShape(const std::string& path, const Json& j, const fs::path& baseDir,
                     const std::vector<std::string>& extraKeys = {});
Json shapeToJson(const ShapeSpec& s);
/// Scene section `colliders`: shapes with optional "motion" and, for VDB sequences,
/// "start_frame".
std::vector<ShapeSpec> parseColliders(const Json* list, const fs::path& baseDir);
Json collidersToJson(const std::vector<ShapeSpec>& colliders);
SpraySpec parseSpray(const Json& root, const fs::path& baseDir);
/// Scene section `mist`: off (MistSpec{}) when the object is absent, on by default when present.
MistSpec parseMist(const Json& root);
/// @a mist: with mist on, the default channels (no "channels" key) gain "mist".
OutputSpec parseOutput(const Json& root, const std::string& sceneName, const fs::path& baseDir,
                       bool mist = false);

Json domainToJson(const DomainSpec& d);
Json timeToJson(const TimeSpec& t);
Json physicsToJson(const PhysicsSpec& p);
Json solverToJson(const SolverSpec& s);
Json plsToJson(const PlsSpec& s);
Json liquidToJson(const LiquidSpec& l);
Json shapesToJson(const std::vector<ShapeSpec>& shapes);
Json sprayToJson(const SpraySpec& s);
Json mistToJson(const MistSpec& m);
Json outputToJson(const OutputSpec& o);

} // namespace spindrift::scenejson
