// SPDX-License-Identifier: Apache-2.0
/// @file AirProjection.cpp
/// @brief projectAirBand: the air band's Poisson problem, built and solved as the liquid's.
#include "core/AirProjection.h"

#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/Poisson.h"

#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <memory>
#include <vector>

namespace spindrift {

using namespace openvdb;

namespace {

/// Air cells within @a band of the liquid whose six faces are all in the velocity band: the
/// unknowns. Cells of the velocity band only (it is what the next advection reads).
BoolTree::Ptr airUnknowns(const SimState& s, const Scene& scene, float band)
{
    const Vec3fTree& vel = s.velocity->tree();
    tree::LeafManager<const Vec3fTree> leaves(vel);
    std::vector<BoolTree::LeafNodeType*> out(leaves.leafCount(), nullptr);
    leaves.foreach([&](const Vec3fTree::LeafNodeType& leaf, size_t n) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const Vec3fTree> v(vel);
        auto mask = std::make_unique<BoolTree::LeafNodeType>(leaf.origin(), false);
        bool any = false;
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            if (!s.inDomain(c) || fb.isLiquid(c) || fb.isSolidCell(c) || !(fb.phi(c) < band))
                continue;
            if (!v.isValueOn(c.offsetBy(1, 0, 0)) || !v.isValueOn(c.offsetBy(0, 1, 0)) ||
                !v.isValueOn(c.offsetBy(0, 0, 1)))
                continue;
            mask->setValueOn(it.pos());
            any = true;
        }
        if (any) out[n] = mask.release();
    });
    auto mask = std::make_shared<BoolTree>(false);
    for (auto* leaf : out)
        if (leaf) mask->addLeaf(leaf);
    return mask;
}

/// Faces of an air unknown: liquid cells' and solid faces are held (Neumann), air unknowns
/// join, anything else (the band's edge, an open side) is zero potential.
struct AirFaces {
    FluidBoundary fb;
    tree::ValueAccessor<const BoolTree> unknown;
    tree::ValueAccessor<const Vec3fTree> vel;
    FaceTerm face(const Coord&, const Coord& nb, const Coord& faceVoxel, int a)
    {
        const double u = vel.getValue(faceVoxel)[a];
        if (fb.isSolidFace(faceVoxel, a) || fb.isLiquid(nb)) return {FaceTerm::Neumann, 0, u};
        if (unknown.isValueOn(nb)) return {FaceTerm::Unknown, 1.0, u};
        return {FaceTerm::Dirichlet, 1.0, u};
    }
    double rhs(const Coord&, double flux) const { return -flux; }
};

} // namespace

size_t projectAirBand(SimState& s, const Scene& scene, int bandCells, MultigridStorage* storage)
{
    BoolTree::Ptr air = airUnknowns(s, scene, float(bandCells * s.voxelSize()));
    const Index64 n = air->activeVoxelCount();
    if (n == 0) return 0;
    Int32Tree::Ptr index = tools::poisson::createIndexTree(*air);
    PoissonMatrix A{Index32(n)};
    PoissonVector b{Index32(n), 0.0};
    std::vector<uint8_t> dirichlet(n, 0);
    assemblePoisson(*index, A, b, dirichlet, [&] {
        return AirFaces{FluidBoundary(s, scene), tree::ValueAccessor<const BoolTree>(*air),
                        tree::ValueAccessor<const Vec3fTree>(s.velocity->tree())};
    });
    fixNeumannBodies(A, b, dirichlet);
    PoissonVector q{Index32(n), 0.0};
    solvePoisson(A, b, q, scene.solver, *index, nullptr, storage);

    // u_f -= q_hi - q_lo on every face with an unknown on one side and no liquid or solid.
    tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const Int32Tree> idx(*index);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            bool changed = false;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                const bool inLo = idx.isValueOn(lo), inHi = idx.isValueOn(hi);
                if (!inLo && !inHi) continue;
                if (fb.isSolidFace(hi, a) || fb.isLiquid(lo) || fb.isLiquid(hi)) continue;
                const double qLo = inLo ? q[Index32(idx.getValue(lo))] : 0.0;
                const double qHi = inHi ? q[Index32(idx.getValue(hi))] : 0.0;
                u[a] -= float(qHi - qLo);
                changed = true;
            }
            if (changed) it.setValue(u);
        }
    });
    return size_t(n);
}

double maxLiquidFaceVelocity(const SimState& s)
{
    tree::LeafManager<const Vec3fTree> leaves(s.velocity->tree());
    return tbb::parallel_reduce(
        leaves.leafRange(), 0.0,
        [&](const auto& range, double m) {
            tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
            const float near = float(s.voxelSize());
            for (auto leaf = range.begin(); leaf; ++leaf)
                for (auto it = leaf->cbeginValueOn(); it; ++it) {
                    const Coord hi = it.getCoord();
                    const bool wetHi = phi.getValue(hi) < near;
                    for (int a = 0; a < 3; ++a) {
                        Coord lo = hi;
                        lo[a] -= 1;
                        if (wetHi || phi.getValue(lo) < near) m = std::max(m, double(std::abs((*it)[a])));
                    }
                }
            return m;
        },
        [](double a, double b) { return std::max(a, b); });
}

} // namespace spindrift
