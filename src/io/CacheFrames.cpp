// SPDX-License-Identifier: Apache-2.0
#include "io/CacheFrames.h"

#include <spindrift/Scene.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>

namespace spindrift {

namespace fs = std::filesystem;

CacheFrames findFrames(const std::string& dir)
{
    std::map<std::string, std::vector<int>> byName;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string f = entry.path().filename().string();
        if (f.empty() || f[0] == '.' || f.size() < 10 || f.compare(f.size() - 4, 4, ".vdb") != 0)
            continue;
        const std::string stem = f.substr(0, f.size() - 4);
        const size_t dot = stem.rfind('.');
        if (dot == std::string::npos || dot == 0) continue;
        const std::string name = stem.substr(0, dot), digits = stem.substr(dot + 1);
        if (digits.size() < 4 || digits.size() > 9 ||
            !std::all_of(digits.begin(), digits.end(),
                         [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
            continue;
        const int frame = std::stoi(digits);
        if (frame < 1) continue;
        byName[name].push_back(frame);
    }
    CacheFrames best;
    for (auto& [name, frames] : byName) {
        // Spray of `spindrift spray` sits beside the frames as `<name>_spray`; it is drawn
        // with them (a scene may itself be called something_spray).
        const size_t n = name.size();
        if (n > 6 && name.compare(n - 6, 6, "_spray") == 0 && byName.count(name.substr(0, n - 6)))
            continue;
        if (frames.size() > best.frames.size()) best = {name, frames};
    }
    std::sort(best.frames.begin(), best.frames.end());
    return best;
}

CacheFrames framesInRange(const std::string& verb, const std::string& dir, int first, int last)
{
    if (!fs::is_directory(dir)) throw InputError(verb + ": cache folder " + dir + " does not exist");
    const CacheFrames cache = findFrames(dir);
    if (cache.frames.empty())
        throw InputError(verb + ": no frames in " + dir + " (expected <name>.0001.vdb, ...)");
    CacheFrames picked{cache.name, {}};
    for (int f : cache.frames)
        if ((first <= 0 || f >= first) && (last <= 0 || f <= last)) picked.frames.push_back(f);
    if (picked.frames.empty())
        throw InputError(verb + ": no frames in --frames " + std::to_string(first) + "-" +
                         std::to_string(last) + " (the cache has frames " +
                         std::to_string(cache.frames.front()) + ".." +
                         std::to_string(cache.frames.back()) + ")");
    return picked;
}

} // namespace spindrift
