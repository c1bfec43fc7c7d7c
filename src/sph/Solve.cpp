// SPDX-License-Identifier: Apache-2.0
/// @file Solve.cpp
/// @brief The SPH pressure solve (method.md 3.5-3.9) with the liquid's builder and CG.
///
/// Unknowns: domain cells outside the liquid and solids whose faces all have particle support
/// (or are Neumann) and whose weight exceeds the ballistic threshold n_b; every other cell is
/// p = 0 and its particles fly ballistically. Each unknown cell asks for the divergence
///   default:           m (D - div u) with n~ = (W - n_b)/(n_t - n_b), m = min(1, n~) (partly
///                      incompressible between ballistic and target density) and
///                      D = kappa max(0, n~ - 1): with spray.divergence_expansion = kappa > 0
///                      over-dense cells expand back toward the target (the code's pure-SPH
///                      scenes use 1), so compaction from the particles' motion cannot build up;
///   density targeting: D = ln(W / (n_t Phi_T)) / dtau, m = 1 (clamped D >= 0 with
///                      expansion_only): the paper's eq. 5 target T = ln(n_target / n) / dtau.
/// Faces: walls and colliders are Neumann at rest; faces touching the level-set liquid keep the
/// liquid's velocity (Neumann); the rest carry the particles' rasterised velocity. With
/// variable_density each unknown has beta = n_t / W (1 / rho hat); a face between two unknowns
/// takes the mean, a face to a p = 0 cell the unknown side's beta (method.md quirk 3's
/// recommendation, not the code's halving).
#include "sph/CellRules.h"

#include "core/Poisson.h"

#include <openvdb/tools/Prune.h>

#include <cmath>

namespace spindrift::sph {

using namespace openvdb;

void solve(SimState& s, const Scene& scene, const Settings& st, double dt,
           SubstepDiagnostics& diag, MultigridStorage* storage)
{
    s.sph.velocity = s.sph.rasterised->deepCopy();
    s.sph.velocity->setName("sph_velocity");
    BoolTree::Ptr unknown = unknownCells(s, scene, st);
    const Index64 n = unknown->activeVoxelCount();
    s.sph.unknowns = n;
    s.sph.iterations = 0;
    Int32Tree::Ptr index;
    PoissonVector q(Index32(std::max<Index64>(n, 1)), 0.0);
    if (n > 0) {
        index = tools::poisson::createIndexTree(*unknown);
        PoissonMatrix A{Index32(n)};
        PoissonVector b{Index32(n), 0.0};
        std::vector<uint8_t> dirichlet(n, 0);
        struct Faces {
            CellRules cells;
            tree::ValueAccessor<const Vec3fTree> ubar, grid;
            tree::ValueAccessor<const Int32Tree> idx;
            FaceTerm face(const Coord& c, const Coord& nb, const Coord& fv, int a)
            {
                if (cells.fb.isSolidFace(fv, a))
                    return {FaceTerm::Neumann, 0.0, cells.fb.solidVelocity(fv, a)};
                if (cells.fb.isLiquid(nb)) return {FaceTerm::Neumann, 0.0, grid.getValue(fv)[a]};
                const double u = ubar.getValue(fv)[a];
                const double bc = cells.beta(c);
                if (idx.isValueOn(nb)) return {FaceTerm::Unknown, 0.5 * (bc + cells.beta(nb)), u};
                return {FaceTerm::Dirichlet, bc, u};
            }
            double rhs(const Coord& c, double flux) { return cells.rhs(c, flux); }
        };
        assemblePoisson(*index, A, b, dirichlet, [&] {
            return Faces{CellRules(s, scene, st, s.time),
                         tree::ValueAccessor<const Vec3fTree>(s.sph.rasterised->tree()),
                         tree::ValueAccessor<const Vec3fTree>(s.velocity->tree()),
                         tree::ValueAccessor<const Int32Tree>(*index)};
        });
        fixNeumannBodies(A, b, dirichlet);
        const math::pcg::State res = solvePoisson(A, b, q, scene.solver, *index, nullptr, storage);
        s.sph.iterations = res.iterations;
        if (!q.isFinite())
            throw SimulationError("the SPH pressure solve produced NaN (" + std::to_string(n) +
                                  " cells)");
        if (!res.success) diag.pressureConverged = false;
    }

    // u_new on every face the particles reach: Neumann faces take their preset, faces of an
    // unknown cell the pressure gradient, the rest keep u bar (ballistic).
    tree::LeafManager<Vec3fTree> leaves(s.sph.velocity->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        CellRules cells(s, scene, st, s.time);
        tree::ValueAccessor<const Vec3fTree> grid(s.velocity->tree());
        std::unique_ptr<tree::ValueAccessor<const Int32Tree>> idx;
        if (index) idx = std::make_unique<tree::ValueAccessor<const Int32Tree>>(*index);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                if (cells.fb.isSolidFace(hi, a)) {
                    u[a] = cells.fb.solidVelocity(hi, a);
                    continue;
                }
                if (cells.fb.isLiquid(lo) || cells.fb.isLiquid(hi)) {
                    u[a] = grid.getValue(hi)[a];
                    continue;
                }
                if (!idx) continue;
                const bool uLo = idx->isValueOn(lo), uHi = idx->isValueOn(hi);
                if (!uLo && !uHi) continue;
                const double qLo = uLo ? q[Index32(idx->getValue(lo))] : 0.0;
                const double qHi = uHi ? q[Index32(idx->getValue(hi))] : 0.0;
                const double beta = uLo && uHi ? 0.5 * (cells.beta(lo) + cells.beta(hi))
                                               : cells.beta(uLo ? lo : hi);
                u[a] -= float(beta * (qHi - qLo));
            }
            it.setValue(u);
        }
    });

    s.sph.pressure = FloatGrid::create(0.0f);
    s.sph.pressure->setTransform(s.xform->copy());
    s.sph.pressure->setName("sph_pressure");
    if (index) {
        // In Pascal, as the liquid's.
        s.sph.pressure->setTree(
            pressureInPascal(q, *index, scene.physics.density, s.voxelSize(), dt));
    }
}

} // namespace spindrift::sph
