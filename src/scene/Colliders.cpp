// SPDX-License-Identifier: Apache-2.0
/// @file Colliders.cpp
/// @brief Scene section `colliders`: static shapes, shapes with a constant velocity or keyframed
/// rigid motion, and VDB file sequences (one level set per frame).
#include "scene/SceneJson.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>

namespace spindrift {

namespace {

/// `$F4`, `$F` (no padding) or a run of `#` (padded to its length) in a file name.
struct FramePattern {
    std::size_t pos = std::string::npos, length = 0;
    int width = 0;
};

FramePattern findFramePattern(const std::string& file)
{
    // Only the file name may hold the pattern, not the folders above it. The first `$F` or `#`
    // from the left wins. A plain scan, not std::regex: libstdc++'s regex matcher recurses once
    // per character of a `#+` run, so a long run overflowed the stack (a crash on a scene).
    const std::size_t nameStart = file.find_last_of('/') + 1;
    FramePattern p;
    for (std::size_t i = nameStart; i < file.size(); ++i) {
        if (file[i] == '$' && i + 1 < file.size() && file[i + 1] == 'F') {
            const bool digit = i + 2 < file.size() && file[i + 2] >= '0' && file[i + 2] <= '9';
            p.pos = i;
            p.length = digit ? 3 : 2;
            p.width = digit ? file[i + 2] - '0' : 0;
            return p;
        }
        if (file[i] == '#') {
            p.pos = i;
            while (i < file.size() && file[i] == '#') ++i;
            p.length = i - p.pos;
            p.width = int(std::min<std::size_t>(p.length, INT_MAX));
            return p;
        }
    }
    return p;
}

} // namespace

bool ShapeSpec::isSequence() const
{
    return (type == Type::Vdb || type == Type::Mesh) && findFramePattern(file).pos != std::string::npos;
}

std::string ShapeSpec::sequenceFile(int number) const
{
    const FramePattern p = findFramePattern(file);
    if (p.pos == std::string::npos) return file;
    // printf's "%0*d", without its fixed buffer (a run of '#' may be longer than any buffer).
    std::string digits = std::to_string(std::llabs(static_cast<long long>(number)));
    const std::size_t sign = number < 0 ? 1 : 0;
    if (digits.size() + sign < std::size_t(p.width))
        digits.insert(0, std::size_t(p.width) - digits.size() - sign, '0');
    if (number < 0) digits.insert(0, 1, '-');
    return file.substr(0, p.pos) + digits + file.substr(p.pos + p.length);
}

namespace scenejson {

namespace {

RigidMotion parseMotion(const std::string& path, const Json& collider)
{
    const Json& j = getObject(path, collider, "motion", {"translate", "rotate", "pivot"});
    const std::string p = child(path, "motion");
    RigidMotion m;
    m.translate = parseKeys<4>(child(p, "translate"), find(j, "translate"), "[t, x, y, z]");
    m.rotate = parseKeys<5>(child(p, "rotate"), find(j, "rotate"), "[t, ax, ay, az, degrees]");
    for (std::size_t i = 0; i < m.rotate.size(); ++i) {
        const auto& r = m.rotate[i];
        if (r[1] == 0 && r[2] == 0 && r[3] == 0)
            fail(element(child(p, "rotate"), i), "the rotation axis must not be zero");
    }
    m.pivot = getVec3(p, j, "pivot", m.pivot);
    return m;
}

} // namespace

std::vector<ShapeSpec> parseColliders(const Json* list, const fs::path& baseDir)
{
    const std::string path = "colliders";
    std::vector<ShapeSpec> colliders;
    if (!list) return colliders;
    if (!list->is_array()) failValue(path, "expected an array of shapes", *list);
    for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string p = element(path, i);
        const Json& j = (*list)[i];
        ShapeSpec s = parseShape(p, j, baseDir, {"motion", "start_frame", "name"});
        s.name = getString(p, j, "name", "");
        for (const ShapeSpec& other : colliders)
            if (!s.name.empty() && other.name == s.name)
                failValue(child(p, "name"), "already names " + other.jsonPath, Json(s.name));
        s.motion = parseMotion(p, j);
        if (find(j, "motion") && s.motion.empty())
            fail(child(p, "motion"), "give \"translate\" or \"rotate\" keys");
        if (!s.motion.empty() && s.velocityGiven)
            fail(child(p, "velocity"), "give either a velocity or a motion, not both");
        if (!s.motion.empty() && s.isSequence())
            fail(child(p, "motion"), "a file sequence moves by its frames; it takes no motion");
        if (find(j, "start_frame") && !s.isSequence())
            fail(child(p, "start_frame"), "only a file sequence (a file name with $F4 or ####) "
                                          "takes a start frame");
        s.startFrame = getInt(p, j, "start_frame", s.startFrame, Limit{});
        colliders.push_back(s);
    }
    return colliders;
}

Json collidersToJson(const std::vector<ShapeSpec>& colliders)
{
    Json list = Json::array();
    for (const ShapeSpec& s : colliders) {
        Json j = shapeToJson(s);
        if (!s.motion.empty()) {
            // A keyframed collider takes no velocity (the parser refuses both): without this
            // erase the resolved scene of such a collider did not parse back.
            j.erase("velocity");
            Json m;
            if (!s.motion.translate.empty()) m["translate"] = s.motion.translate;
            if (!s.motion.rotate.empty()) m["rotate"] = s.motion.rotate;
            m["pivot"] = s.motion.pivot;
            j["motion"] = m;
        }
        if (s.isSequence()) j["start_frame"] = s.startFrame;
        if (!s.name.empty()) j["name"] = s.name;
        list.push_back(j);
    }
    return list;
}

} // namespace scenejson
} // namespace spindrift
