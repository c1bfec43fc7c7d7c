// SPDX-License-Identifier: Apache-2.0
/// @file Poisson.cpp
/// @brief The shared pressure solve (see Poisson.h).
#include "core/Poisson.h"

#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/Multigrid.h"

#include <openvdb/tools/Prune.h>

#include <openvdb/util/NullInterrupter.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <memory>

namespace spindrift {

using namespace openvdb;
using Matrix = PoissonMatrix;
using Vector = PoissonVector;

double ghostTheta(float phiLiquid, float phiAir)
{
    const double theta = double(phiLiquid) / (double(phiLiquid) - double(phiAir));
    return std::clamp(theta, kMinTheta, 1.0);
}

BoolTree::Ptr liquidUnknowns(const SimState& s, const Scene& scene)
{
    BoolTree::Ptr mask = simulatedLiquidCells(s, float(-kMinTheta * s.voxelSize()));
    if (s.collider) {
        tree::LeafManager<BoolTree> leaves(*mask);
        leaves.foreach([&](BoolTree::LeafNodeType& leaf, size_t) {
            FluidBoundary fb(s, scene);
            for (auto it = leaf.beginValueOn(); it; ++it)
                if (!fb.isLiquid(it.getCoord())) it.setValueOff();
        });
        tools::pruneInactive(*mask);
    }
    return mask;
}

FloatTree::Ptr pressureInPascal(const Vector& q, const Int32Tree& index, double density,
                                double dx, double dt)
{
    FloatTree::Ptr p = tools::poisson::createTreeFromVector<float>(q, index, 0.0f);
    const float scale = float(density * dx / dt);
    tree::LeafManager<FloatTree> leaves(*p);
    leaves.foreach([scale](FloatTree::LeafNodeType& leaf, size_t) {
        for (auto it = leaf.beginValueOn(); it; ++it) it.setValue(*it * scale);
    });
    return p;
}

namespace {

/// A's product for pcg::solve. OpenVDB's loops over each row's length, which keeps one row's
/// sum in flight at a time; a full seven-entry row here is straight-line code, so consecutive
/// rows' sums overlap. The same entries in the same order: the same bits.
struct StencilProduct {
    using ValueType = double;
    const Matrix& A;

    Index32 numRows() const { return A.numRows(); }
    void vectorMultiply(const double* in, double* out) const
    {
        tbb::parallel_for(tbb::blocked_range<Index32>(0, A.numRows()), [&](const auto& range) {
            for (Index32 i = range.begin(); i != range.end(); ++i) {
                const Matrix::ConstRow row = A.getConstRow(i);
                auto e = row.cbegin();
                double sum = 0.0;
                if (row.size() == 7) {
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()], ++e;
                    sum += *e * in[e.column()];
                } else {
                    for (; e; ++e) sum += *e * in[e.column()];
                }
                out[i] = sum;
            }
        });
    }
    void vectorMultiply(const Vector& in, Vector& out) const
    {
        vectorMultiply(in.data(), out.data());
    }
};

/// Plain preconditioned CG from the current @a q, stopping only on convergence or the
/// iteration cap (relative residual measured as in pcg::solve: |r|_inf / |b|_inf).
math::pcg::State continueSolve(const StencilProduct& A, const Vector& b, Vector& q,
                                math::pcg::Preconditioner<double>& M,
                                const math::pcg::State& term, int used)
{
    namespace pi = math::pcg::internal;
    const Index32 n = A.numRows();
    const double bNorm = b.infNorm() > 0 ? b.infNorm() : 1.0;
    Vector r(n), z(n), p(n), Ap(n);
    pi::computeResidual(A, q, b, r);
    M.apply(r, z);
    p = z;
    double rz = r.dot(z);
    math::pcg::State st;
    st.iterations = used;
    for (; st.iterations < term.iterations; ++st.iterations) {
        st.absoluteError = r.infNorm();
        st.relativeError = st.absoluteError / bNorm;
        if (st.relativeError <= term.relativeError || st.absoluteError <= term.absoluteError)
            break;
        A.vectorMultiply(p, Ap);
        const double alpha = rz / p.dot(Ap);
        pi::axpy(alpha, p, q, q);
        pi::axpy(-alpha, Ap, r, r);
        M.apply(r, z);
        const double rzNew = r.dot(z);
        pi::axpy(rzNew / rz, p, z, p);
        rz = rzNew;
    }
    st.absoluteError = r.infNorm();
    st.relativeError = st.absoluteError / bNorm;
    st.success = st.relativeError <= term.relativeError || st.absoluteError <= term.absoluteError;
    return st;
}

} // namespace

void fixNeumannBodies(Matrix& A, Vector& b, const std::vector<uint8_t>& dirichlet)
{
    const Index32 n = A.numRows();
    std::vector<uint8_t> seen(n, 0);
    // A breadth-first walk per body. The body's list is its own queue: rows join it in the
    // order they are reached, which is the order they are taken from it.
    std::vector<Index32> body;
    body.reserve(n);
    for (Index32 seed = 0; seed < n; ++seed) {
        if (seen[seed]) continue;
        body.clear();
        bool open = false;
        seen[seed] = 1;
        body.push_back(seed);
        for (size_t head = 0; head < body.size(); ++head) {
            const Index32 r = body[head];
            open = open || dirichlet[r];
            const auto row = A.getConstRow(r);
            for (auto it = row.cbegin(); it; ++it)
                if (!seen[it.column()]) {
                    seen[it.column()] = 1;
                    body.push_back(it.column());
                }
        }
        if (open) continue;
        double mean = 0;
        for (Index32 r : body) mean += b[r];
        mean /= double(body.size());
        for (Index32 r : body) b[r] -= mean;
        A.setValue(body.front(), body.front(), A.getValue(body.front(), body.front()) + 1.0);
    }
}

math::pcg::State solvePoisson(const Matrix& A, const Vector& b, Vector& q,
                              const SolverSpec& solver, const Int32Tree& index,
                              double* setupSeconds, MultigridStorage* storage)
{
    const auto t0 = std::chrono::steady_clock::now();
    math::pcg::State term = math::pcg::terminationDefaults<double>();
    term.iterations = solver.pressureMaxIterations;
    term.relativeError = solver.pressureTolerance;
    term.absoluteError = 1e-12;
    std::unique_ptr<math::pcg::Preconditioner<double>> precond;
    if (solver.preconditioner == SolverSpec::Preconditioner::Multigrid) {
        precond = std::make_unique<MultigridPreconditioner>(A, index, storage);
        if (!precond->isValid()) precond.reset();
    } else if (solver.preconditioner == SolverSpec::Preconditioner::IncompleteCholesky) {
        precond = std::make_unique<math::pcg::IncompleteCholeskyPreconditioner<Matrix>>(A);
        if (!precond->isValid()) precond.reset();
    }
    if (!precond) precond = std::make_unique<math::pcg::JacobiPreconditioner<Matrix>>(A);
    if (setupSeconds)
        *setupSeconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    util::NullInterrupter interrupter;
    const StencilProduct product{A};
    math::pcg::State st = math::pcg::solve(product, b, q, *precond, interrupter, term);
    // pcg::solve gives up as soon as the residual doubles from its minimum, which happens on
    // ill-conditioned but perfectly solvable systems (a pinned closed tank, Jacobi on ghost
    // fluid). Continue from its iterate with the same matrix and preconditioner.
    if (!st.success && st.iterations < term.iterations && q.isFinite())
        st = continueSolve(product, b, q, *precond, term, st.iterations);
    return st;
}

} // namespace spindrift
