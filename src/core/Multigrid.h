// SPDX-License-Identifier: Apache-2.0
/// @file Multigrid.h
/// @brief A multigrid V-cycle over the pressure unknowns' cells as the preconditioner of
/// OpenVDB's PCG (MGPCG, McAdams, Sifakis & Teran 2010, on the VDB topology). Coarse levels
/// aggregate 2x2x2 blocks of cells; each coarse operator is the Galerkin product P^T A P of
/// the level above, halved (piecewise-constant P makes it twice the operator rediscretised at
/// twice the spacing), so variable coefficients, ghost-fluid Dirichlet faces and SPH weights
/// coarsen with the matrix that holds them. Red-black Gauss-Seidel smooths (red then black
/// before the coarse correction, black then red after: the cycle is symmetric, as CG needs);
/// the coarsest level is solved exactly (sparse Cholesky). Every level's loops are parallel.
/// Each level stores its rows by colour, the red half then the black, with six off-diagonal
/// entries a row, so a half-sweep streams its own half; every sum is still taken in the order
/// the rows were built in, so the storage does not change the arithmetic.
#pragma once

#include "core/Poisson.h"

#include <memory>

namespace spindrift {

struct MultigridHierarchy;

/// What a caller keeps between solves so that each hierarchy reuses the last one's arrays: a
/// fresh allocation is zeroed and first touched page by page, which was most of the setup's
/// time at 128^3 (0.6 s a solve). Holds one hierarchy's memory while no solve runs.
class MultigridStorage {
public:
    MultigridStorage();
    ~MultigridStorage();

private:
    friend class MultigridPreconditioner;
    std::unique_ptr<MultigridHierarchy> mH;
};

class MultigridPreconditioner final : public openvdb::math::pcg::Preconditioner<double> {
public:
    /// @a index gives each unknown's cell (its value is the row of @a A). @a storage, if given,
    /// lends its arrays for the hierarchy and gets them back when this is destroyed.
    MultigridPreconditioner(const PoissonMatrix& A, const openvdb::Int32Tree& index,
                            MultigridStorage* storage = nullptr);
    ~MultigridPreconditioner() override;

    bool isValid() const override;
    /// z = one V-cycle applied to r from z = 0.
    void apply(const PoissonVector& r, PoissonVector& z) override;

    /// Levels, finest first, and each one's unknowns (for the bench and tests).
    std::vector<size_t> levelSizes() const;

private:
    std::unique_ptr<MultigridHierarchy> mH;
    MultigridStorage* mStorage;
};

} // namespace spindrift
