// SPDX-License-Identifier: Apache-2.0
/// @file Weights.cpp
/// @brief Kernel weights (method.md 3.1-3.3): each particle normalised separately over cell
/// centres (C_p) and over the faces of all axes (F_p), so it deposits exactly 1 on each; W
/// counts particles per cell. Faces get Phi = sum F_p k and u bar = sum F_p k v / Phi.
///
/// At walls the kernel's share that falls on cells beyond the wall is given to their mirror
/// images inside (the wall as a mirror of the particles next to it, method.md 3.2's stand-in done
/// exactly): a particle resting on the floor then counts fully, and a column at its target
/// density is at its target down to the floor, instead of reading half-empty there and
/// compacting under gravity.
#include "sph/Sph.h"

#include "core/Fields.h"

#include <openvdb/tree/LeafManager.h>
#include <openvdb/tree/LeafNode.h>

#include <algorithm>

namespace spindrift::sph {

using namespace openvdb;

namespace {

using FloatLeaf = FloatTree::LeafNodeType;
using VecLeaf = Vec3fTree::LeafNodeType;

template<typename GridT>
typename GridT::Ptr emptyGrid(const SimState& s, const char* name,
                              const typename GridT::ValueType& background)
{
    typename GridT::Ptr g = GridT::create(background);
    g->setTransform(s.xform->copy());
    g->setName(name);
    return g;
}

template<typename TreeT>
void addLeaves(TreeT& tree, std::vector<typename TreeT::LeafNodeType*>& leaves)
{
    for (auto* leaf : leaves) {
        if (!leaf) continue;
        if (leaf->isEmpty()) delete leaf;
        else tree.addLeaf(leaf);
    }
}

/// The cell that receives the weight meant for @a c: its mirror image across any wall it lies
/// beyond (cell -1 - i below the low side, 2n - 1 - i above the high side).
Coord mirrored(const Settings& st, Coord c)
{
    for (int a = 0; a < 3; ++a) {
        if (c[a] < 0 && st.wall[2 * a]) c[a] = -1 - c[a];
        else if (c[a] >= st.cells[a] && st.wall[2 * a + 1]) c[a] = 2 * st.cells[a] - 1 - c[a];
    }
    return c;
}

} // namespace

void computeWeights(SimState& s, const Settings& st, Workspace& ws)
{
    const ParticleSet& p = s.spray;
    const Kernel K(st.radius);
    ws.view = makeView(p, *s.xform);
    ws.plan = planLeaves(p, ws.view);
    ws.cellNorm.assign(p.size(), 0.0f);
    ws.faceNorm.assign(p.size(), 0.0f);
    tbb::parallel_for(size_t(0), p.size(), [&](size_t i) {
        if (!ws.view.active[i]) return;
        const Vec3f& x = ws.view.xi[i];
        double cells = 0, faces = 0;
        forCells(K, x, [&](const Coord&, float w) { cells += w; });
        for (int a = 0; a < 3; ++a) forFaces(K, x, a, [&](const Coord&, float w) { faces += w; });
        ws.cellNorm[i] = cells > 0 ? float(1.0 / cells) : 0.0f;
        ws.faceNorm[i] = faces > 0 ? float(1.0 / faces) : 0.0f;
    });

    // One deposit pass per output leaf: W on cells; Phi, the momentum sum F k v (and, for the
    // variance-gated PIC, F k v^2) on faces. `rasterise` divides by Phi.
    const size_t nLeaves = ws.plan.origins.size();
    const bool spread = st.picSpread > 0;
    std::vector<FloatLeaf*> wLeaves(nLeaves, nullptr);
    std::vector<VecLeaf*> fLeaves(nLeaves, nullptr), mLeaves(nLeaves, nullptr),
        sLeaves(nLeaves, nullptr);
    const float reach = K.r + 0.5f;
    forEachPlannedLeaf(p, ws.view, ws.plan, reach, [&](size_t k, const Coord& o, auto&& visit) {
        auto* w = new FloatLeaf(o, 0.0f);
        auto* f = new VecLeaf(o, Vec3f(0.0f));
        auto* m = new VecLeaf(o, Vec3f(0.0f));
        VecLeaf* m2 = spread ? new VecLeaf(o, Vec3f(0.0f)) : nullptr;
        const CoordBBox box(o, o.offsetBy(kLeafDim - 1));
        visit([&](size_t i) {
            const Vec3f& x = ws.view.xi[i];
            const Vec3f& v = p.velocity[i];
            const float C = ws.cellNorm[i], F = ws.faceNorm[i];
            forCells(K, x, [&](const Coord& cell, float kw) {
                const Coord c = mirrored(st, cell);
                if (!box.isInside(c)) return;
                const Index n = FloatLeaf::coordToOffset(c);
                w->setValueOn(n, w->getValue(n) + C * kw);
            });
            for (int a = 0; a < 3; ++a)
                forFaces(
                    K, x, a,
                    [&](const Coord& c, float kw) {
                        const Index n = VecLeaf::coordToOffset(c);
                        const float fk = F * kw;
                        Vec3f phi = f->getValue(n), mom = m->getValue(n);
                        phi[a] += fk;
                        mom[a] += fk * v[a];
                        f->setValueOn(n, phi);
                        m->setValueOn(n, mom);
                        if (m2) {
                            Vec3f sq = m2->getValue(n);
                            sq[a] += fk * v[a] * v[a];
                            m2->setValueOn(n, sq);
                        }
                    },
                    &box);
        });
        wLeaves[k] = w;
        fLeaves[k] = f;
        mLeaves[k] = m;
        sLeaves[k] = m2;
    });
    s.sph.weight = emptyGrid<FloatGrid>(s, "sph_weight", 0.0f);
    s.sph.faceWeight = emptyGrid<Vec3fGrid>(s, "sph_face_weight", Vec3f(0.0f));
    s.sph.faceWeight->setGridClass(GRID_STAGGERED);
    s.sph.rasterised = emptyGrid<Vec3fGrid>(s, "sph_rasterised", Vec3f(0.0f));
    s.sph.rasterised->setGridClass(GRID_STAGGERED);
    addLeaves(s.sph.weight->tree(), wLeaves);
    addLeaves(s.sph.faceWeight->tree(), fLeaves);
    addLeaves(s.sph.rasterised->tree(), mLeaves);
    s.sph.spread.reset();
    if (spread) {
        s.sph.spread = emptyGrid<Vec3fGrid>(s, "sph_spread", Vec3f(0.0f));
        addLeaves(s.sph.spread->tree(), sLeaves);
    }
}

void rasterise(SimState& s, const Settings& st, Workspace& ws)
{
    // u bar = sum F k v / Phi; the variance sum F k v^2 / Phi - u bar^2 beside it.
    tree::LeafManager<Vec3fTree> leaves(s.sph.rasterised->tree());
    const Vec3fTree& phiTree = s.sph.faceWeight->tree();
    Vec3fTree* spreadTree = s.sph.spread ? &s.sph.spread->tree() : nullptr;
    leaves.foreach([&](VecLeaf& u, size_t) {
        const VecLeaf* phi = phiTree.probeConstLeaf(u.origin());
        VecLeaf* sq = spreadTree ? spreadTree->probeLeaf(u.origin()) : nullptr;
        for (auto it = u.beginValueOn(); it; ++it) {
            const Vec3f w = phi ? phi->getValue(it.pos()) : Vec3f(0.0f);
            Vec3f m = *it, m2 = sq ? sq->getValue(it.pos()) : Vec3f(0.0f);
            for (int a = 0; a < 3; ++a) {
                m[a] = w[a] > 0 ? m[a] / w[a] : 0.0f;
                m2[a] = w[a] > 0 ? std::max(0.0f, m2[a] / w[a] - m[a] * m[a]) : 0.0f;
            }
            it.setValue(m);
            if (sq) sq->setValueOnly(it.pos(), m2);
        }
    });
    (void)st;
    (void)ws;
}

} // namespace spindrift::sph
