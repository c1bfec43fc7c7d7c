// SPDX-License-Identifier: Apache-2.0
/// @file test_multigrid.cpp
/// @brief The multigrid preconditioner (MGPCG): a symmetric positive operator, so CG keeps its
/// guarantees; iterations to 1e-6 that stay flat as the grid is refined; the same answer as
/// Jacobi-preconditioned CG, an independent solver, on constant and wildly varying
/// coefficients with Dirichlet cells inside the domain.
#include "core/Multigrid.h"
#include "core/Poisson.h"

#include <spindrift/Scene.h>

#include <openvdb/tools/PoissonSolver.h>

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

using namespace spindrift;
using namespace openvdb;

namespace {

/// A Poisson system on an N^3 block of cells: faces between cells join unknowns; the top face
/// (y = N) is Dirichlet (an open surface), the others Neumann. With @a varying, each face's
/// coefficient is a hash of its position in [0.01, 100] (four decades, as SPH weights and
/// ghost-fluid fractions give), and a few cells inside are air bubbles: their neighbours see a
/// Dirichlet face with a ghost-fluid coefficient 1/theta up to 1000.
struct System {
    Int32Tree::Ptr index;
    std::unique_ptr<PoissonMatrix> A;
    PoissonVector b;
    explicit System(int N, bool varying)
    {
        BoolTree cells(false);
        cells.fill(CoordBBox(Coord(0), Coord(N - 1)), true, true);
        cells.voxelizeActiveTiles();
        if (varying)
            for (int k = 0; k < 6; ++k) {
                const Coord bubble(N / 4 + k * N / 10, N / 3 + k * N / 12, N / 2 - k * N / 14);
                cells.setValueOff(bubble);
            }
        index = tools::poisson::createIndexTree(cells);
        const Index32 n = Index32(cells.activeVoxelCount());
        A = std::make_unique<PoissonMatrix>(n);
        b.resize(n);
        b.fill(0.0);
        std::vector<uint8_t> dirichlet(n, 0);
        struct Rule {
            int N;
            bool varying;
            tree::ValueAccessor<const Int32Tree> idx;
            double coefficient(const Coord& face, int axis) const
            {
                if (!varying) return 1.0;
                // Unsigned products: the hash wraps (a signed overflow would be undefined).
                const uint32_t h = uint32_t(face.x()) * 73856093u ^ uint32_t(face.y()) * 19349663u ^
                                   uint32_t(face.z()) * 83492791u ^ uint32_t(axis) * 2654435761u;
                return std::pow(10.0, -2.0 + 4.0 * double(h % 1000) / 999.0);
            }
            FaceTerm face(const Coord&, const Coord& nb, const Coord& faceVoxel, int axis)
            {
                if (idx.getValue(nb) >= 0) return {FaceTerm::Unknown, coefficient(faceVoxel, axis), 0};
                if (axis == 1 && nb.y() == N) return {FaceTerm::Dirichlet, 1.0, 0};
                const bool bubble = nb.x() >= 0 && nb.y() >= 0 && nb.z() >= 0 && nb.x() < N &&
                                    nb.y() < N && nb.z() < N;
                if (bubble) return {FaceTerm::Dirichlet, 1.0 / (1e-3 + 0.3 * (nb.x() % 3)), 0};
                return {FaceTerm::Neumann, 0, 0};
            }
            double rhs(const Coord& c, double) const
            {
                // A smooth load plus a point source: every scale of the error is present.
                return std::sin(0.3 * c.x()) * std::cos(0.2 * c.z()) + (c == Coord(2, 3, 4) ? 50 : 0);
            }
        };
        assemblePoisson(*index, *A, b, dirichlet, [&] {
            return Rule{N, varying, tree::ValueAccessor<const Int32Tree>(*index)};
        });
        fixNeumannBodies(*A, b, dirichlet);
    }
};

SolverSpec solver(SolverSpec::Preconditioner pc)
{
    SolverSpec s;
    s.preconditioner = pc;
    s.pressureTolerance = 1e-6;
    s.pressureMaxIterations = 5000;
    return s;
}

/// Largest |a - b| over the largest |b|.
double relativeDifference(const PoissonVector& a, const PoissonVector& b)
{
    double diff = 0, scale = 0;
    for (Index32 i = 0; i < a.size(); ++i) {
        diff = std::max(diff, std::abs(a[i] - b[i]));
        scale = std::max(scale, std::abs(b[i]));
    }
    return diff / scale;
}

} // namespace

TEST(Multigrid, VCycleIsSymmetricAndPositive)
{
    // CG needs M^-1 symmetric positive definite: <M x, y> = <x, M y> and <M x, x> > 0 for any
    // x, y, on a hierarchy of several levels with varying coefficients.
    const System sys(40, true);
    MultigridPreconditioner mg(*sys.A, *sys.index);
    ASSERT_TRUE(mg.isValid());
    ASSERT_GE(mg.levelSizes().size(), 3u);
    const Index32 n = sys.A->numRows();
    std::mt19937 rng(7);
    std::normal_distribution<double> g;
    for (int trial = 0; trial < 3; ++trial) {
        PoissonVector x(n), y(n), Mx(n), My(n);
        for (Index32 i = 0; i < n; ++i) x[i] = g(rng), y[i] = g(rng);
        mg.apply(x, Mx);
        mg.apply(y, My);
        const double a = Mx.dot(y), b = x.dot(My);
        EXPECT_NEAR(a, b, 1e-10 * (std::abs(a) + std::abs(b))) << trial;
        EXPECT_GT(Mx.dot(x), 0) << trial;
    }
}

TEST(Multigrid, IterationsStayFlatUnderRefinementAndMatchJacobisSolution)
{
    // The target: below 40 iterations to 1e-6 whatever the size; the answer is the one
    // Jacobi-preconditioned CG finds (to the tolerance both solve to).
    int previous = 0;
    for (int N : {16, 32, 64}) {
        const System sys(N, false);
        PoissonVector qm(sys.A->numRows(), 0.0), qj(sys.A->numRows(), 0.0);
        const auto mg = solvePoisson(*sys.A, sys.b, qm,
                                     solver(SolverSpec::Preconditioner::Multigrid), *sys.index);
        const auto jac = solvePoisson(*sys.A, sys.b, qj, solver(SolverSpec::Preconditioner::Jacobi),
                                      *sys.index);
        EXPECT_TRUE(mg.success) << N;
        EXPECT_TRUE(jac.success) << N;
        EXPECT_LT(mg.iterations, 40) << N;
        EXPECT_LT(mg.iterations, jac.iterations / 4) << N;
        if (previous > 0) EXPECT_LE(mg.iterations, previous + 4) << N;
        previous = mg.iterations;
        std::printf("%d^3: mg %d iterations, jacobi %d\n", N, mg.iterations, jac.iterations);
        EXPECT_LT(relativeDifference(qm, qj), 1e-4) << N;
    }
}

TEST(Multigrid, VaryingCoefficientsAndInteriorDirichletCellsConverge)
{
    // Four decades of face coefficients and air bubbles inside the liquid (SPH weights, ghost
    // fluid): the Galerkin coarse levels carry them; same answer as Jacobi.
    const System sys(32, true);
    PoissonVector qm(sys.A->numRows(), 0.0), qj(sys.A->numRows(), 0.0);
    const auto mg = solvePoisson(*sys.A, sys.b, qm, solver(SolverSpec::Preconditioner::Multigrid),
                                 *sys.index);
    const auto jac =
        solvePoisson(*sys.A, sys.b, qj, solver(SolverSpec::Preconditioner::Jacobi), *sys.index);
    EXPECT_TRUE(mg.success);
    EXPECT_TRUE(jac.success);
    EXPECT_LT(mg.iterations, jac.iterations / 3);
    EXPECT_LT(relativeDifference(qm, qj), 1e-4);
    std::printf("mg %d iterations, jacobi %d\n", mg.iterations, jac.iterations);
}

TEST(Multigrid, ReusedStorageSolvesEachSystemExactlyAsAFreshHierarchy)
{
    // A stage keeps one MultigridStorage across substeps whose systems change size and
    // coefficients: larger, smaller, then larger again. Each solve must be the fresh one's,
    // to the bit: no stale level, row or coarsest factorisation may leak between them.
    MultigridStorage storage;
    const SolverSpec s = solver(SolverSpec::Preconditioner::Multigrid);
    for (const auto& [N, varying] : {std::pair<int, bool>{40, true}, {20, false}, {9, true},
                                     {36, false}}) {
        const System sys(N, varying);
        PoissonVector reused(sys.A->numRows(), 0.0), fresh(sys.A->numRows(), 0.0);
        double setup = -1;
        const auto a = solvePoisson(*sys.A, sys.b, reused, s, *sys.index, &setup, &storage);
        const auto b = solvePoisson(*sys.A, sys.b, fresh, s, *sys.index);
        EXPECT_TRUE(a.success) << N;
        EXPECT_EQ(a.iterations, b.iterations) << N;
        EXPECT_GE(setup, 0.0) << N;
        for (Index32 i = 0; i < reused.size(); ++i) ASSERT_EQ(reused[i], fresh[i]) << N << " " << i;
    }
}

TEST(Multigrid, ScatteredCellsEndTheHierarchyAndAreSmoothedExactly)
{
    // Unknowns two cells apart (drops of one cell, 32^3 of them): no cell has an unknown
    // neighbour, so a row is its diagonal alone (every off-diagonal slot padding), and each
    // 2x2x2 aggregate holds one cell: coarsening cannot reduce, the hierarchy is the finest
    // level alone, too large to factor, and it is smoothed. With no off-diagonal terms the
    // smoothing is exact: q = b / diagonal, in one CG iteration. Every other column of cells
    // is shifted by one in z, so both colours hold half the cells.
    constexpr int N = 64;
    BoolTree cells(false);
    for (int i = 0; i < N; i += 2)
        for (int j = 0; j < N; j += 2)
            for (int k = 0; k < N; k += 2) cells.setValueOn(Coord(i, j, k + ((i + j) / 2 & 1)), true);
    Int32Tree::Ptr index = tools::poisson::createIndexTree(cells);
    const Index32 n = Index32(cells.activeVoxelCount());
    ASSERT_GT(n, 20000u); // above the direct solve's limit
    PoissonMatrix A(n);
    PoissonVector b(n);
    std::vector<uint8_t> dirichlet(n, 0);
    struct Rule {
        tree::ValueAccessor<const Int32Tree> idx;
        FaceTerm face(const Coord& c, const Coord& nb, const Coord&, int axis)
        {
            if (idx.getValue(nb) >= 0) return {FaceTerm::Unknown, 1.0, 0};
            // A coefficient that varies per cell, so the diagonal does too.
            return {FaceTerm::Dirichlet, 1.0 + 0.1 * ((c.x() + 3 * c.y() + 7 * c.z() + axis) % 5), 0};
        }
        double rhs(const Coord& c, double) const { return std::sin(0.1 * c.x()) + 0.01 * c.z(); }
    };
    assemblePoisson(*index, A, b, dirichlet,
                    [&] { return Rule{tree::ValueAccessor<const Int32Tree>(*index)}; });
    {
        MultigridPreconditioner mg(A, *index);
        ASSERT_TRUE(mg.isValid());
        EXPECT_EQ(mg.levelSizes().size(), 1u);
    }
    PoissonVector q(n, 0.0);
    const auto st = solvePoisson(A, b, q, solver(SolverSpec::Preconditioner::Multigrid), *index);
    EXPECT_TRUE(st.success);
    EXPECT_LE(st.iterations, 1);
    double worst = 0;
    for (Index32 i = 0; i < n; ++i) {
        ASSERT_EQ(A.getConstRow(i).size(), 1u);
        const double exact = b[i] / A.getValue(i, i);
        worst = std::max(worst, std::abs(q[i] - exact) / std::max(1e-12, std::abs(exact)));
    }
    EXPECT_LT(worst, 1e-12);
}
