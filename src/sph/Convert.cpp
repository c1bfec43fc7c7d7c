// SPDX-License-Identifier: Apache-2.0
/// @file Convert.cpp
/// @brief Dense spray becomes level-set liquid (Losasso et al. 2008 section V; method.md 4.8).
///
/// Converting cells: outside the liquid, W >= n_t in the cell and in its 26 neighbours (liquid
/// neighbours count as full), the set dilated by two cells. There phi takes the surface of the
/// particles' own density field, the level W = n_t / 2: for particles filling a half-space at the
/// target density that level lies on the half-space's boundary (the kernel is symmetric), so the
/// liquid gains the volume the particles stood for rather than the half cell a union of
/// r = dx/2 spheres adds around them. Near it W / n_t ~ 1/2 - d / (16 r / 15) (the kernel's
/// one-dimensional profile), so phi = (16 r / 15) (1/2 - W / n_t) dx is close to a distance;
/// reinitialisation makes it one. The new liquid's faces take the SPH-projected face velocities
/// (the paper's velocity from the particle kernel). Then particles are reclassified (spray in
/// the liquid becomes negative markers, positive markers in it become bubbles) and the
/// converting cells' band is reseeded with markers.
#include "sph/Sph.h"

#include "core/Boundary.h"
#include "levelset/ParticleLevelSet.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <atomic>

namespace spindrift::sph {

using namespace openvdb;

namespace {

BoolTree::Ptr denseCores(const SimState& s, const Scene& scene, const Settings& st)
{
    auto mask = std::make_shared<BoolTree>(false);
    tree::LeafManager<const FloatTree> leaves(s.sph.weight->tree());
    std::vector<BoolTree::LeafNodeType*> out(leaves.leafCount(), nullptr);
    const float nt = float(st.nTarget);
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
    tools::dilateActiveValues(*mask, 2, tools::NN_FACE, tools::IGNORE_TILES);

    // Leaves first (serially), then every converting cell's phi and faces in parallel.
    FloatTree& phi = s.surface->tree();
    Vec3fTree& vel = s.velocity->tree();
    for (auto it = mask->cbeginLeaf(); it; ++it) {
        phi.touchLeaf(it->origin());
        vel.touchLeaf(it->origin());
    }
    const double dx = s.voxelSize();
    const float slope = float(16.0 * st.radius / 15.0 * dx);
    const float nt = float(st.nTarget);
    std::atomic<size_t> cells{0};
    tree::LeafManager<const BoolTree> leaves(*mask);
    leaves.foreach([&](const BoolTree::LeafNodeType& leaf, size_t) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const FloatTree> w(s.sph.weight->tree());
        tree::ValueAccessor<const Vec3fTree> usph(s.sph.velocity->tree());
        FloatTree::LeafNodeType* phiLeaf = phi.probeLeaf(leaf.origin());
        Vec3fTree::LeafNodeType* velLeaf = vel.probeLeaf(leaf.origin());
        size_t changed = 0;
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            if (!s.inDomain(c) || fb.isSolidCell(c) || fb.isLiquid(c)) continue;
            const float value = slope * (0.5f - w.getValue(c) / nt);
            if (value < phiLeaf->getValue(it.pos())) {
                phiLeaf->setValueOn(it.pos(), value);
                ++changed;
            }
            Vec3f u = velLeaf->getValue(it.pos());
            if (usph.isValueOn(c)) u = usph.getValue(c);
            velLeaf->setValueOn(it.pos(), u);
        }
        cells += changed;
    });
    result.cells = cells;
    if (result.cells == 0) return result;
    const CoordBBox domain = s.cellBox();
    reinitialize(*s.surface, &domain);

    // Reclassify: spray now in the liquid is liquid; positive markers in it are bubbles.
    ParticleSet& p = s.particles;
    const PlsSettings pls = PlsSettings::fromScene(scene);
    const float rMin = float(pls.radiusMin * dx), rMax = float(pls.radiusMax * dx);
    std::atomic<size_t> converted{0};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size(), 1024), [&](const auto& r) {
        auto acc = s.surface->getConstAccessor();
        for (size_t i = r.begin(); i != r.end(); ++i) {
            if (p.kind[i] != ParticleKind::Spray && p.kind[i] != ParticleKind::Positive) continue;
            const float d = tools::BoxSampler::sample(acc, s.xform->worldToIndex(Vec3d(p.position[i])));
            if (d >= 0) continue;
            if (p.kind[i] == ParticleKind::Spray) {
                p.kind[i] = ParticleKind::Negative;
                p.velocity[i] = Vec3f(0.0f);
                p.radius[i] = std::clamp(-d, rMin, rMax);
                ++converted;
            } else if (pls.removal) {
                p.kind[i] = ParticleKind::Bubble;
            }
        }
    });
    result.particles = converted;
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
