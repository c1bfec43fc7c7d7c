// SPDX-License-Identifier: Apache-2.0
/// @file Mist.cpp
/// @brief Scene section `mist`: the secondary air simulation and the mist particles it carries
/// (Losasso et al. 2008, Fig. 6). On, with every default, as soon as the object is present.
#include "scene/SceneJson.h"

namespace spindrift::scenejson {

MistSpec parseMist(const Json& root)
{
    MistSpec m;
    if (!find(root, "mist")) return m; // absent: off, and no stage is built
    const std::string path = "mist";
    const Json& j = getObject("", root, path,
                              {"enabled", "coarsening", "source_speed", "rate", "spray_drag",
                               "surface_drag", "particle_drag", "lifetime", "radius",
                               "max_particles"});
    m.enabled = getBool(path, j, "enabled", true);
    m.coarsening = getInt(path, j, "coarsening", m.coarsening, kAtLeastOne);
    m.sourceSpeed = getNumber(path, j, "source_speed", m.sourceSpeed, kPositive);
    m.rate = getNumber(path, j, "rate", m.rate, kNonNegative);
    m.sprayDrag = getNumber(path, j, "spray_drag", m.sprayDrag, kNonNegative);
    m.surfaceDrag = getNumber(path, j, "surface_drag", m.surfaceDrag, kNonNegative);
    m.particleDrag = getNumber(path, j, "particle_drag", m.particleDrag, kPositive);
    m.lifetime = getNumber(path, j, "lifetime", m.lifetime, kPositive);
    m.radius = getNumber(path, j, "radius", m.radius, kNonNegative);
    m.maxParticles = getInt(path, j, "max_particles", int(m.maxParticles), kNonNegative);
    return m;
}

Json mistToJson(const MistSpec& m)
{
    return {{"enabled", m.enabled},
            {"coarsening", m.coarsening},
            {"source_speed", m.sourceSpeed},
            {"rate", m.rate},
            {"spray_drag", m.sprayDrag},
            {"surface_drag", m.surfaceDrag},
            {"particle_drag", m.particleDrag},
            {"lifetime", m.lifetime},
            {"radius", m.radius},
            {"max_particles", m.maxParticles}};
}

} // namespace spindrift::scenejson
