// SPDX-License-Identifier: Apache-2.0
/// @file Poisson.h
/// @brief The one pressure-system builder and solver, shared by the liquid's projection and the
/// diffuse SPH solve: unknowns are the active cells of an index tree; each face of an unknown
/// cell is Neumann (a known velocity), joins a neighbouring unknown, or meets a Dirichlet
/// pressure of zero, each with its own coefficient. Solved with OpenVDB's PCG.
///
/// With q the scaled pressure, the velocity update is u_f -= c_f (q_hi - q_lo), and each unknown
/// cell's row reads sum_f c_f (q_c - q_nb) = rhs(c, sum_f u_f . n_f): rhs = -flux makes the cell
/// divergence free.
#pragma once

#include <spindrift/SimState.h>

#include <openvdb/math/ConjGradient.h>
#include <openvdb/tools/PoissonSolver.h>
#include <openvdb/tree/LeafManager.h>

#include <vector>

namespace spindrift {

class MultigridStorage;

using PoissonMatrix = openvdb::tools::poisson::LaplacianMatrix;
using PoissonVector = openvdb::math::pcg::Vector<double>;

/// Ghost-fluid fraction of a cell from a liquid centre to the interface toward an air neighbour,
/// phi_l / (phi_l - phi_a), clamped to [kMinTheta, 1].
double ghostTheta(float phiLiquid, float phiAir);

/// The liquid's pressure unknowns: liquid cells (FluidBoundary::isLiquid) that are neither solid
/// nor outside the domain.
openvdb::BoolTree::Ptr liquidUnknowns(const SimState& s, const Scene& scene);

/// What one face of an unknown cell contributes to its row.
struct FaceTerm {
    enum Kind { Neumann, Unknown, Dirichlet };
    Kind kind = Neumann;
    double coeff = 0;    ///< c_f (Unknown, Dirichlet)
    double velocity = 0; ///< u_f along the axis, entering the flux (every kind)
};

/// Fill @a A, @a b and the per-row flag "has a Dirichlet face". @a makeRule() gives one rule per
/// thread with `FaceTerm face(const Coord& cell, const Coord& nb, const Coord& faceVoxel, int
/// axis)` and `double rhs(const Coord& cell, double flux)`.
template<typename RuleFactory>
void assemblePoisson(const openvdb::Int32Tree& index, PoissonMatrix& A, PoissonVector& b,
                     std::vector<uint8_t>& dirichlet, const RuleFactory& makeRule)
{
    using namespace openvdb;
    tree::LeafManager<const Int32Tree> leaves(index);
    leaves.foreach([&](const Int32Tree::LeafNodeType& leaf, size_t) {
        auto rule = makeRule();
        tree::ValueAccessor<const Int32Tree> idx(index);
        for (auto it = leaf.cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            const Index32 r = Index32(*it);
            PoissonMatrix::RowEditor row = A.getRowEditor(r);
            row.clear();
            double diag = 0, flux = 0;
            for (int a = 0; a < 3; ++a) {
                for (int side = -1; side <= 1; side += 2) {
                    Coord nb = c;
                    nb[a] += side;
                    const Coord faceVoxel = side < 0 ? c : nb;
                    const FaceTerm t = rule.face(c, nb, faceVoxel, a);
                    flux += side * t.velocity;
                    if (t.kind == FaceTerm::Unknown) {
                        row.setValue(Index32(idx.getValue(nb)), -t.coeff);
                        diag += t.coeff;
                    } else if (t.kind == FaceTerm::Dirichlet) {
                        diag += t.coeff;
                        dirichlet[r] = 1;
                    }
                }
            }
            if (diag == 0) diag = 1.0; // a cell sealed on every side: q = 0
            row.setValue(r, diag);
            b[r] = rule.rhs(c, flux);
        }
    });
}

/// Make every connected body of unknowns without a Dirichlet face solvable: its right-hand side
/// is made compatible (mean removed) and one of its cells pinned, which yields an exact solution
/// of the singular system (a closed, full tank).
void fixNeumannBodies(PoissonMatrix& A, PoissonVector& b, const std::vector<uint8_t>& dirichlet);

/// The solution as a tree over @a index, in Pascal: p = q rho dx / dt.
openvdb::FloatTree::Ptr pressureInPascal(const PoissonVector& q, const openvdb::Int32Tree& index,
                                         double density, double dx, double dt);

/// PCG to the scene's tolerance with its preconditioner (multigrid, IC(0) or Jacobi); continues
/// past pcg::solve's early stop on a growing residual. @a q holds the initial guess; @a index
/// gives each row's cell (multigrid coarsens by cells). @a setupSeconds, if given, receives the
/// time spent building the preconditioner (the multigrid hierarchy, the IC(0) factors);
/// @a storage, if given, is the multigrid's memory kept between a caller's solves.
openvdb::math::pcg::State solvePoisson(const PoissonMatrix& A, const PoissonVector& b,
                                       PoissonVector& q, const SolverSpec& solver,
                                       const openvdb::Int32Tree& index,
                                       double* setupSeconds = nullptr,
                                       MultigridStorage* storage = nullptr);

} // namespace spindrift
