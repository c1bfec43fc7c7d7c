// SPDX-License-Identifier: Apache-2.0
/// @file Particles.h
/// @brief One storage for particles: level-set markers of both signs, spray, bubbles and foam.
///
/// Struct of arrays, kept sorted by (leaf, id) after each move so that the particles of one VDB
/// leaf (8^3 cells) are contiguous: leaf loops find them through `buckets`, and accessor caches
/// stay warm. Ids are persistent across frames, checkpoints and kind changes.
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace spindrift {

enum class ParticleKind : uint8_t {
    Negative = 0, ///< liquid-side marker (phi < 0)
    Positive = 1, ///< air-side marker (phi > 0)
    Spray = 2,    ///< removed negative: escaped liquid
    Bubble = 3,   ///< removed positive: escaped air
    Foam = 4,     ///< a bubble that reached the surface: floats on it until its lifetime ends
    Mist = 5,     ///< fine mist carried by the air simulation (SimState::mist)
};

inline bool isMarker(ParticleKind k) { return k == ParticleKind::Negative || k == ParticleKind::Positive; }
/// +1 for the air side (positive markers, bubbles), -1 for the liquid side.
inline float sideOf(ParticleKind k)
{
    return (k == ParticleKind::Positive || k == ParticleKind::Bubble) ? 1.0f : -1.0f;
}

struct ParticleSet {
    std::vector<openvdb::Vec3f> position; ///< world space (m)
    std::vector<openvdb::Vec3f> velocity; ///< m/s (spray and bubbles; zero for markers)
    std::vector<float> radius;            ///< m
    std::vector<int64_t> id;
    std::vector<ParticleKind> kind;
    std::vector<float> age;               ///< s since the particle became what it is (foam)
    int64_t nextId = 0;

    /// Contiguous range of the particles of one leaf, after sortByLeaf.
    struct Bucket {
        openvdb::Coord origin;
        size_t begin, end;
    };
    std::vector<Bucket> buckets;

    size_t size() const { return position.size(); }
    bool empty() const { return position.empty(); }
    size_t count(ParticleKind k) const;
    /// Bytes held by the arrays (capacity, not size) and the leaf buckets.
    size_t memoryBytes() const;

    void add(const openvdb::Vec3f& p, const openvdb::Vec3f& v, float r, ParticleKind k);
    /// Keep the particles whose @a keep flag is set (order preserved).
    void compact(const std::vector<uint8_t>& keep);
    /// Sort by (leaf of @a xform containing the particle, id) and rebuild the buckets.
    void sortByLeaf(const openvdb::math::Transform& xform);
    /// Append @a other (ids kept).
    void append(const ParticleSet& other);
    /// Move the particles of kind @a k to the end of @a to, ids and every attribute kept, the
    /// order of both preserved (one pass; neither set is re-sorted, so a set that changed has
    /// no buckets until its owner sorts it). Returns how many moved.
    size_t moveKindTo(ParticleKind k, ParticleSet& to);
};

} // namespace spindrift
