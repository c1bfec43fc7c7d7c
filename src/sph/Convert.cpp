// SPDX-License-Identifier: Apache-2.0
/// @file Convert.cpp
/// @brief Dense spray becomes level-set liquid (Losasso et al. 2008 section V; method.md 4.8).
///
/// Converting cells: outside the liquid, W >= 0.9 n_t (the target, up to the kernel sum's noise)
/// in the cell and in its 26 neighbours (liquid neighbours count as full), the set dilated by three
/// cells in the 26-neighbour metric (method.md's two face-neighbour cells leave a box's corners
/// out and end the field on the spray's last cell, which pulled its surface 0.4 cells in). There phi takes the surface of the
/// particles' own density field, the level W = n_t / 2: for particles filling a half-space at the
/// target density that level lies on the half-space's boundary (the kernel is symmetric), so the
/// liquid gains the volume the particles stood for rather than the half cell a union of
/// r = dx/2 spheres adds around them. Near it W / n_t ~ 1/2 - d / (16 r / 15) (the kernel's
/// one-dimensional profile), so phi = (16 r / 15) (1/2 - W / n_t) dx is close to a distance;
/// OpenVDB's levelSetRebuild makes it one, and csgUnion joins it to the liquid. The new liquid's faces take the SPH-projected face velocities
/// (the paper's velocity from the particle kernel). Then particles are reclassified (spray in
/// the liquid becomes negative markers, positive markers in it become bubbles) and the
/// converting cells' band is reseeded with markers.
#include "sph/Sph.h"

#include "core/Boundary.h"
#include "levelset/ParticleLevelSet.h"
#include "levelset/VolumeControl.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <atomic>


namespace spindrift::sph {

using namespace openvdb;

namespace {

constexpr double kDenseFraction = 0.9;

BoolTree::Ptr denseCores(const SimState& s, const Scene& scene, const Settings& st)
{
    auto mask = std::make_shared<BoolTree>(false);
    tree::LeafManager<const FloatTree> leaves(s.sph.weight->tree());
    std::vector<BoolTree::LeafNodeType*> out(leaves.leafCount(), nullptr);
    // "At the target" up to the kernel sum's noise once particles have moved (a few per cent).
    const float nt = float(kDenseFraction * st.nTarget);
    leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const FloatTree> w(s.sph.weight->tree());
        BoolTree::LeafNodeType* m = nullptr;
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            if (*it < nt || !s.inDomain(c) || fb.isSolidCell(c) || fb.isLiquid(c)) continue;
            bool dense = true;
            for (int i = -1; i <= 1 && dense; ++i)
                for (int j = -1; j <= 1 && dense; ++j)
                    for (int k = -1; k <= 1 && dense; ++k) {
                        const Coord b = c.offsetBy(i, j, k);
                        dense = w.getValue(b) >= nt || fb.isLiquid(b) || fb.isSolidCell(b);
                    }
            if (!dense) continue;
            if (!m) m = new BoolTree::LeafNodeType(leaf.origin(), false);
            m->setValueOn(it.pos(), true);
        }
        out[n] = m;
    });
    for (auto* m : out)
        if (m) mask->addLeaf(m);
    return mask;
}

} // namespace

Conversion convertDense(SimState& s, const Scene& scene, const Settings& st)
{
    Conversion result;
    if (!s.sph.weight || !s.sph.velocity) return result;
    BoolTree::Ptr mask = denseCores(s, scene, st);
    if (mask->empty()) return result;
    tools::dilateActiveValues(*mask, 3, tools::NN_FACE_EDGE_VERTEX, tools::IGNORE_TILES);

    // The spray's own level set over the converting cells (positive beyond them), made a
    // distance field by OpenVDB's rebuild, then unioned with the liquid.
    const double dx = s.voxelSize();
    const float slope = float(16.0 * st.radius / 15.0 * dx);
    const float nt = float(st.nTarget);
    FloatGrid::Ptr spray = FloatGrid::create(float(3 * dx));
    spray->setTransform(s.xform->copy());
    spray->setGridClass(GRID_LEVEL_SET);
    spray->tree().topologyUnion(*mask);
    std::atomic<size_t> cells{0};
    tree::LeafManager<FloatTree> leaves(spray->tree());
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const FloatTree> w(s.sph.weight->tree());
        size_t inside = 0;
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            float value = slope * (0.5f - w.getValue(c) / nt);
            if (!s.inDomain(c) || fb.isSolidCell(c)) value = std::max(value, float(dx));
            it.setValue(std::min(value, float(3 * dx)));
            if (value < 0) ++inside;
        }
        cells += inside;
    });
    result.cells = cells;
    if (result.cells == 0) return result;
    FloatGrid::Ptr blob = tools::levelSetRebuild(*spray, 0.0f, 3.0f, 3.0f);
    // The new liquid's faces take the SPH-projected face velocities.
    Vec3fTree& vel = s.velocity->tree();
    {
        std::vector<std::pair<Coord, Vec3f>> set;
        tree::ValueAccessor<const Vec3fTree> usph(s.sph.velocity->tree());
        for (auto it = blob->tree().cbeginValueOn(); it; ++it)
            if (*it < 0 && usph.isValueOn(it.getCoord()) && s.inDomain(it.getCoord()))
                set.emplace_back(it.getCoord(), usph.getValue(it.getCoord()));
        tree::ValueAccessor<Vec3fTree> acc(vel);
        for (const auto& [c, u] : set) acc.setValue(c, u);
    }
    tools::csgUnion(*s.surface, *blob);
    const CoordBBox domain = s.cellBox();
    const FloatTree* solid = s.collider ? &s.collider->tree() : nullptr;
    reinitialize(*s.surface, &domain, solid);

    // Reclassify: spray now in the liquid becomes negative markers (it joins the markers' set);
    // positive markers in it become bubbles.
    ParticleSet& p = s.particles;
    const PlsSettings pls = PlsSettings::fromScene(scene);
    const float rMin = float(pls.radiusMin * dx), rMax = float(pls.radiusMax * dx);
    auto reclassify = [&](ParticleSet& set) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, set.size(), 1024), [&](const auto& r) {
            auto acc = s.surface->getConstAccessor();
            for (size_t i = r.begin(); i != r.end(); ++i) {
                if (set.kind[i] != ParticleKind::Spray && set.kind[i] != ParticleKind::Positive)
                    continue;
                const float d =
                    tools::BoxSampler::sample(acc, s.xform->worldToIndex(Vec3d(set.position[i])));
                if (d >= 0) continue;
                if (set.kind[i] == ParticleKind::Spray) {
                    set.kind[i] = ParticleKind::Negative;
                    set.velocity[i] = Vec3f(0.0f);
                    set.radius[i] = std::clamp(-d, rMin, rMax);
                } else if (pls.removal) {
                    set.kind[i] = ParticleKind::Bubble;
                }
            }
        });
    };
    reclassify(s.spray);
    reclassify(p);
    const size_t converted = s.spray.moveKindTo(ParticleKind::Negative, p);
    if (converted) s.spray.sortByLeaf(*s.xform);
    result.particles = converted;
    bookSprayExchange(s, scene, double(converted));
    if (scene.pls.enabled) {
        BoolTree band(*mask);
        tools::dilateActiveValues(band, 2, tools::NN_FACE, tools::IGNORE_TILES);
        CoordBBox box;
        band.evalActiveVoxelBoundingBox(box);
        box.intersect(domain);
        seedMarkers(*s.surface, box, p, pls, uint64_t(std::llround(s.time * 1e6)) + 1,
                    s.collider.get());
        adjustRadii(*s.surface, p, pls);
    }
    p.sortByLeaf(*s.xform);
    return result;
}

} // namespace spindrift::sph
