// SPDX-License-Identifier: Apache-2.0
/// @file CellRules.h
/// @brief The SPH solve's per-cell rules (which cells are unknowns, their beta and divergence
/// target), shared by the SPH-only solve (Solve.cpp) and the two-way coupled one (Coupled.cpp).
#pragma once

#include "sph/Sph.h"

#include "core/Boundary.h"

#include <openvdb/tree/LeafManager.h>

#include <cmath>

namespace spindrift::sph {

using namespace openvdb;

/// Per-thread view of the cell quantities the solve needs.
struct CellRules {
    const SimState& s;
    const Settings& st;
    FluidBoundary fb;
    tree::ValueAccessor<const FloatTree> w;
    tree::ValueAccessor<const Vec3fTree> phi;
    std::function<double(const Vec3d&)> target;

    CellRules(const SimState& s_, const Scene& scene, const Settings& st_, double time)
        : s(s_), st(st_), fb(s_, scene), w(s_.sph.weight->tree()), phi(s_.sph.faceWeight->tree()),
          target(st_.target->sampler(time))
    {
    }

    bool supported(const Coord& c, const Coord& nb, const Coord& faceVoxel, int a)
    {
        return fb.isSolidFace(faceVoxel, a) || fb.isLiquid(nb) || phi.getValue(faceVoxel)[a] > 0;
    }
    bool isUnknown(const Coord& c)
    {
        if (!s.inDomain(c) || fb.isSolidCell(c) || fb.isLiquid(c)) return false;
        if (!(w.getValue(c) > st.nBallistic)) return false;
        for (int a = 0; a < 3; ++a)
            for (int side = -1; side <= 1; side += 2) {
                Coord nb = c;
                nb[a] += side;
                if (!supported(c, nb, side < 0 ? c : nb, a)) return false;
            }
        return true;
    }
    double beta(const Coord& c)
    {
        if (!st.variableDensity) return 1.0;
        // Unknowns have W > n_b; the floor keeps beta bounded when the ballistic fraction is 0.
        return st.nTarget / std::max(double(w.getValue(c)), 0.05 * st.nTarget);
    }
    /// m (D dx - flux): the row's right-hand side for the divergence target (see file comment).
    double rhs(const Coord& c, double flux)
    {
        const double W = w.getValue(c);
        if (st.densityTargeting) {
            const double goal = st.nTarget * target(s.xform->indexToWorld(c));
            double D = W > 0 ? std::log(W / goal) / st.dtau : 0.0;
            if (st.expansionOnly) D = std::max(D, 0.0);
            return D * s.voxelSize() - flux;
        }
        const double nn = std::max(0.0, W - st.nBallistic) / (st.nTarget - st.nBallistic);
        const double m = std::min(1.0, nn);
        const double D = st.expansion * std::max(0.0, nn - 1.0);
        return m * (D * s.voxelSize() - flux);
    }
};

inline BoolTree::Ptr unknownCells(const SimState& s, const Scene& scene, const Settings& st)
{
    auto mask = std::make_shared<BoolTree>(false);
    tree::LeafManager<const FloatTree> leaves(s.sph.weight->tree());
    std::vector<BoolTree::LeafNodeType*> out(leaves.leafCount(), nullptr);
    leaves.foreach([&](const FloatTree::LeafNodeType& leaf, size_t n) {
        CellRules rules(s, scene, st, s.time);
        BoolTree::LeafNodeType* m = nullptr;
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            if (!rules.isUnknown(it.getCoord())) continue;
            if (!m) m = new BoolTree::LeafNodeType(leaf.origin(), false);
            m->setValueOn(it.pos(), true);
        }
        out[n] = m;
    });
    for (auto* m : out)
        if (m) mask->addLeaf(m);
    return mask;
}


} // namespace spindrift::sph
