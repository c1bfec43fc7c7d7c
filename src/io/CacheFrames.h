// SPDX-License-Identifier: Apache-2.0
/// @file CacheFrames.h
/// @brief The frames a cache folder holds: `<name>.<FFFF>.vdb` files, found by name.
#pragma once

#include <string>
#include <vector>

namespace spindrift {

struct CacheFrames {
    std::string name;
    std::vector<int> frames;  ///< ascending
};

/// `<name>.<FFFF>.vdb` files of @a dir (4 or more digits, frame >= 1), grouped by name; the
/// name with most frames wins. The post-processed spray `<name>_spray.*` beside a cache's
/// `<name>.*` and the checkpoint are not frames of a cache.
CacheFrames findFrames(const std::string& dir);

/// The frames of the cache in @a dir within [@a first, @a last] (0: from the first / to the
/// last). InputError starting "@a verb: " for a missing folder, no frames or none in the range.
CacheFrames framesInRange(const std::string& verb, const std::string& dir, int first, int last);

} // namespace spindrift
