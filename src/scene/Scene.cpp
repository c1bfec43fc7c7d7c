// SPDX-License-Identifier: Apache-2.0
/// @file Scene.cpp
/// @brief Scene-file parsing, validation and serialisation (see Scene.h): the top level; each
/// section has its own file (Domain, Liquid, Colliders, Spray, Mist, Output) over the toolkit in
/// SceneJson.h.
#include "scene/SceneJson.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <system_error>

namespace spindrift {

using namespace scenejson;

namespace {

constexpr const char* kTopLevelPath = "(scene)";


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

Scene parseTree(const Json& root, const std::string& baseDir)
{
    if (!root.is_object()) failValue("", "expected an object", root);
    checkUnknownKeys(root, "", {"name", "domain", "time", "physics", "solver",
                                "particle_level_set", "liquid", "colliders", "spray", "mist",
                                "output"});
    Scene scene;
    scene.baseDir = absolutePath(baseDir);
    const fs::path base(scene.baseDir);
    scene.name = parseName(root, scene.name);
    scene.domain = parseDomain(root);
    scene.time = parseTime(root);
    scene.physics = parsePhysics(root);
    scene.solver = parseSolver(root);
    scene.pls = parsePls(root);
    scene.liquid = parseLiquid(root, base);
    resolveOceans(scene.liquid, scene.domain, scene.physics);
    scene.colliders = parseColliders(find(root, "colliders"), base);
    if (const std::string& name = scene.domain.follow.collider; !name.empty()) {
        const auto c = std::find_if(scene.colliders.begin(), scene.colliders.end(),
                                    [&](const ShapeSpec& s) { return s.name == name; });
        if (c == scene.colliders.end())
            failValue("domain.follow.collider", "the name of a collider (colliders[].name)",
                      Json(name));
        if (c->isSequence() || !c->moves())
            failValue("domain.follow.collider",
                      "a collider with a \"motion\" or a \"velocity\" (" + c->jsonPath +
                          (c->isSequence() ? " is a file sequence" : " does not move") + ")",
                      Json(name));
    }
    scene.spray = parseSpray(root, base);
    // Coupled spray is born from removed negative markers: each stands for the liquid a band
    // cell's markers share, so the SPH target follows the marker density (3/4 of the markers
    // per cell; on a thin sheet that makes the spray carry what the level set loses to within
    // 4 %, measured) unless the scene sets it.
    const Json* spray = find(root, "spray");
    if ((scene.spray.oneWay() || scene.spray.twoWay()) && scene.pls.enabled &&
        !(spray && find(*spray, "target_particles_per_cell")))
        scene.spray.targetParticlesPerCell = 0.75 * scene.pls.particlesPerCell;
    scene.mist = parseMist(root);
    scene.output = parseOutput(root, scene.name, base, scene.mist.enabled);
    if (scene.output.farField.enabled() && !hasOcean(scene.liquid))
        fail("output.far_field", "needs an ocean in liquid.initial (the far field is its sea)");
    if (scene.output.farField.voxelSize == 0) scene.output.farField.voxelSize = scene.domain.voxelSize;
    return scene;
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
                                                    "vel_mac", "spray", "bubbles",
                                                    "sph_density", "foam", "mist"};
    return kChannels;
}

const char* toString(BoundaryType t) { return nameOf(t, kBoundaryNames); }
const char* toString(ShapeSpec::Type t) { return nameOf(t, kShapeTypeNames); }
const char* toString(WaveSpec::Type t) { return nameOf(t, kWaveTypeNames); }
const char* toString(OutputSpec::Mesh m) { return nameOf(m, kMeshNames); }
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
    j["domain"] = domainToJson(scene.domain);
    j["time"] = timeToJson(scene.time);
    j["physics"] = physicsToJson(scene.physics);
    j["solver"] = solverToJson(scene.solver);
    j["particle_level_set"] = plsToJson(scene.pls);
    j["liquid"] = liquidToJson(scene.liquid);
    j["colliders"] = collidersToJson(scene.colliders);
    j["spray"] = sprayToJson(scene.spray);
    // Only when on: a scene without mist reads (and fingerprints its checkpoints) as before.
    if (scene.mist.enabled) j["mist"] = mistToJson(scene.mist);
    j["output"] = outputToJson(scene.output);
    return j.dump(2);
}

} // namespace spindrift
