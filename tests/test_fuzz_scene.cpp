// SPDX-License-Identifier: Apache-2.0
/// @file test_fuzz_scene.cpp
/// @brief A seeded fuzzer of the scene parser: random mutations of every example scene must be
/// accepted (and then serialise to a scene that parses back) or refused with an InputError
/// whose message is one line, never crash or throw anything else; a sample goes through
/// `spindrift check`, which must exit 0 or 2.
///
/// Reproducible: the seed is fixed (SPINDRIFT_FUZZ_SEED overrides it, SPINDRIFT_FUZZ_CASES sets
/// how many mutated scenes the first test makes, 3000 by default) and every case draws from its
/// own generator seeded by (seed, scene, case), so a failure names the case that reproduces it.
/// parseScene reads no asset (the files scenes name are opened by `check` and `run`), so the
/// in-process cases cost microseconds each.

#include "TestUtil.h"

#include <spindrift/Scene.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cxxabi.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <typeinfo>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

// The sanitizer runtimes (SPINDRIFT_SANITIZE builds) call this back before they end the process
// on an error; weak, so it is null in a plain build.
extern "C" void __sanitizer_set_death_callback(void (*callback)(void)) __attribute__((weak));

using namespace spindrift;
namespace fs = std::filesystem;

namespace {

using Json = nlohmann::ordered_json;
using Pointer = Json::json_pointer;

constexpr std::uint64_t kDefaultSeed = 0x5eed5ce1e2024ULL;
constexpr std::size_t kDefaultCases = 3000;

std::uint64_t envNumber(const char* name, std::uint64_t def)
{
    const char* v = std::getenv(name);
    return v && *v ? std::strtoull(v, nullptr, 0) : def;
}

std::uint64_t fuzzSeed() { return envNumber("SPINDRIFT_FUZZ_SEED", kDefaultSeed); }

// ---------------------------------------------------------------------------------------------
// A small, portable generator (splitmix64): the same cases on every standard library.

class Rng
{
public:
    Rng(std::uint64_t seed, std::uint64_t stream, std::uint64_t index)
        : mState(seed ^ (stream * 0xd1342543de82ef95ULL) ^ (index * 0x9e3779b97f4a7c15ULL))
    {
        next();
    }
    std::uint64_t next()
    {
        std::uint64_t z = (mState += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, n) (0 when n is 0).
    std::size_t below(std::size_t n) { return n ? std::size_t(next() % n) : 0; }
    bool chance(double p) { return double(next() >> 11) * 0x1.0p-53 < p; }
    template<typename T>
    const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }

private:
    std::uint64_t mState;
};

// ---------------------------------------------------------------------------------------------
// The corpus: every example scene, and the keys and strings they use.

struct Example {
    std::string name;
    std::string text; ///< the file as it is
    Json doc;
};

fs::path scenesDir() { return fs::path(SPINDRIFT_SOURCE_DIR) / "scenes"; }

void gather(const Json& j, std::set<std::string>& keys, std::set<std::string>& strings)
{
    if (j.is_object()) {
        for (auto it = j.begin(); it != j.end(); ++it) {
            keys.insert(it.key());
            gather(it.value(), keys, strings);
        }
    } else if (j.is_array()) {
        for (const Json& e : j) gather(e, keys, strings);
    } else if (j.is_string()) {
        strings.insert(j.get<std::string>());
    }
}

struct Corpus {
    std::vector<Example> examples;
    std::vector<std::string> keys;    ///< every key of the examples and of the README's format
    std::vector<std::string> strings; ///< every string value of the examples
};

const Corpus& corpus()
{
    static const Corpus c = [] {
        Corpus out;
        std::vector<fs::path> files;
        for (const auto& e : fs::directory_iterator(scenesDir()))
            if (e.path().extension() == ".json") files.push_back(e.path());
        std::sort(files.begin(), files.end());
        std::set<std::string> keys, strings;
        for (const fs::path& f : files) {
            std::ifstream in(f, std::ios::binary);
            Example ex;
            ex.name = f.stem().string();
            ex.text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
            ex.doc = Json::parse(ex.text);
            gather(ex.doc, keys, strings);
            out.examples.push_back(std::move(ex));
        }
        // Keys of the scene format the examples may not use, and one nobody knows.
        for (const char* k :
             {"name", "domain", "time", "physics", "solver", "particle_level_set", "liquid",
              "colliders", "spray", "mist", "output", "boundary", "x-", "x+", "y-", "y+", "z-", "z+",
              "type", "min", "max", "center", "radius", "file", "grid", "velocity", "open",
              "thickness", "level", "waves", "height", "x0", "direction", "wavelength", "phase",
              "active_depth", "sources", "sinks", "start", "end", "volume_control", "enabled",
              "time_constant", "max_error", "motion", "translate", "rotate", "pivot", "start_frame", "rate",
              "positions", "particles_per_cell", "target_density", "density_targeting",
              "surface_emission", "speed", "reincorporation", "conversion", "foam_lifetime",
              "coarsening", "max_particles", "channels", "compression", "half", "mesh", "preview",
              "preview_camera", "eye", "target", "fov", "frames", "fps", "follow", "collider",
              "far_field", "extent", "zz_unknown"})
            keys.insert(k);
        out.keys.assign(keys.begin(), keys.end());
        out.strings.assign(strings.begin(), strings.end());
        return out;
    }();
    return c;
}

// ---------------------------------------------------------------------------------------------
// Values a mutation writes

/// Numbers at and past every limit the parser checks: zero and signs, the extremes of double,
/// 32- and 64-bit integer bounds (as JSON integers), integral and fractional floats.
const std::vector<Json>& numberPool()
{
    static const std::vector<Json> k{
        Json(0), Json(-0.0), Json(1), Json(-1), Json(0.5), Json(2.5), Json(3), Json(48.0),
        Json(1e308), Json(-1e308), Json(1e-300), Json(-1e-300), Json(5e-324), Json(1e30),
        Json(1e9), Json(-1e19), Json(1e19),
        Json(std::int64_t(INT_MAX)), Json(std::int64_t(INT_MAX) + 1), Json(std::int64_t(INT_MIN)),
        Json(std::int64_t(INT_MIN) - 1), Json(std::int64_t(1) << 32),
        Json(std::numeric_limits<std::int64_t>::max()), Json(std::numeric_limits<std::int64_t>::min()),
        Json(std::numeric_limits<std::uint64_t>::max())};
    return k;
}

/// File names, grid names, enum values, paths that climb out, non-ASCII, long strings; with
/// @a withControl also strings holding a newline and a tab (the parser's messages must stay one
/// line whatever the value).
const std::vector<std::string>& stringPool(bool withControl)
{
    static const std::vector<std::string> kPlain{
        "", "x", "surface", "density", "flap", "assets/rock.obj", "assets/glass.vdb",
        "assets/letters.vdb", "assets/flap.$F4.vdb", "assets/flap.####.vdb", "$F", "$F9", "..",
        ".", "/", "assets", "nope.vdb", "\xc3\xa9t\xc3\xa9", std::string(5000, 'x'),
        // a frame pattern longer than any stack's recursion
        "assets/flap." + std::string(20000, '#') + ".vdb"};
    static const std::vector<std::string> kWithControl = [] {
        std::vector<std::string> v = kPlain;
        v.push_back("a\nb");
        v.push_back("tab\there");
        return v;
    }();
    return withControl ? kWithControl : kPlain;
}

const std::vector<Json>& shapePool()
{
    static const std::vector<Json> k = [] {
        std::vector<Json> v;
        for (const char* text :
             {R"({"type": "box", "min": [0, 0, 0], "max": [0.2, 0.2, 0.2]})",
              R"({"type": "sphere", "center": [0.3, 0.3, 0.3], "radius": 0.1})",
              R"({"type": "vdb", "file": "assets/glass.vdb"})",
              R"({"type": "vdb", "file": "assets/flap.$F4.vdb", "grid": "flap"})",
              R"({"type": "mesh", "file": "assets/rock.obj"})",
              R"({"type": "ocean", "level": 0.3})",
              R"({"type": "points", "positions": [[0.1, 0.1, 0.1]]})",
              R"({"type": "solitary", "height": 0.05})",
              R"({"type": "stokes", "height": 0.01, "wavelength": 0.5})",
              R"({"start": 0, "end": 1})", R"({"translate": [[0, 0, 0, 0], [1, 0.1, 0, 0]]})",
              R"({"rotate": [[0, 0, 0, 1, 0], [1, 0, 0, 0, 90]]})",
              R"({"eye": [1, 1, 1], "target": [1, 1, 1]})", R"({"file": "assets/letters.vdb"})",
              "[]", "{}", "[0, 0, 0]", "[1e308, -1e308, 0]", "[0, 0, 0, 0]", "[[0, 1], [1, 2]]",
              "[[0, 1], [0, 2]]", R"(["surface", "surface"])", R"(["mist", "foam", "spray"])"})
            v.push_back(Json::parse(text));
        Json deep = 1; // arrays nested 300 deep
        for (int i = 0; i < 300; ++i) {
            Json a = Json::array();
            a.push_back(std::move(deep));
            deep = std::move(a);
        }
        v.push_back(std::move(deep));
        return v;
    }();
    return k;
}

/// Every node of @a j below @a at (the root itself excluded), in document order.
void collect(const Json& j, const Pointer& at, std::vector<Pointer>& out)
{
    if (j.is_object()) {
        for (auto it = j.begin(); it != j.end(); ++it) {
            const Pointer p = at / it.key();
            out.push_back(p);
            collect(it.value(), p, out);
        }
    } else if (j.is_array()) {
        for (std::size_t i = 0; i < j.size(); ++i) {
            const Pointer p = at / i;
            out.push_back(p);
            collect(j[i], p, out);
        }
    }
}

std::vector<Pointer> nodesOf(const Json& doc)
{
    std::vector<Pointer> nodes;
    collect(doc, Pointer(), nodes);
    return nodes;
}

/// A random subtree of a random example scene.
Json graftFrom(Rng& rng, const Corpus& c)
{
    const Json& doc = rng.pick(c.examples).doc;
    const std::vector<Pointer> nodes = nodesOf(doc);
    return nodes.empty() ? doc : doc.at(rng.pick(nodes));
}

Json randomValue(Rng& rng, const Corpus& c, bool withControl)
{
    switch (rng.below(10)) {
    case 0: case 1: case 2: case 3: return rng.pick(numberPool());
    case 4: return Json(rng.pick(stringPool(withControl)));
    case 5: return Json(rng.pick(c.strings));
    case 6: case 7: return rng.pick(shapePool());
    case 8: {
        static const std::vector<Json> kLiterals{Json(nullptr), Json(true), Json(false)};
        return rng.pick(kLiterals);
    }
    default: return graftFrom(rng, c);
    }
}

/// @a v as compact text of at most 60 bytes, for the mutation log.
std::string brief(const Json& v)
{
    std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
}

std::string where(const Pointer& p) { return p.empty() ? "(root)" : p.to_string(); }

// ---------------------------------------------------------------------------------------------
// Mutations

/// One structural mutation of @a doc; returns what it did ("" if it found nothing to act on).
std::string mutateOnce(Json& doc, Rng& rng, const Corpus& c, bool withControl)
{
    const std::vector<Pointer> nodes = nodesOf(doc);
    const auto withParent = [&](auto pred) {
        std::vector<Pointer> out;
        for (const Pointer& p : nodes)
            if (pred(doc.at(p.parent_pointer()), doc.at(p))) out.push_back(p);
        return out;
    };
    const auto matching = [&](auto pred) {
        std::vector<Pointer> out;
        for (const Pointer& p : nodes)
            if (pred(doc.at(p))) out.push_back(p);
        return out;
    };
    switch (rng.below(10)) {
    case 0: { // a value replaced by another type, an extreme number, a container or a shape
        if (nodes.empty()) return "";
        const Pointer p = rng.pick(nodes);
        const Json v = randomValue(rng, c, withControl);
        doc[p] = v;
        return "replace " + where(p) + " by " + brief(v);
    }
    case 1: { // a key deleted
        const auto members = withParent([](const Json& parent, const Json&) { return parent.is_object(); });
        if (members.empty()) return "";
        const Pointer p = rng.pick(members);
        doc[p.parent_pointer()].erase(p.back());
        return "delete " + where(p);
    }
    case 2: { // a key added (known elsewhere, or unknown) to the root or any object
        std::vector<Pointer> objects = matching([](const Json& j) { return j.is_object(); });
        objects.push_back(Pointer());
        const Pointer p = rng.pick(objects);
        const std::string key = rng.pick(c.keys);
        const Json v = randomValue(rng, c, withControl);
        doc[p][key] = v;
        return "add " + where(p / key) + " = " + brief(v);
    }
    case 3: { // an array element duplicated
        const auto arrays = matching([](const Json& j) { return j.is_array() && !j.empty(); });
        if (arrays.empty()) return "";
        const Pointer p = rng.pick(arrays);
        Json& a = doc[p];
        const std::size_t from = rng.below(a.size()), to = rng.below(a.size() + 1);
        const Json copy = a[from];
        a.insert(a.cbegin() + std::ptrdiff_t(to), copy);
        return "duplicate " + where(p / from) + " at index " + std::to_string(to);
    }
    case 4: { // an array truncated (possibly to nothing)
        const auto arrays = matching([](const Json& j) { return j.is_array(); });
        if (arrays.empty()) return "";
        const Pointer p = rng.pick(arrays);
        Json& a = doc[p];
        const std::size_t n = rng.below(a.size() + 1);
        while (a.size() > n) a.erase(a.size() - 1);
        return "truncate " + where(p) + " to " + std::to_string(n) + " elements";
    }
    case 5: { // a box turned inside out
        const auto boxes = matching(
            [](const Json& j) { return j.is_object() && j.contains("min") && j.contains("max"); });
        if (boxes.empty()) return "";
        const Pointer p = rng.pick(boxes);
        std::swap(doc[p]["min"], doc[p]["max"]);
        return "swap min and max of " + where(p);
    }
    case 6: { // a number scaled toward zero, a sign flip or an overflow
        const auto numbers = matching([](const Json& j) { return j.is_number(); });
        if (numbers.empty()) return "";
        const Pointer p = rng.pick(numbers);
        static const std::vector<double> kFactors{-1, 0, 1e-9, 1e9, 1e300, 1e-300, 0.5, 2, 1.0000001};
        const double f = rng.pick(kFactors);
        doc[p] = doc[p].get<double>() * f; // inf becomes null in the text
        return "scale " + where(p) + " by " + brief(Json(f));
    }
    case 7: { // a string replaced by another of the examples (an enum, a type, a file) or by
              // an odd one (empty, a folder, a long frame pattern)
        const auto strings = matching([](const Json& j) { return j.is_string(); });
        if (strings.empty()) return "";
        const Pointer p = rng.pick(strings);
        // Files get file names half the time: sequences, folders, a frame pattern of 20000 '#'.
        static const std::vector<std::string> kFiles{
            "assets/flap.$F4.vdb", "assets/flap.####.vdb", "assets/flap.$F.vdb",
            "assets/flap." + std::string(20000, '#') + ".vdb", "#", "$F", "..", "/", "assets",
            "nope.vdb", "assets/rock.obj", "assets/glass.vdb", "assets/letters.vdb"};
        const std::string s = p.back() == "file" && rng.chance(0.5) ? rng.pick(kFiles)
                              : rng.chance(0.5)                     ? rng.pick(c.strings)
                                                                    : rng.pick(stringPool(withControl));
        doc[p] = s;
        return "replace string " + where(p) + " by " + brief(Json(s));
    }
    case 8: { // a number replaced by a limit: signs, extremes, integer bounds
        const auto numbers = matching([](const Json& j) { return j.is_number(); });
        if (numbers.empty()) return "";
        const Pointer p = rng.pick(numbers);
        const Json v = rng.pick(numberPool());
        doc[p] = v;
        return "replace number " + where(p) + " by " + brief(v);
    }
    default: { // a subtree of another scene grafted in
        if (nodes.empty()) return "";
        const Pointer p = rng.pick(nodes);
        const Json v = graftFrom(rng, c);
        doc[p] = v;
        return "graft " + brief(v) + " at " + where(p);
    }
    }
}

/// One to three structural mutations of @a ex; returns the text and fills @a log.
std::string mutateTree(const Example& ex, Rng& rng, const Corpus& c, bool withControl,
                       std::string& log)
{
    Json doc = ex.doc;
    const std::size_t steps = 1 + rng.below(3);
    for (std::size_t i = 0; i < steps; ++i) {
        std::string what;
        for (int attempt = 0; attempt < 8 && what.empty(); ++attempt)
            what = mutateOnce(doc, rng, c, withControl);
        if (!what.empty()) log += (log.empty() ? "" : "; ") + what;
    }
    return doc.dump(rng.chance(0.5) ? 2 : -1, ' ', false, Json::error_handler_t::replace);
}

/// One to four byte-level mutations of the file's text: bit flips, deletions, insertions of
/// JSON punctuation or of any byte (NUL and invalid UTF-8 included), truncation, copied runs.
std::string mutateText(const Example& ex, Rng& rng, std::string& log)
{
    static const std::string kPunctuation = "{}[]\":,-+.eE0123456789 \\tnfu";
    std::string t = ex.text;
    const std::size_t steps = 1 + rng.below(4);
    for (std::size_t i = 0; i < steps; ++i) {
        const std::size_t pos = rng.below(t.size() + 1);
        const std::string at = " at byte " + std::to_string(pos);
        if (!log.empty()) log += "; ";
        switch (rng.below(6)) {
        case 0:
            if (pos < t.size()) {
                const int bit = int(rng.below(8));
                t[pos] = char(t[pos] ^ (1 << bit));
                log += "flip bit " + std::to_string(bit) + at;
                break;
            }
            [[fallthrough]];
        case 1: {
            const std::size_t n = 1 + rng.below(8);
            t.erase(std::min(pos, t.size()), n);
            log += "delete " + std::to_string(n) + " bytes" + at;
            break;
        }
        case 2: {
            const char ch = kPunctuation[rng.below(kPunctuation.size())];
            t.insert(pos, 1, ch);
            log += "insert '" + std::string(1, ch) + "'" + at;
            break;
        }
        case 3: {
            const unsigned char ch = static_cast<unsigned char>(rng.below(256));
            t.insert(pos, 1, char(ch));
            log += "insert byte " + std::to_string(unsigned(ch)) + at;
            break;
        }
        case 4:
            t.resize(pos);
            log += "truncate" + at;
            break;
        default: {
            const std::size_t from = rng.below(t.size() + 1), n = 1 + rng.below(40);
            const std::string run = t.substr(std::min(from, t.size()), n);
            t.insert(pos, run);
            log += "copy " + std::to_string(run.size()) + " bytes from byte " +
                   std::to_string(from) + at;
            break;
        }
        }
    }
    return t;
}

struct Case {
    std::string kind; ///< "tree" or "text"
    std::string log;  ///< the mutations, in order
    std::string text; ///< the mutated scene
};

/// Case @a index of example @a e under @a seed; @a stream keeps the two tests' cases apart.
Case makeCase(std::uint64_t seed, std::uint64_t stream, std::size_t e, std::size_t index,
              bool withControl)
{
    const Corpus& c = corpus();
    Rng rng(seed, stream * 1000 + e, index);
    Case k;
    if (rng.chance(0.7)) {
        k.kind = "tree";
        k.text = mutateTree(c.examples[e], rng, c, withControl, k.log);
    } else {
        k.kind = "text";
        k.text = mutateText(c.examples[e], rng, k.log);
    }
    return k;
}

// ---------------------------------------------------------------------------------------------
// Judging one mutated scene

std::string demangled(const std::type_info& t)
{
    int status = 0;
    char* name = abi::__cxa_demangle(t.name(), nullptr, nullptr, &status);
    std::string out = status == 0 && name ? name : t.name();
    std::free(name);
    return out;
}

/// @a text with bytes outside printable ASCII as \xNN, cut after @a limit bytes.
std::string printable(const std::string& text, std::size_t limit = 1500)
{
    std::string out;
    for (std::size_t i = 0; i < text.size() && i < limit; ++i) {
        const unsigned char ch = static_cast<unsigned char>(text[i]);
        if (ch == '\n' || (ch >= 0x20 && ch < 0x7f)) {
            out += char(ch);
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", ch);
            out += buf;
        }
    }
    if (text.size() > limit) out += "... (" + std::to_string(text.size()) + " bytes)";
    return out;
}

struct Verdict {
    bool accepted = false;
    std::string failure; ///< empty: the property holds
};

/// Accepted (and its resolved scene serialises and parses back), or refused with an InputError
/// of one line; anything else is a failure.
Verdict judge(const std::string& text, const std::string& baseDir)
{
    Verdict v;
    try {
        const Scene scene = parseScene(text, baseDir);
        v.accepted = true;
        std::string resolved;
        try {
            resolved = sceneToJson(scene);
        } catch (const std::exception& e) {
            v.failure = "accepted, but sceneToJson threw " + demangled(typeid(e)) + ": " + e.what();
            return v;
        }
        try {
            parseScene(resolved, baseDir);
        } catch (const std::exception& e) {
            v.failure = "accepted, but its resolved scene does not parse back (" +
                        demangled(typeid(e)) + ": " + e.what() + "); resolved scene:\n" +
                        printable(resolved, 4000);
        }
    } catch (const InputError& e) {
        const std::string msg = e.what();
        if (msg.empty() || msg.find('\n') != std::string::npos || msg.find('\r') != std::string::npos)
            v.failure = "refused with a message that is not one line: \"" + printable(msg) + "\"";
    } catch (const std::exception& e) {
        v.failure = "threw " + demangled(typeid(e)) + ", not an InputError: " + e.what();
    } catch (...) {
        v.failure = "threw something that is not a std::exception";
    }
    return v;
}

// ---------------------------------------------------------------------------------------------
// If a case crashes the process, say which one before it ends.

char gCurrentCase[4096];
std::size_t gCurrentCaseLength = 0;
struct sigaction gPreviousAction[NSIG];
constexpr int kFatalSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};
alignas(16) char gAltStack[1 << 16];

void writeCurrentCase()
{
    if (gCurrentCaseLength > 0) {
        const ssize_t n = write(STDERR_FILENO, gCurrentCase, gCurrentCaseLength);
        (void)n;
    }
}

/// Reports the case, then puts the previous handler back and returns: the faulting instruction
/// runs again (abort raises again) under it, so the process ends as it would have.
void onFatalSignal(int sig)
{
    writeCurrentCase();
    sigaction(sig, &gPreviousAction[sig], nullptr);
}

class CrashReporter
{
public:
    CrashReporter()
    {
        if (__sanitizer_set_death_callback) { // ASan and UBSan report their own errors
            __sanitizer_set_death_callback(&writeCurrentCase);
            return;
        }
        stack_t alt{};
        alt.ss_sp = gAltStack; // a stack overflow still gets its message out
        alt.ss_size = sizeof gAltStack;
        mAltStack = sigaltstack(&alt, &mPreviousStack) == 0;
        struct sigaction sa {};
        sa.sa_handler = &onFatalSignal;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_ONSTACK;
        for (int sig : kFatalSignals) sigaction(sig, &sa, &gPreviousAction[sig]);
        mHandlers = true;
    }
    ~CrashReporter()
    {
        gCurrentCaseLength = 0;
        if (__sanitizer_set_death_callback) __sanitizer_set_death_callback(nullptr);
        if (mHandlers)
            for (int sig : kFatalSignals) sigaction(sig, &gPreviousAction[sig], nullptr);
        if (mAltStack) sigaltstack(&mPreviousStack, nullptr);
    }
    CrashReporter(const CrashReporter&) = delete;
    CrashReporter& operator=(const CrashReporter&) = delete;

    /// The case about to run, written out if the process dies during it.
    static void describe(const std::string& what)
    {
        const std::string line = "\nSceneFuzz: the process died on " + what + "\n";
        gCurrentCaseLength = std::min(line.size(), sizeof gCurrentCase);
        std::memcpy(gCurrentCase, line.data(), gCurrentCaseLength);
    }

private:
    bool mHandlers = false, mAltStack = false;
    stack_t mPreviousStack{};
};

std::string caseName(std::uint64_t seed, const std::string& scene, std::size_t index,
                     const Case& k)
{
    return "seed " + std::to_string(seed) + " (SPINDRIFT_FUZZ_SEED=" + std::to_string(seed) +
           " reproduces it), scene " + scene + ", case " + std::to_string(index) + " (" +
           k.kind + " mutation: " + k.log + ")";
}

// ---------------------------------------------------------------------------------------------
// `spindrift check` in a child, stdout and stderr apart, with a time limit

struct CheckRun {
    int code = -1; ///< exit code, or 128 + signal
    bool timedOut = false;
    std::string out, err;
};

std::string readFile(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

CheckRun runCheck(const fs::path& scene, const fs::path& dir)
{
    CheckRun r;
    const std::string outFile = (dir / "check.out").string(), errFile = (dir / "check.err").string();
    std::vector<std::string> args{SPINDRIFT_CLI, "check", scene.string()};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, outFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, errFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = -1;
    const int spawned = posix_spawn(&pid, SPINDRIFT_CLI, &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (spawned != 0) {
        r.err = std::string("posix_spawn failed: ") + std::strerror(spawned);
        return r;
    }
    // A check takes a tenth of a second (a few under the sanitizers); minutes is a hang.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
    int status = 0;
    for (;;) {
        const pid_t w = waitpid(pid, &status, WNOHANG);
        if (w == pid) break;
        if (w < 0 && errno != EINTR) {
            r.err = std::string("waitpid failed: ") + std::strerror(errno);
            return r;
        }
        if (std::chrono::steady_clock::now() > deadline) {
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            r.timedOut = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = readFile(outFile);
    r.err = readFile(errFile);
    return r;
}

} // namespace

// ---------------------------------------------------------------------------------------------

TEST(SceneFuzz, MutatedScenesAreAcceptedOrRefusedNeverCrash)
{
    const Corpus& c = corpus();
    ASSERT_FALSE(c.examples.empty()) << "no example scenes in " << scenesDir();
    const std::uint64_t seed = fuzzSeed();
    const std::size_t total = std::size_t(envNumber("SPINDRIFT_FUZZ_CASES", kDefaultCases));
    const std::size_t perScene = (total + c.examples.size() - 1) / c.examples.size();
    const std::string baseDir = scenesDir().string();

    CrashReporter reporter;
    std::size_t cases = 0, accepted = 0, refused = 0, failures = 0;
    std::set<std::string> kinds;
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t e = 0; e < c.examples.size(); ++e) {
        for (std::size_t i = 0; i < perScene; ++i) {
            const Case k = makeCase(seed, 1, e, i, /*withControl=*/true);
            const std::string name = caseName(seed, c.examples[e].name, i, k);
            CrashReporter::describe(name);
            const Verdict v = judge(k.text, baseDir);
            ++cases;
            ++(v.accepted ? accepted : refused);
            if (v.failure.empty()) continue;
            ++failures;
            // The first case of each kind of failure (its first line), at most 10 kinds.
            const std::string kind = v.failure.substr(0, v.failure.find('\n'));
            if (kinds.size() < 10 && kinds.insert(kind).second)
                ADD_FAILURE() << name << "\n  " << v.failure << "\n  mutated scene:\n"
                              << printable(k.text);
        }
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ SceneFuzz ] seed %llu: %zu mutated scenes of %zu examples, %zu accepted, "
                "%zu refused, %.1f s\n",
                static_cast<unsigned long long>(seed), cases, c.examples.size(), accepted,
                refused, seconds);
    EXPECT_EQ(failures, 0u) << "mutated scenes broke the property (the first of each kind shown)";
    EXPECT_GE(cases, total);
    // The mutations must reach past the JSON syntax into every validator, and some must stay
    // valid (the serialisation is only exercised on those).
    EXPECT_GE(accepted, cases / 30) << "almost every mutation was refused";
    EXPECT_GE(refused, cases / 3) << "almost every mutation was accepted";
}

TEST(SceneFuzz, CheckCommandExitsZeroOrTwoOnMutatedScenes)
{
    // Per example scene, two mutations the parser accepts (they reach the asset and estimate
    // code of `check`) and one it refuses.
    constexpr int kAcceptedPerScene = 2, kRefusedPerScene = 1, kAttempts = 400;
    const Corpus& c = corpus();
    ASSERT_FALSE(c.examples.empty());
    const std::uint64_t seed = fuzzSeed();
    test::TempDir dir("fuzz_check");
    CrashReporter reporter;
    // Relative asset paths of the examples resolve against the mutated scene's folder.
    fs::create_directory_symlink(scenesDir() / "assets", dir.path / "assets");

    std::size_t runs = 0, exitedZero = 0, exitedTwo = 0;
    for (std::size_t e = 0; e < c.examples.size(); ++e) {
        int wantAccepted = kAcceptedPerScene, wantRefused = kRefusedPerScene;
        for (std::size_t i = 0; i < std::size_t(kAttempts) && (wantAccepted > 0 || wantRefused > 0);
             ++i) {
            // No control characters in values here: the asset loaders print file and grid names
            // as they are (a name holding a newline breaks their one-line message). The
            // examples hold no backslash, so none means no escaped control character either.
            const Case k = makeCase(seed, 2, e, i, /*withControl=*/false);
            if (k.text.find('\\') != std::string::npos) continue;
            const std::string name = caseName(seed, c.examples[e].name, i, k);
            CrashReporter::describe(name);
            const Verdict v = judge(k.text, dir.path.string());
            int& want = v.accepted ? wantAccepted : wantRefused;
            if (want <= 0) continue;
            --want;
            const std::string file = dir.write(c.examples[e].name + "." + std::to_string(i) + ".json",
                                               k.text);
            const CheckRun r = runCheck(file, dir.path);
            ++runs;
            const std::string context = name + "\n  exit " + std::to_string(r.code) +
                                        (r.timedOut ? " (killed after 180 s)" : "") +
                                        "\n  stderr: " + printable(r.err) +
                                        "\n  mutated scene:\n" + printable(k.text);
            EXPECT_TRUE(v.failure.empty()) << v.failure << "\n  " << context;
            EXPECT_TRUE(r.code == 0 || r.code == 2) << "not 0 or 2: " << context;
            exitedZero += r.code == 0;
            exitedTwo += r.code == 2;
            if (r.code == 2) {
                EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << context;
                EXPECT_FALSE(r.err.empty() || r.err.back() != '\n') << context;
                EXPECT_EQ(r.err.rfind("spindrift: ", 0), 0u) << context;
            } else if (r.code == 0) {
                EXPECT_NE(r.out.find("scene OK"), std::string::npos) << context << "\n  stdout: "
                                                                     << printable(r.out);
            }
            if (!v.accepted) {
                EXPECT_EQ(r.code, 2) << "the parser refuses it, check did not: " << context;
            }
        }
        EXPECT_EQ(wantAccepted, 0) << c.examples[e].name << ": too few accepted mutations";
        EXPECT_EQ(wantRefused, 0) << c.examples[e].name << ": too few refused mutations";
    }
    std::printf("[ SceneFuzz ] seed %llu: %zu mutated scenes checked, %zu exited 0, %zu exited 2\n",
                static_cast<unsigned long long>(seed), runs, exitedZero, exitedTwo);
    EXPECT_GE(runs, c.examples.size() * (kAcceptedPerScene + kRefusedPerScene));
}

// Regressions of what the fuzzer found.

TEST(SceneFuzz, AFrameNumberPatternOfAHundredThousandHashesIsNoCrash)
{
    // std::regex recursed once per '#': a long run overflowed the stack.
    const std::string file = "assets/flap." + std::string(100000, '#') + ".vdb";
    const Scene s = parseScene(R"({"colliders": [{"type": "vdb", "file": ")" + file +
                                   R"(", "grid": "flap"}]})",
                               "/scenes");
    ASSERT_EQ(s.colliders.size(), 1u);
    EXPECT_TRUE(s.colliders[0].isSequence());
    const std::string one = s.colliders[0].sequenceFile(1);
    EXPECT_EQ(one.size(), s.colliders[0].file.size());
    EXPECT_EQ(one.substr(one.size() - 6), "01.vdb");
    EXPECT_EQ(one.find('#'), std::string::npos);
}

TEST(SceneFuzz, SequenceFileNamesArePaddedLikePrintf)
{
    struct Pattern {
        const char* file;   ///< after "/seq/"
        const char* prefix; ///< the name before the number
        int width;          ///< printf "%0*d" width; -1: not a sequence
        const char* suffix;
    };
    const Pattern patterns[] = {
        {"f.$F.vdb", "f.", 0, ".vdb"},      {"f.$F4.vdb", "f.", 4, ".vdb"},
        {"f.$F1.vdb", "f.", 1, ".vdb"},     {"f.$F12.vdb", "f.", 1, "2.vdb"},
        {"f.####.vdb", "f.", 4, ".vdb"},    {"a#b##.vdb", "a", 1, "b##.vdb"},
        {"f.$G4.##.vdb", "f.$G4.", 2, ".vdb"}, {"x$F", "x", 0, ""},
        {"$F3", "", 3, ""},                 {"f$.vdb", "", -1, ""},
        {"f.vdb", "", -1, ""},
    };
    for (const Pattern& p : patterns) {
        ShapeSpec s;
        s.type = ShapeSpec::Type::Vdb;
        s.file = std::string("/seq#/") + p.file; // a '#' in a folder is no pattern
        SCOPED_TRACE(s.file);
        EXPECT_EQ(s.isSequence(), p.width >= 0);
        for (int n : {INT_MIN, -1234, -5, -1, 0, 1, 7, 42, 999, 1000, 12345, INT_MAX}) {
            if (p.width < 0) {
                EXPECT_EQ(s.sequenceFile(n), s.file);
                continue;
            }
            char digits[32];
            std::snprintf(digits, sizeof digits, "%0*d", p.width, n);
            EXPECT_EQ(s.sequenceFile(n), std::string("/seq#/") + p.prefix + digits + p.suffix)
                << n;
        }
    }
}

TEST(SceneFuzz, SpraySourceStartingAfterItsDefaultEndIsRefusedNamingStart)
{
    // The default end is 1e30: a later start without "end" dereferenced the missing key.
    try {
        parseScene(R"({"spray": {"coupling": "sph_only", "sources": [
            {"type": "box", "min": [0,0,0], "max": [0.5,0.5,0.5], "rate": 10, "start": 1e31}]}})",
                   "/scenes");
        FAIL() << "accepted";
    } catch (const SceneError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("spray.sources[0].start: ", 0), 0u) << e.what();
    }
}

TEST(SceneFuzz, KeyframedColliderResolvesToASceneThatParsesBack)
{
    // The resolved scene wrote the collider's (zero) velocity beside its motion, which the parser
    // refuses together.
    const Scene s = parseScene(R"({"colliders": [{"type": "box", "min": [0,0,0], "max": [0.1,0.1,0.1],
        "motion": {"rotate": [[0, 0,0,1, 0], [1, 0,0,1, 30]], "pivot": [0.05, 0, 0]}}]})",
                               "/scenes");
    const std::string text = sceneToJson(s);
    const Scene back = parseScene(text, "/elsewhere");
    ASSERT_EQ(back.colliders.size(), 1u);
    EXPECT_FALSE(back.colliders[0].velocityGiven);
    EXPECT_EQ(back.colliders[0].motion.rotate, s.colliders[0].motion.rotate);
    EXPECT_EQ(sceneToJson(back), text);
}

TEST(SceneFuzz, KeysWithControlCharactersKeepErrorMessagesOnOneLine)
{
    // A key of the file is a step of the JSON path in the parser's own messages: it was written
    // as it is, so an escaped newline in a key split the one-line message.
    const auto errorOf = [](const std::string& text) -> std::string {
        try {
            parseScene(text, "/scenes");
        } catch (const SceneError& e) {
            return e.what();
        }
        return "(no error)";
    };
    EXPECT_EQ(errorOf(R"({"zz\nkey": {"a": 1, "a": 2}})"), R"("zz\nkey": duplicate key "a")");
    EXPECT_EQ(errorOf(R"({"liquid": {"x\ty": [1e999]}})"),
              R"(liquid."x\ty"[0]: must be a finite number, got 1e999)");
}

TEST(SceneFuzz, ADomainBeyondA32BitIndexSpaceIsRefusedNamingTheDomain)
{
    // A voxel size the fuzzer tried (5e-324) passed `check` and could not run.
    try {
        spindrift::parseScene(R"({ "domain": { "voxel_size": 1e-300 } })", "/");
        FAIL() << "accepted";
    } catch (const spindrift::InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("domain", 0), 0u) << e.what();
        EXPECT_NE(std::string(e.what()).find("2^28"), std::string::npos) << e.what();
    }
}
