// SPDX-License-Identifier: Apache-2.0
/// @file Spray.cpp
/// @brief Scene section `spray`: removed negative particles, and the diffuse SPH solver that moves them.
#include "scene/SceneJson.h"

#include <algorithm>
#include <iterator>

namespace spindrift::scenejson {

SpraySpec parseSpray(const Json& root, const fs::path& baseDir)
{
    const Json& j = getObject("", root, "spray", {"coupling"});
    SpraySpec s;
    s.coupling = getEnum("spray", j, "coupling", s.coupling, kCouplingNames);
    return s;
}

Json sprayToJson(const SpraySpec& s)
{
    return {{"coupling", nameOf(s.coupling, kCouplingNames)}};
}

} // namespace spindrift::scenejson
