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

} // namespace spindrift
