// SPDX-License-Identifier: Apache-2.0
/// @file Scene.cpp
/// @brief Scene-file parsing, validation and serialisation (see Scene.h).
///
/// Every value is read through one small set of helpers (getNumber, getInt, getVec3, getString,
/// getEnum, getObject, checkUnknownKeys) that know the value's JSON path, so every error reads
/// "<json.path>: <what was expected>, got <value>" on a single line.

#include <spindrift/Scene.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <system_error>
#include <utility>

namespace spindrift {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json; // keeps file order, so the first unknown key is reported

constexpr const char* kTopLevelPath = "(scene)";
constexpr std::size_t kMaxValueChars = 80; ///< longer "got" values are cut with "..."
constexpr int kMinCellsPerAxis = 4;

// ---------------------------------------------------------------------------------------------
// Formatting of values in messages

/// Shortest %g-style text that reads back as @a v, using at most @a digits significant digits
/// (0 = as many as needed). Locale independent.
std::string formatNumber(double v, int digits = 0)
{
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v < 0 ? "-inf" : "inf";
    char buf[64];
    char* const end = buf + sizeof buf;
    const auto res = digits > 0 ? std::to_chars(buf, end, v, std::chars_format::general, digits)
                                : std::to_chars(buf, end, v);
    return std::string(buf, res.ptr);
}

std::string formatVec(const Vec3& v)
{
    return "[" + formatNumber(v[0]) + "," + formatNumber(v[1]) + "," + formatNumber(v[2]) + "]";
}

std::string quoteString(const std::string& s)
{
    return Json(s).dump(-1, ' ', false, Json::error_handler_t::replace);
}

/// Compact JSON text of @a j with numbers as in formatNumber; stops once past kMaxValueChars.
void appendValue(std::string& out, const Json& j)
{
    if (out.size() > kMaxValueChars) return;
    switch (j.type()) {
    case Json::value_t::number_float: out += formatNumber(j.get<double>()); break;
    case Json::value_t::string: out += quoteString(j.get_ref<const std::string&>()); break;
    case Json::value_t::array: {
        out += '[';
        for (std::size_t i = 0; i < j.size() && out.size() <= kMaxValueChars; ++i) {
            if (i > 0) out += ',';
            appendValue(out, j[i]);
        }
        out += ']';
        break;
    }
    case Json::value_t::object: {
        out += '{';
        bool first = true;
        for (const auto& item : j.items()) {
            if (out.size() > kMaxValueChars) break;
            if (!first) out += ',';
            first = false;
            out += quoteString(item.key()) + ":";
            appendValue(out, item.value());
        }
        out += '}';
        break;
    }
    default: out += j.dump(); break; // null, boolean, integers
    }
}

std::string formatValue(const Json& j)
{
    std::string out;
    appendValue(out, j);
    if (out.size() > kMaxValueChars) out = out.substr(0, kMaxValueChars - 3) + "...";
    return out;
}

// ---------------------------------------------------------------------------------------------
// JSON paths and errors

std::string child(const std::string& path, const std::string& key)
{
    return path.empty() ? key : path + "." + key;
}

std::string element(const std::string& path, std::size_t i)
{
    return path + "[" + std::to_string(i) + "]";
}

[[noreturn]] void fail(const std::string& path, const std::string& what)
{
    throw SceneError((path.empty() ? kTopLevelPath : path) + ": " + what);
}

[[noreturn]] void failValue(const std::string& path, const std::string& expected, const Json& got)
{
    fail(path, expected + ", got " + formatValue(got));
}

// ---------------------------------------------------------------------------------------------
// Parsing JSON text

/// Builds the tree like nlohmann's own parser but tracks the JSON path of the value being read,
/// so that a non-finite number (1e999, which nlohmann refuses with "number overflow") and a
/// duplicate key (which nlohmann silently overwrites) are reported against their path.
class TreeBuilder final : public nlohmann::json_sax<Json>
{
public:
    explicit TreeBuilder(std::string source) : mSource(std::move(source)) {}

    Json takeRoot() { return std::move(mRoot); }

    bool null() override { return add(nullptr); }
    bool boolean(bool v) override { return add(v); }
    bool number_integer(number_integer_t v) override { return add(v); }
    bool number_unsigned(number_unsigned_t v) override { return add(v); }
    bool number_float(number_float_t v, const string_t&) override { return add(v); }
    bool string(string_t& v) override { return add(std::move(v)); }
    bool binary(binary_t& v) override { return add(Json::binary(std::move(v))); }
    bool start_object(std::size_t) override { return open(Json::object()); }
    bool start_array(std::size_t) override { return open(Json::array()); }
    bool end_object() override { return close(); }
    bool end_array() override { return close(); }

    bool key(string_t& k) override
    {
        Level& level = mStack.back();
        if (level.node->contains(k)) {
            fail(pathOf(mStack.size() - 1), "duplicate key " + quoteString(k));
        }
        level.key = k;
        return true;
    }

    bool parse_error(std::size_t, const std::string& token, const Json::exception& ex) override
    {
        if (ex.id == 406) fail(pendingPath(), "must be a finite number, got " + token);
        std::string msg = ex.what(); // "[json.exception.parse_error.101] parse error at ..."
        if (msg.compare(0, 1, "[") == 0 && msg.find("] ") != std::string::npos) {
            msg.erase(0, msg.find("] ") + 2);
        }
        std::replace(msg.begin(), msg.end(), '\n', ' ');
        std::replace(msg.begin(), msg.end(), '\r', ' ');
        throw SceneError(mSource + ": invalid JSON: " + msg);
    }

private:
    struct Level {
        Json* node;      ///< open object or array
        std::string key; ///< objects: key of the value being read
    };

    /// Store @a v at the current position and return where it lives.
    Json* place(Json&& v)
    {
        if (mStack.empty()) {
            mRoot = std::move(v);
            return &mRoot;
        }
        Level& level = mStack.back();
        if (level.node->is_array()) {
            level.node->push_back(std::move(v));
            return &level.node->back();
        }
        Json& slot = (*level.node)[level.key];
        slot = std::move(v);
        return &slot;
    }
    bool add(Json&& v)
    {
        place(std::move(v));
        return true;
    }
    bool open(Json&& v)
    {
        mStack.push_back({place(std::move(v)), {}});
        return true;
    }
    bool close()
    {
        mStack.pop_back();
        return true;
    }

    /// JSON path of the open container mStack[depth].
    std::string pathOf(std::size_t depth) const
    {
        std::string path;
        for (std::size_t i = 0; i < depth; ++i) {
            const Level& l = mStack[i];
            path = l.node->is_array() ? element(path, l.node->size() - 1) : child(path, l.key);
        }
        return path;
    }
    /// JSON path of the value about to be stored.
    std::string pendingPath() const
    {
        if (mStack.empty()) return "";
        const Level& l = mStack.back();
        const std::string path = pathOf(mStack.size() - 1);
        return l.node->is_array() ? element(path, l.node->size()) : child(path, l.key);
    }

    std::string mSource;
    Json mRoot;
    std::vector<Level> mStack;
};

Json parseJson(const std::string& text, const std::string& source)
{
    TreeBuilder builder(source);
    if (!Json::sax_parse(text, &builder)) throw SceneError(source + ": invalid JSON");
    return builder.takeRoot();
}

// ---------------------------------------------------------------------------------------------
// Typed, validated access to object members. @a path is the JSON path of @a obj.

const Json* find(const Json& obj, const std::string& key)
{
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
}

void checkUnknownKeys(const Json& obj, const std::string& path,
                      const std::vector<std::string>& allowedKeys)
{
    for (const auto& item : obj.items()) {
        if (std::find(allowedKeys.begin(), allowedKeys.end(), item.key()) == allowedKeys.end()) {
            fail(path, "unknown key " + quoteString(item.key()));
        }
    }
}

/// @a obj[key] checked to be an object with only @a allowedKeys; an empty object if absent.
const Json& getObject(const std::string& path, const Json& obj, const std::string& key,
                      const std::vector<std::string>& allowedKeys)
{
    static const Json kEmpty = Json::object();
    const Json* v = find(obj, key);
    if (!v) return kEmpty;
    if (!v->is_object()) failValue(child(path, key), "expected an object", *v);
    checkUnknownKeys(*v, child(path, key), allowedKeys);
    return *v;
}

/// An accepted interval for a number; each end is open, closed or absent (infinite).
struct Limit {
    double lo = -std::numeric_limits<double>::infinity();
    bool loOpen = false;
    double hi = std::numeric_limits<double>::infinity();
    bool hiOpen = false;
};
const Limit kPositive{0, true};
const Limit kNonNegative{0, false};
const Limit kAtLeastOne{1, false};
const Limit kOpenUnitInterval{0, true, 1, true};

void checkLimit(const std::string& path, const Json& v, double x, const Limit& limit)
{
    const bool loOk = limit.loOpen ? x > limit.lo : x >= limit.lo;
    const bool hiOk = limit.hiOpen ? x < limit.hi : x <= limit.hi;
    if (loOk && hiOk) return;
    const bool hasLo = std::isfinite(limit.lo), hasHi = std::isfinite(limit.hi);
    std::string rule = "must be ";
    if (hasLo && hasHi) {
        rule += std::string(limit.loOpen ? "in (" : "in [") + formatNumber(limit.lo) + ", " +
                formatNumber(limit.hi) + (limit.hiOpen ? ")" : "]");
    } else if (hasLo) {
        rule += (limit.loOpen ? "> " : ">= ") + formatNumber(limit.lo);
    } else {
        rule += (limit.hiOpen ? "< " : "<= ") + formatNumber(limit.hi);
    }
    failValue(path, rule, v);
}

// Non-finite numbers never reach these helpers: TreeBuilder rejects them while parsing.

double getNumber(const std::string& path, const Json& obj, const std::string& key, double def,
                 const Limit& check)
{
    const Json* v = find(obj, key);
    if (!v) return def;
    if (!v->is_number()) failValue(child(path, key), "expected a number", *v);
    const double x = v->get<double>();
    checkLimit(child(path, key), *v, x, check);
    return x;
}

/// Like getNumber, but the value must be integral (48 and 48.0 are, 2.5 is not).
int getInt(const std::string& path, const Json& obj, const std::string& key, int def,
           const Limit& check)
{
    const Json* v = find(obj, key);
    if (!v) return def;
    const std::string p = child(path, key);
    if (!v->is_number() || std::trunc(v->get<double>()) != v->get<double>()) {
        failValue(p, "expected an integer", *v);
    }
    const double x = v->get<double>();
    checkLimit(p, *v, x, check);
    if (x < INT_MIN || x > INT_MAX) failValue(p, "must fit in a 32-bit integer", *v);
    return static_cast<int>(x);
}

Vec3 getVec3(const std::string& path, const Json& obj, const std::string& key, const Vec3& def)
{
    const Json* v = find(obj, key);
    if (!v) return def;
    const auto isNumber = [](const Json& e) { return e.is_number(); };
    if (!v->is_array() || v->size() != 3 || !std::all_of(v->begin(), v->end(), isNumber)) {
        failValue(child(path, key), "expected an array of 3 numbers", *v);
    }
    return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
}

std::string getString(const std::string& path, const Json& obj, const std::string& key,
                      const std::string& def)
{
    const Json* v = find(obj, key);
    if (!v) return def;
    if (!v->is_string() || v->get_ref<const std::string&>().empty()) {
        failValue(child(path, key), "expected a non-empty string", *v);
    }
    return v->get<std::string>();
}

bool getBool(const std::string& path, const Json& obj, const std::string& key, bool def)
{
    const Json* v = find(obj, key);
    if (!v) return def;
    if (!v->is_boolean()) failValue(child(path, key), "expected true or false", *v);
    return v->get<bool>();
}

/// One row of a name <-> enum value table.
template<typename E>
struct Named {
    const char* name;
    E value;
};

constexpr Named<BoundaryType> kBoundaryNames[] = {
    {"wall", BoundaryType::Wall}, {"open", BoundaryType::Open}};
constexpr Named<ShapeSpec::Type> kShapeTypeNames[] = {{"box", ShapeSpec::Type::Box},
                                                      {"sphere", ShapeSpec::Type::Sphere},
                                                      {"vdb", ShapeSpec::Type::Vdb}};
constexpr Named<SolverSpec::Advection> kAdvectionNames[] = {
    {"maccormack", SolverSpec::Advection::MacCormack},
    {"semi_lagrangian", SolverSpec::Advection::SemiLagrangian}};
constexpr Named<SolverSpec::Preconditioner> kPreconditionerNames[] = {
    {"ic", SolverSpec::Preconditioner::IncompleteCholesky},
    {"jacobi", SolverSpec::Preconditioner::Jacobi}};
constexpr Named<SpraySpec::Coupling> kCouplingNames[] = {{"off", SpraySpec::Coupling::Off},
                                                         {"one_way", SpraySpec::Coupling::OneWay},
                                                         {"two_way", SpraySpec::Coupling::TwoWay}};
constexpr Named<OutputSpec::Compression> kCompressionNames[] = {
    {"blosc", OutputSpec::Compression::Blosc},
    {"zip", OutputSpec::Compression::Zip},
    {"none", OutputSpec::Compression::None}};

constexpr const char* kSideNames[6] = {"x-", "x+", "y-", "y+", "z-", "z+"};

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

template<typename E, std::size_t N>
E getEnum(const std::string& path, const Json& obj, const std::string& key, E def,
          const Named<E> (&table)[N])
{
    const Json* v = find(obj, key);
    return v ? toEnum(child(path, key), *v, table) : def;
}

// ---------------------------------------------------------------------------------------------
// Scene sections

/// @a p against @a base, absolute and lexically normal, without a trailing separator.
std::string resolvePath(const fs::path& base, const std::string& p)
{
    fs::path r = (base / p).lexically_normal(); // an absolute p replaces base
    if (!r.has_filename() && r != r.root_path()) r = r.parent_path();
    return r.string();
}

std::string absolutePath(const std::string& p)
{
    return resolvePath(fs::path(p).is_absolute() ? fs::path("/") : fs::current_path(), p);
}

void checkBox(const std::string& path, const Vec3& min, const Vec3& max)
{
    for (int a = 0; a < 3; ++a) {
        if (!(min[a] < max[a])) {
            fail(path, "box is empty or inverted (min " + formatVec(min) + " must be < max " +
                           formatVec(max) + " on every axis)");
        }
    }
}

std::string parseName(const Json& root, const std::string& def)
{
    const std::string name = getString("", root, "name", def);
    const auto isSafe = [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '_' || c == '.' || c == '-';
    };
    if (!std::all_of(name.begin(), name.end(), isSafe) || name == "." || name == "..") {
        failValue("name", "expected only letters, digits, \"_\", \".\" and \"-\" (it names files)",
                  Json(name));
    }
    return name;
}

DomainSpec parseDomain(const Json& root)
{
    const std::string path = "domain";
    const Json& j = getObject("", root, path, {"min", "max", "voxel_size", "boundary"});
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
    checkBox(path, d.min, d.max);
    for (int a = 0; a < 3; ++a) {
        const double extent = d.max[a] - d.min[a], cells = extent / d.voxelSize;
        if (cells < kMinCellsPerAxis * (1 - 1e-9)) { // tolerate 0.04 / 0.01 = 3.9999999999999996
            fail(path, "fewer than " + std::to_string(kMinCellsPerAxis) + " cells along " +
                           "xyz"[a] + " (extent " + formatNumber(extent, 6) + " / voxel_size " +
                           formatNumber(d.voxelSize) + " = " + formatNumber(cells, 6) + " cells)");
        }
    }
    return d;
}

TimeSpec parseTime(const Json& root)
{
    const std::string path = "time";
    const Json& j = getObject("", root, path, {"fps", "frames", "cfl", "max_substeps"});
    TimeSpec t;
    t.fps = getNumber(path, j, "fps", t.fps, kPositive);
    t.frames = getInt(path, j, "frames", t.frames, kAtLeastOne);
    t.cfl = getNumber(path, j, "cfl", t.cfl, kPositive);
    t.maxSubsteps = getInt(path, j, "max_substeps", t.maxSubsteps, kAtLeastOne);
    return t;
}

PhysicsSpec parsePhysics(const Json& root)
{
    const std::string path = "physics";
    const Json& j = getObject("", root, path, {"gravity", "density", "vorticity"});
    PhysicsSpec p;
    p.gravity = getVec3(path, j, "gravity", p.gravity);
    p.density = getNumber(path, j, "density", p.density, kPositive);
    p.vorticity = getNumber(path, j, "vorticity", p.vorticity, kNonNegative);
    return p;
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

VolumeControlSpec parseVolumeControl(const Json& liquid)
{
    const std::string path = "liquid.volume_control";
    const Json& j = getObject("liquid", liquid, "volume_control", {"enabled", "time_constant"});
    VolumeControlSpec v;
    v.enabled = getBool(path, j, "enabled", v.enabled);
    v.timeConstant = getNumber(path, j, "time_constant", v.timeConstant, kPositive);
    return v;
}

SolverSpec parseSolver(const Json& root)
{
    const std::string path = "solver";
    const Json& j = getObject("", root, path,
                              {"velocity_advection", "maccormack_band", "pressure_tolerance",
                               "pressure_max_iterations", "preconditioner", "extrapolation_cells"});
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
    return s;
}

/// Keys each shape type takes besides "type" and "velocity".
struct ShapeKeys {
    ShapeSpec::Type type;
    std::vector<std::string> required, optional;
};
const ShapeKeys kShapeKeys[] = {
    {ShapeSpec::Type::Box, {"min", "max"}, {}},
    {ShapeSpec::Type::Sphere, {"center", "radius"}, {}},
    {ShapeSpec::Type::Vdb, {"file"}, {"grid"}},
};

ShapeSpec parseShape(const std::string& path, const Json& j, const fs::path& baseDir)
{
    if (!j.is_object()) failValue(path, "expected an object", j);
    ShapeSpec s;
    s.jsonPath = path;
    const Json* type = find(j, "type");
    if (!type) fail(path, "missing key \"type\" (" + oneOf(namesOf(kShapeTypeNames)) + ")");
    s.type = toEnum(child(path, "type"), *type, kShapeTypeNames);

    const ShapeKeys& keys =
        *std::find_if(std::begin(kShapeKeys), std::end(kShapeKeys),
                      [&](const ShapeKeys& k) { return k.type == s.type; });
    std::vector<std::string> allowed{"type", "velocity"};
    allowed.insert(allowed.end(), keys.required.begin(), keys.required.end());
    allowed.insert(allowed.end(), keys.optional.begin(), keys.optional.end());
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
    }
    s.velocity = getVec3(path, j, "velocity", s.velocity);
    return s;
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

std::vector<std::string> parseChannels(const std::string& path, const Json* list,
                                       const std::vector<std::string>& def)
{
    if (!list) return def;
    if (!list->is_array()) failValue(path, "expected an array of channel names", *list);
    const std::vector<std::string>& known = knownChannels();
    std::vector<std::string> channels;
    for (std::size_t i = 0; i < list->size(); ++i) {
        const Json& c = (*list)[i];
        if (!c.is_string() ||
            std::find(known.begin(), known.end(), c.get_ref<const std::string&>()) == known.end()) {
            failValue(element(path, i), oneOf(known), c);
        }
        const std::string& name = c.get_ref<const std::string&>();
        if (std::find(channels.begin(), channels.end(), name) != channels.end()) {
            fail(element(path, i), "duplicate channel " + quoteString(name));
        }
        channels.push_back(name);
    }
    return channels;
}

OutputSpec parseOutput(const Json& root, const std::string& sceneName, const fs::path& baseDir)
{
    const std::string path = "output";
    const Json& j = getObject("", root, path, {"dir", "channels", "compression"});
    OutputSpec o;
    // A dir given in the scene is relative to the scene's folder; the default is relative to
    // the working directory, so `spindrift run scenes/x.json` writes ./out/x.
    o.dir = find(j, "dir") ? resolvePath(baseDir, getString(path, j, "dir", ""))
                           : resolvePath(fs::current_path(), "out/" + sceneName);
    o.channels = parseChannels(child(path, "channels"), find(j, "channels"), o.channels);
    o.compression = getEnum(path, j, "compression", o.compression, kCompressionNames);
    return o;
}

Scene parseTree(const Json& root, const std::string& baseDir)
{
    if (!root.is_object()) failValue("", "expected an object", root);
    checkUnknownKeys(root, "", {"name", "domain", "time", "physics", "solver",
                                "particle_level_set", "liquid", "colliders", "spray", "output"});
    Scene scene;
    scene.baseDir = absolutePath(baseDir);
    const fs::path base(scene.baseDir);
    scene.name = parseName(root, scene.name);
    scene.domain = parseDomain(root);
    scene.time = parseTime(root);
    scene.physics = parsePhysics(root);
    scene.solver = parseSolver(root);
    scene.pls = parsePls(root);
    const Json& liquid = getObject("", root, "liquid", {"initial", "volume_control"});
    scene.liquid.initial = parseShapes("liquid.initial", find(liquid, "initial"), base);
    scene.liquid.volumeControl = parseVolumeControl(liquid);
    scene.colliders = parseShapes("colliders", find(root, "colliders"), base);
    const Json& spray = getObject("", root, "spray", {"coupling"});
    scene.spray.coupling = getEnum("spray", spray, "coupling", scene.spray.coupling,
                                   kCouplingNames);
    scene.output = parseOutput(root, scene.name, base);
    return scene;
}

// ---------------------------------------------------------------------------------------------
// Serialisation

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
    }
    j["velocity"] = s.velocity;
    return j;
}

Json shapesToJson(const std::vector<ShapeSpec>& shapes)
{
    Json list = Json::array();
    for (const ShapeSpec& s : shapes) list.push_back(shapeToJson(s));
    return list;
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Public API

bool Scene::wantsChannel(const std::string& c) const
{
    return std::find(output.channels.begin(), output.channels.end(), c) != output.channels.end();
}

const std::vector<std::string>& knownChannels()
{
    static const std::vector<std::string> kChannels{"surface", "vel",   "pressure", "collider",
                                                    "vel_mac", "spray", "bubbles"};
    return kChannels;
}

const char* toString(BoundaryType t) { return nameOf(t, kBoundaryNames); }
const char* toString(ShapeSpec::Type t) { return nameOf(t, kShapeTypeNames); }
const char* toString(SpraySpec::Coupling c) { return nameOf(c, kCouplingNames); }

Scene parseScene(const std::string& jsonText, const std::string& baseDir)
{
    return parseTree(parseJson(jsonText, kTopLevelPath), baseDir);
}

Scene loadScene(const std::string& path)
{
    std::error_code ec;
    std::ifstream in(path, std::ios::binary);
    if (!in || fs::is_directory(path, ec)) throw InputError(path + ": cannot read scene file");
    const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    if (in.bad()) throw InputError(path + ": cannot read scene file");

    const fs::path file = absolutePath(path);
    Scene scene = parseTree(parseJson(text, path), file.parent_path().string());
    scene.sourceFile = file.string();
    return scene;
}

std::string sceneToJson(const Scene& scene)
{
    Json j;
    j["name"] = scene.name;

    const DomainSpec& d = scene.domain;
    Json boundary;
    for (int s = 0; s < 6; ++s) boundary[kSideNames[s]] = nameOf(d.boundary[s], kBoundaryNames);
    j["domain"] = {{"min", d.min}, {"max", d.max}, {"voxel_size", d.voxelSize},
                   {"boundary", boundary}};

    const TimeSpec& t = scene.time;
    j["time"] = {{"fps", t.fps}, {"frames", t.frames}, {"cfl", t.cfl},
                 {"max_substeps", t.maxSubsteps}};

    const PhysicsSpec& p = scene.physics;
    j["physics"] = {{"gravity", p.gravity}, {"density", p.density}, {"vorticity", p.vorticity}};

    const SolverSpec& s = scene.solver;
    j["solver"] = {{"velocity_advection", nameOf(s.velocityAdvection, kAdvectionNames)},
                   {"maccormack_band", s.maccormackBand},
                   {"pressure_tolerance", s.pressureTolerance},
                   {"pressure_max_iterations", s.pressureMaxIterations},
                   {"preconditioner", nameOf(s.preconditioner, kPreconditionerNames)},
                   {"extrapolation_cells", s.extrapolationCells}};

    j["particle_level_set"] = {{"enabled", scene.pls.enabled},
                               {"particles_per_cell", scene.pls.particlesPerCell},
                               {"reseed_frames", scene.pls.reseedFrames},
                               {"removed_particles", scene.pls.removedParticles}};
    j["liquid"] = {{"initial", shapesToJson(scene.liquid.initial)},
                   {"volume_control", {{"enabled", scene.liquid.volumeControl.enabled},
                                       {"time_constant", scene.liquid.volumeControl.timeConstant}}}};
    j["colliders"] = shapesToJson(scene.colliders);
    j["spray"] = {{"coupling", nameOf(scene.spray.coupling, kCouplingNames)}};

    const OutputSpec& o = scene.output;
    j["output"] = {{"dir", o.dir},
                   {"channels", o.channels},
                   {"compression", nameOf(o.compression, kCompressionNames)}};
    return j.dump(2);
}

} // namespace spindrift
