// SPDX-License-Identifier: Apache-2.0
/// @file BenchScenes.h
/// @brief Scenes the bench measures that tests check too (private to the library and tests).
#pragma once

#include <string>

namespace spindrift {

/// Scene JSON: a 0.1 x 0.2 x 0.1 m column of water at 1 cm in the corner of a box of @a size
/// metres ("x,y,z"), walls and an open top, particle level set on, @a frames at 24 fps. The
/// sparse-scaling pair: a 0.6 x 0.6 x 0.3 m tank against a 40 x 30 x 10 m domain.
std::string cornerColumnScene(const char* size, int frames);

/// Scene JSON: the peer comparison's case, Mantaflow's scene script's dam break: a 1 m cube
/// tank walled on all six sides, a 0.25 x 0.5 x 1 m block of water against x-, 30 fps,
/// @a cells across; every other key at its default (particle level set on).
std::string peerTankJson(int cells, int frames);

/// The peer cases: the tank at 64, 128 and 256 cells across, and the frames each is timed over.
struct PeerCase {
    const char* name;
    int cells, frames;
};
inline constexpr PeerCase kPeerCases[] = {{"peer64", 64, 25}, {"peer128", 128, 10},
                                          {"peer256", 256, 5}};

} // namespace spindrift
