// SPDX-License-Identifier: Apache-2.0
/// @file Output.cpp
/// @brief Scene section `output`: cache folder, channels, compression, half floats,
/// per-frame meshes, previews and the far-field sea.
#include "scene/SceneJson.h"

#include <algorithm>
#include <iterator>

namespace spindrift::scenejson {

namespace {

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

} // namespace

OutputSpec parseOutput(const Json& root, const std::string& sceneName, const fs::path& baseDir,
                       bool mist)
{
    const std::string path = "output";
    const Json& j = getObject("", root, path, {"dir", "channels", "compression", "half", "mesh", "preview",
                                                   "preview_camera", "stage_volumes", "far_field"});
    OutputSpec o;
    // A dir given in the scene is relative to the scene's folder; the default is relative to
    // the working directory, so `spindrift run scenes/x.json` writes ./out/x.
    o.dir = find(j, "dir") ? resolvePath(baseDir, getString(path, j, "dir", ""))
                           : resolvePath(fs::current_path(), "out/" + sceneName);
    // Mist is asked for by its own section: the default channels carry it; a list the scene
    // gives is taken as it is.
    std::vector<std::string> defaults = o.channels;
    if (mist) defaults.push_back("mist");
    o.channels = parseChannels(child(path, "channels"), find(j, "channels"), defaults);
    o.compression = getEnum(path, j, "compression", o.compression, kCompressionNames);
    o.half = getBool(path, j, "half", o.half);
    o.mesh = getEnum(path, j, "mesh", o.mesh, kMeshNames);
    o.preview = getBool(path, j, "preview", o.preview);
    o.stageVolumes = getBool(path, j, "stage_volumes", o.stageVolumes);
    if (find(j, "preview_camera")) {
        const std::string cp = child(path, "preview_camera");
        const Json& c = getObject(path, j, "preview_camera", {"eye", "target", "fov"});
        for (const char* key : {"eye", "target"})
            if (!find(c, key)) fail(cp, std::string("missing key \"") + key + "\"");
        o.previewCameraGiven = true;
        o.previewEye = getVec3(cp, c, "eye", o.previewEye);
        o.previewTarget = getVec3(cp, c, "target", o.previewTarget);
        o.previewFov = getNumber(cp, c, "fov", o.previewFov, Limit{0, true, 170, true});
        if (o.previewEye == o.previewTarget)
            failValue(child(cp, "target"), "must differ from the eye", *find(c, "target"));
    }
    if (find(j, "far_field")) {
        const std::string fp = child(path, "far_field");
        const Json& f = getObject(path, j, "far_field", {"extent", "voxel_size"});
        if (!find(f, "extent")) fail(fp, "missing key \"extent\"");
        o.farField.extent = getNumber(fp, f, "extent", o.farField.extent, kPositive);
        o.farField.voxelSize = getNumber(fp, f, "voxel_size", o.farField.voxelSize, kNonNegative);
    }
    const bool surface =
        std::find(o.channels.begin(), o.channels.end(), "surface") != o.channels.end();
    if ((o.preview || o.mesh != OutputSpec::Mesh::None) && !surface)
        fail(child(path, o.preview ? "preview" : "mesh"), "needs the \"surface\" channel in "
                                                          "output.channels");
    return o;
}

Json outputToJson(const OutputSpec& o)
{
    Json j{{"dir", o.dir},
           {"channels", o.channels},
           {"compression", nameOf(o.compression, kCompressionNames)},
           {"half", o.half},
           {"mesh", nameOf(o.mesh, kMeshNames)},
           {"preview", o.preview},
           {"stage_volumes", o.stageVolumes}};
    if (o.farField.enabled())
        j["far_field"] = {{"extent", o.farField.extent}, {"voxel_size", o.farField.voxelSize}};
    if (o.previewCameraGiven)
        j["preview_camera"] = {{"eye", o.previewEye}, {"target", o.previewTarget},
                               {"fov", o.previewFov}};
    return j;
}

} // namespace spindrift::scenejson
