// SPDX-License-Identifier: Apache-2.0
/// @file SceneJson.cpp
/// @brief The scene parser's toolkit (see SceneJson.h).
#include "scene/SceneJson.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <utility>

namespace spindrift::scenejson {

namespace {
constexpr const char* kTopLevelPath = "(scene)";
constexpr std::size_t kMaxValueChars = 80; ///< longer "got" values are cut with "..."
} // namespace

// ---------------------------------------------------------------------------------------------
// Formatting of values in messages

/// Shortest %g-style text that reads back as @a v, using at most @a digits significant digits
/// (0 = as many as needed). Locale independent.
std::string formatNumber(double v, int digits)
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
            path = l.node->is_array() ? element(path, l.node->size() - 1) : child(path, step(l.key));
        }
        return path;
    }
    /// JSON path of the value about to be stored.
    std::string pendingPath() const
    {
        if (mStack.empty()) return "";
        const Level& l = mStack.back();
        const std::string path = pathOf(mStack.size() - 1);
        return l.node->is_array() ? element(path, l.node->size()) : child(path, step(l.key));
    }
    /// A key of the file as a path step: as it is, or JSON-quoted when it holds a control
    /// character ("a\nb" as a key would break the one-line message).
    static std::string step(const std::string& key)
    {
        const bool plain = std::none_of(key.begin(), key.end(), [](char c) {
            const auto u = static_cast<unsigned char>(c);
            return u < 0x20 || u == 0x7f;
        });
        return plain ? key : quoteString(key);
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

} // namespace spindrift::scenejson
