// SPDX-License-Identifier: Apache-2.0
/// @file Project.cpp
/// @brief `project`: make the liquid's velocity divergence free with one Poisson solve.
///
/// Unknowns are the liquid cells (index tree over their active topology). With q = p dt/(rho dx)
/// (so the diagonal is O(1), as IC(0) needs) each liquid cell c satisfies
///     sum_f (q_c - q_nb) / theta_f = -sum_f u_f . n_f
/// over its non-solid faces f. Liquid neighbours give -1 off-diagonals; air neighbours are
/// ghost-fluid Dirichlet (q = 0 on the interface at theta = phi_c / (phi_c - phi_nb); Gibou et
/// al. 2002, Enright et al. 2003; a cell is liquid only deeper than kMinTheta cells, so theta is
/// never clamped in a usual band, see Boundary.h); open domain sides are q = 0 one cell out
/// (theta = 1); walls and colliders are Neumann with the solid's velocity (zero here). The matrix
/// is a math::pcg::SparseStencilMatrix built with per-face coefficients, so the variable-density
/// SPH solve (Losasso et al. 2008, section IV) can reuse this assembly.
///
/// A connected body of liquid with no Dirichlet face (a closed, full tank) is singular: its
/// right-hand side is made compatible (mean removed) and one of its cells pinned to q = 0, which
/// yields an exact solution of the singular system.
#include "core/Boundary.h"
#include "core/Fields.h"
#include "stages/Stage.h"
#include "levelset/VolumeControl.h"

#include <openvdb/math/ConjGradient.h>
#include <openvdb/tools/PoissonSolver.h>
#include <openvdb/tree/LeafManager.h>
#include <openvdb/util/NullInterrupter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>

namespace spindrift {

using namespace openvdb;
using Matrix = tools::poisson::LaplacianMatrix;
using Vector = math::pcg::Vector<double>;
using IndexTree = Int32Tree;

namespace {

double ghostTheta(float phiLiquid, float phiAir)
{
    const double theta = double(phiLiquid) / (double(phiLiquid) - double(phiAir));
    return std::clamp(theta, kMinTheta, 1.0);
}

/// Liquid cells (FluidBoundary::isLiquid) that are neither solid nor outside the domain.
BoolTree::Ptr liquidUnknowns(const SimState& s, const Scene& scene)
{
    BoolTree::Ptr mask = liquidCells(*s.surface, s.cells, float(-kMinTheta * s.voxelSize()));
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

/// Make every connected body of liquid without a Dirichlet face solvable (see file comment).
void fixNeumannBodies(Matrix& A, Vector& b, const std::vector<uint8_t>& dirichlet)
{
    const Index32 n = A.numRows();
    std::vector<int32_t> label(n, -1);
    std::vector<Index32> body;
    std::deque<Index32> queue;
    for (Index32 seed = 0; seed < n; ++seed) {
        if (label[seed] >= 0) continue;
        body.clear();
        bool open = false;
        label[seed] = 1;
        queue.push_back(seed);
        while (!queue.empty()) {
            const Index32 r = queue.front();
            queue.pop_front();
            body.push_back(r);
            open = open || dirichlet[r];
            const auto row = A.getConstRow(r);
            for (auto it = row.cbegin(); it; ++it)
                if (label[it.column()] < 0) {
                    label[it.column()] = 1;
                    queue.push_back(it.column());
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

class ProjectStage final : public Stage {
public:
    explicit ProjectStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "project"; }

    void run(SimState& s, StepContext& ctx) override
    {
        BoolTree::Ptr liquid = liquidUnknowns(s, mScene);
        const Index64 n = liquid->activeVoxelCount();
        s.pressure = FloatGrid::create(0.0f);
        s.pressure->setTransform(s.xform->copy());
        s.pressure->setName("pressure");
        if (n == 0) return;

        IndexTree::Ptr index = tools::poisson::createIndexTree(*liquid);
        Matrix A{Index32(n)};
        Vector b{Index32(n), 0.0};
        std::vector<uint8_t> dirichlet(n, 0);
        assemble(s, *index, A, b, dirichlet);
        // Volume control asks every liquid cell for the same divergence: sum_f u.n = c dx.
        const double c = volumeControlDivergence(s, mScene.liquid.volumeControl, ctx.dt);
        ctx.diag.volumeDivergence = c;
        if (c != 0)
            for (Index32 r = 0; r < Index32(n); ++r) b[r] += c * s.voxelSize();
        fixNeumannBodies(A, b, dirichlet);

        Vector q{Index32(n), 0.0};
        const auto t0 = std::chrono::steady_clock::now();
        const math::pcg::State st = solve(A, b, q);
        ctx.diag.pressureSolveSeconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ctx.diag.pressureUnknowns = n;
        ctx.diag.pressureIterations = st.iterations;
        ctx.diag.pressureResidual = st.relativeError;
        ctx.diag.pressureConverged = st.success;
        if (!q.isFinite())
            throw SimulationError("the pressure solve produced NaN (" + std::to_string(n) +
                                  " liquid cells)");

        applyPressureGradient(s, *index, q);

        // Report pressure in Pascal: p = q rho dx / dt.
        FloatTree::Ptr p = tools::poisson::createTreeFromVector<float>(q, *index, 0.0f);
        const float scale = float(mScene.physics.density * s.voxelSize() / ctx.dt);
        tree::LeafManager<FloatTree> leaves(*p);
        leaves.foreach([scale](FloatTree::LeafNodeType& leaf, size_t) {
            for (auto it = leaf.beginValueOn(); it; ++it) it.setValue(*it * scale);
        });
        s.pressure->setTree(p);
    }

private:
    void assemble(const SimState& s, const IndexTree& index, Matrix& A, Vector& b,
                  std::vector<uint8_t>& dirichlet) const
    {
        tree::LeafManager<const IndexTree> leaves(index);
        leaves.foreach([&](const IndexTree::LeafNodeType& leaf, size_t) {
            FluidBoundary fb(s, mScene);
            tree::ValueAccessor<const IndexTree> idx(index);
            tree::ValueAccessor<const Vec3fTree> vel(s.velocity->tree());
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                const Index32 r = Index32(*it);
                Matrix::RowEditor row = A.getRowEditor(r);
                row.clear();
                double diag = 0, div = 0;
                const float phiC = fb.phi(c);
                for (int a = 0; a < 3; ++a) {
                    for (int side = -1; side <= 1; side += 2) {
                        Coord nb = c;
                        nb[a] += side;
                        const Coord faceVoxel = side < 0 ? c : nb;
                        if (fb.isSolidFace(faceVoxel, a)) continue; // Neumann, solid at rest
                        div += side * double(vel.getValue(faceVoxel)[a]);
                        if (fb.isLiquid(nb)) {
                            row.setValue(Index32(idx.getValue(nb)), -1.0);
                            diag += 1.0;
                        } else if (fb.isOpenOutside(nb)) {
                            diag += 1.0;
                            dirichlet[r] = 1;
                        } else {
                            diag += 1.0 / ghostTheta(phiC, fb.phi(nb));
                            dirichlet[r] = 1;
                        }
                    }
                }
                if (diag == 0) diag = 1.0; // a cell sealed on every side: q = 0
                row.setValue(r, diag);
                b[r] = -div;
            }
        });
    }

    math::pcg::State solve(const Matrix& A, const Vector& b, Vector& q) const
    {
        math::pcg::State term = math::pcg::terminationDefaults<double>();
        term.iterations = mScene.solver.pressureMaxIterations;
        term.relativeError = mScene.solver.pressureTolerance;
        term.absoluteError = 1e-12;
        std::unique_ptr<math::pcg::Preconditioner<double>> precond;
        if (mScene.solver.preconditioner == SolverSpec::Preconditioner::IncompleteCholesky) {
            precond = std::make_unique<math::pcg::IncompleteCholeskyPreconditioner<Matrix>>(A);
            if (!precond->isValid()) precond.reset();
        }
        if (!precond) precond = std::make_unique<math::pcg::JacobiPreconditioner<Matrix>>(A);
        util::NullInterrupter interrupter;
        math::pcg::State st = math::pcg::solve(A, b, q, *precond, interrupter, term);
        // pcg::solve gives up as soon as the residual doubles from its minimum, which happens on
        // ill-conditioned but perfectly solvable systems (a pinned closed tank, Jacobi on ghost
        // fluid). Continue from its iterate with the same matrix and preconditioner.
        if (!st.success && st.iterations < term.iterations && q.isFinite())
            st = continueSolve(A, b, q, *precond, term, st.iterations);
        return st;
    }

    /// Plain preconditioned CG from the current @a q, stopping only on convergence or the
    /// iteration cap (relative residual measured as in pcg::solve: |r|_inf / |b|_inf).
    static math::pcg::State continueSolve(const Matrix& A, const Vector& b, Vector& q,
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

    void applyPressureGradient(SimState& s, const IndexTree& index, const Vector& q) const
    {
        tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
        leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
            FluidBoundary fb(s, mScene);
            tree::ValueAccessor<const IndexTree> idx(index);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const Coord hi = it.getCoord();
                Vec3f u = *it;
                for (int a = 0; a < 3; ++a) {
                    Coord lo = hi;
                    lo[a] -= 1;
                    const bool liqLo = fb.isLiquid(lo), liqHi = fb.isLiquid(hi);
                    if (!liqLo && !liqHi) continue; // air face: extrapolation sets it
                    if (fb.isSolidFace(hi, a)) {
                        u[a] = 0.0f;
                        continue;
                    }
                    const double qLo = liqLo ? q[Index32(idx.getValue(lo))] : 0.0;
                    const double qHi = liqHi ? q[Index32(idx.getValue(hi))] : 0.0;
                    double theta = 1.0;
                    if (!liqLo && !fb.isOpenOutside(lo)) theta = ghostTheta(fb.phi(hi), fb.phi(lo));
                    if (!liqHi && !fb.isOpenOutside(hi)) theta = ghostTheta(fb.phi(lo), fb.phi(hi));
                    u[a] -= float((qHi - qLo) / theta);
                }
                it.setValue(u);
            }
        });
    }

    const Scene& mScene;
};

} // namespace

std::unique_ptr<Stage> makeProjectStage(const Scene& scene)
{
    return std::make_unique<ProjectStage>(scene);
}

} // namespace spindrift
