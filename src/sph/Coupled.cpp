// SPDX-License-Identifier: Apache-2.0
/// @file Coupled.cpp
/// @brief Two-way coupling (Losasso et al. 2008 section V; method.md 3.4, 5.4): one Poisson
/// solve over the liquid's cells and the SPH cells together.
///
/// Liquid cells count as full (W = n_t, so beta = 1 and the slip next to the liquid is 1) and
/// are made divergence free (with volume control's target); SPH cells outside the liquid take
/// their divergence target (CellRules). Faces touching the liquid keep the grid velocity u*;
/// faces between air cells carry the particles' u bar. Ghost-fluid theta applies only between a
/// liquid cell and a p = 0 air cell; a face between a liquid and an SPH cell is an ordinary
/// stencil with the mean of their betas. The gradient updates the grid's faces that touch the
/// liquid and the SPH faces; the gather takes the SPH faces back to the particles.
///
/// Deviation from method.md 5.5: the extrapolation does not hold the air faces the particles
/// support at the spray's velocity. The liquid gets the spray's momentum through this solve's
/// pressure and, at reincorporation, as an impulse; holding those faces would hand it over a
/// second time through the next advection (a blob thrown into a pool then gave the liquid
/// 1.5 times its momentum, measured; without it the sum stays within 4 %).
#include "sph/CellRules.h"

#include "core/Poisson.h"
#include "levelset/VolumeControl.h"

#include <openvdb/tools/Prune.h>

#include <chrono>

namespace spindrift::sph {

using namespace openvdb;

void fillLiquid(SimState& s, const Scene& scene)
{
    const float nt = float(scene.spray.targetParticlesPerCell);
    tree::LeafManager<FloatTree> leaves(s.sph.weight->tree());
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        FluidBoundary fb(s, scene);
        for (auto it = leaf.beginValueOn(); it; ++it)
            if (fb.isLiquid(it.getCoord())) it.setValue(nt);
    });
}

/// Faces touching the liquid enter the solve with the grid's u*, so their "before" for the
/// particles' FLIP change is u* too: a particle beside the liquid then takes the solve's push
/// (u_new - u*) and keeps its own momentum, which reincorporation hands to the liquid, instead
/// of being set to the liquid's velocity (u_new - u bar), which destroyed about half of a blob's
/// momentum on impact.
void keepGridVelocityAtLiquidFaces(SimState& s, const Scene& scene)
{
    tree::LeafManager<Vec3fTree> leaves(s.sph.rasterised->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        FluidBoundary fb(s, scene);
        tree::ValueAccessor<const Vec3fTree> grid(s.velocity->tree());
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                if (fb.isLiquid(lo) || fb.isLiquid(hi)) u[a] = grid.getValue(hi)[a];
            }
            it.setValue(u);
        }
    });
}

void solveCoupled(SimState& s, const Scene& scene, const Settings& st, double dt,
                  SubstepDiagnostics& diag, MultigridStorage* storage)
{
    keepGridVelocityAtLiquidFaces(s, scene);
    s.sph.velocity = s.sph.rasterised->deepCopy();
    s.sph.velocity->setName("sph_velocity");
    BoolTree::Ptr liquid = liquidUnknowns(s, scene);
    BoolTree::Ptr spray = unknownCells(s, scene, st);
    s.sph.unknowns = spray->activeVoxelCount();
    s.sph.iterations = 0;
    BoolTree::Ptr all = std::make_shared<BoolTree>(*liquid);
    all->topologyUnion(*spray);
    const Index64 n = all->activeVoxelCount();

    s.pressure = FloatGrid::create(0.0f);
    s.pressure->setTransform(s.xform->copy());
    s.pressure->setName("pressure");
    s.sph.pressure = s.pressure;
    if (n == 0) return;

    Int32Tree::Ptr index = tools::poisson::createIndexTree(*all);
    PoissonMatrix A{Index32(n)};
    PoissonVector b{Index32(n), 0.0};
    std::vector<uint8_t> dirichlet(n, 0);
    const double volumeRate = volumeControlDivergence(s, scene.liquid.volumeControl, dt);
    diag.volumeDivergence = volumeRate;
    const double dx = s.voxelSize();

    struct Faces {
        CellRules cells;
        tree::ValueAccessor<const Vec3fTree> ubar, grid;
        tree::ValueAccessor<const Int32Tree> idx;
        double volumeRate, dx;
        FaceTerm face(const Coord& c, const Coord& nb, const Coord& fv, int a)
        {
            FluidBoundary& fb = cells.fb;
            if (fb.isSolidFace(fv, a)) return {FaceTerm::Neumann, 0.0, fb.solidVelocity(fv, a)};
            const bool liqC = fb.isLiquid(c), liqN = fb.isLiquid(nb);
            const double u = (liqC || liqN) ? grid.getValue(fv)[a] : ubar.getValue(fv)[a];
            const bool sprayN = !liqN && idx.isValueOn(nb);
            if (liqC) {
                if (liqN) return {FaceTerm::Unknown, 1.0, u};
                if (sprayN) return {FaceTerm::Unknown, 0.5 * (1.0 + cells.beta(nb)), u};
                if (fb.isOpenOutside(nb)) return {FaceTerm::Dirichlet, 1.0, u};
                return {FaceTerm::Dirichlet, 1.0 / ghostTheta(fb.phi(c), fb.phi(nb)), u};
            }
            const double bc = cells.beta(c);
            if (liqN) return {FaceTerm::Unknown, 0.5 * (bc + 1.0), u};
            if (sprayN) return {FaceTerm::Unknown, 0.5 * (bc + cells.beta(nb)), u};
            return {FaceTerm::Dirichlet, bc, u};
        }
        double rhs(const Coord& c, double flux)
        {
            if (cells.fb.isLiquid(c)) return volumeRate * dx - flux;
            return cells.rhs(c, flux);
        }
    };
    assemblePoisson(*index, A, b, dirichlet, [&] {
        return Faces{CellRules(s, scene, st, s.time),
                     tree::ValueAccessor<const Vec3fTree>(s.sph.rasterised->tree()),
                     tree::ValueAccessor<const Vec3fTree>(s.velocity->tree()),
                     tree::ValueAccessor<const Int32Tree>(*index), volumeRate, dx};
    });
    fixNeumannBodies(A, b, dirichlet);
    PoissonVector q(Index32(n), 0.0);
    const auto t0 = std::chrono::steady_clock::now();
    const math::pcg::State res = solvePoisson(A, b, q, scene.solver, *index,
                                               &diag.pressureSetupSeconds, storage);
    diag.pressureSolveSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    diag.pressureUnknowns = n;
    diag.pressureIterations = res.iterations;
    diag.pressureResidual = res.relativeError;
    diag.pressureConverged = res.success;
    s.sph.iterations = res.iterations;
    if (!q.isFinite())
        throw SimulationError("the coupled pressure solve produced NaN (" + std::to_string(n) +
                              " cells)");

    // The face coefficient between two cells, as assembled (0: not a pressure face).
    auto coefficient = [&](CellRules& cells, tree::ValueAccessor<const Int32Tree>& idx,
                           const Coord& lo, const Coord& hi, double& qLo, double& qHi) {
        FluidBoundary& fb = cells.fb;
        const bool liqLo = fb.isLiquid(lo), liqHi = fb.isLiquid(hi);
        const bool onLo = idx.isValueOn(lo), onHi = idx.isValueOn(hi);
        if (!onLo && !onHi) return 0.0;
        qLo = onLo ? q[Index32(idx.getValue(lo))] : 0.0;
        qHi = onHi ? q[Index32(idx.getValue(hi))] : 0.0;
        const double bLo = liqLo ? 1.0 : cells.beta(lo), bHi = liqHi ? 1.0 : cells.beta(hi);
        if (onLo && onHi) return 0.5 * (bLo + bHi);
        if (liqLo || liqHi) {
            const Coord& air = liqLo ? hi : lo;
            if (fb.isOpenOutside(air)) return 1.0;
            return 1.0 / (liqLo ? ghostTheta(fb.phi(lo), fb.phi(hi)) : ghostTheta(fb.phi(hi), fb.phi(lo)));
        }
        return onLo ? bLo : bHi;
    };

    // The grid's faces that touch the liquid.
    tree::LeafManager<Vec3fTree> gridLeaves(s.velocity->tree());
    gridLeaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        CellRules cells(s, scene, st, s.time);
        tree::ValueAccessor<const Int32Tree> idx(*index);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                if (!cells.fb.isLiquid(lo) && !cells.fb.isLiquid(hi)) continue;
                if (cells.fb.isSolidFace(hi, a)) {
                    u[a] = cells.fb.solidVelocity(hi, a);
                    continue;
                }
                double qLo = 0, qHi = 0;
                const double c = coefficient(cells, idx, lo, hi, qLo, qHi);
                u[a] -= float(c * (qHi - qLo));
            }
            it.setValue(u);
        }
    });
    // The SPH faces: those touching the liquid take the projected grid velocity.
    tree::LeafManager<Vec3fTree> sphLeaves(s.sph.velocity->tree());
    sphLeaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        CellRules cells(s, scene, st, s.time);
        tree::ValueAccessor<const Int32Tree> idx(*index);
        tree::ValueAccessor<const Vec3fTree> grid(s.velocity->tree());
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                if (cells.fb.isSolidFace(hi, a)) {
                    u[a] = cells.fb.solidVelocity(hi, a);
                } else if (cells.fb.isLiquid(lo) || cells.fb.isLiquid(hi)) {
                    u[a] = grid.getValue(hi)[a];
                } else {
                    double qLo = 0, qHi = 0;
                    const double c = coefficient(cells, idx, lo, hi, qLo, qHi);
                    u[a] -= float(c * (qHi - qLo));
                }
            }
            it.setValue(u);
        }
    });

    // Pressure in Pascal over liquid and spray cells.
    s.pressure->setTree(pressureInPascal(q, *index, scene.physics.density, dx, dt));
}

} // namespace spindrift::sph
