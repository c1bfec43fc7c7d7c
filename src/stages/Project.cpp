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
/// (theta = 1); walls and colliders are Neumann with the solid's velocity (zero at walls and static
/// colliders). The matrix
/// is a math::pcg::SparseStencilMatrix built with per-face coefficients, so the variable-density
/// SPH solve (Losasso et al. 2008, section IV) can reuse this assembly.
///
/// A connected body of liquid with no Dirichlet face (a closed, full tank) is singular: its
/// right-hand side is made compatible (mean removed) and one of its cells pinned to q = 0, which
/// yields an exact solution of the singular system.
#include "core/Boundary.h"
#include "core/Fields.h"
#include "core/Multigrid.h"
#include "core/Poisson.h"
#include "stages/Stage.h"
#include "levelset/VolumeControl.h"

#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace spindrift {

using namespace openvdb;
using Matrix = PoissonMatrix;
using Vector = PoissonVector;
using IndexTree = Int32Tree;

namespace {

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
        const math::pcg::State st = solvePoisson(A, b, q, mScene.solver, *index,
                                                 &ctx.diag.pressureSetupSeconds, &mMultigrid);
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

        s.pressure->setTree(
            pressureInPascal(q, *index, mScene.physics.density, s.voxelSize(), ctx.dt));
    }

private:
    /// The liquid's faces: solid faces are Neumann at the solid's velocity, liquid neighbours unknowns, open
    /// sides Dirichlet one cell out, air ghost-fluid Dirichlet at theta.
    struct LiquidFaces {
        FluidBoundary fb;
        tree::ValueAccessor<const Vec3fTree> vel;
        FaceTerm face(const Coord& c, const Coord& nb, const Coord& faceVoxel, int a)
        {
            if (fb.isSolidFace(faceVoxel, a)) return {FaceTerm::Neumann, 0, fb.solidVelocity(faceVoxel, a)};
            const double u = vel.getValue(faceVoxel)[a];
            if (fb.isLiquid(nb)) return {FaceTerm::Unknown, 1.0, u};
            if (fb.isOpenOutside(nb)) return {FaceTerm::Dirichlet, 1.0, u};
            return {FaceTerm::Dirichlet, 1.0 / ghostTheta(fb.phi(c), fb.phi(nb)), u};
        }
        double rhs(const Coord&, double flux) const { return -flux; }
    };

    void assemble(const SimState& s, const IndexTree& index, Matrix& A, Vector& b,
                  std::vector<uint8_t>& dirichlet) const
    {
        assemblePoisson(index, A, b, dirichlet, [&] {
            return LiquidFaces{FluidBoundary(s, mScene),
                               tree::ValueAccessor<const Vec3fTree>(s.velocity->tree())};
        });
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
                        u[a] = fb.solidVelocity(hi, a);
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
    MultigridStorage mMultigrid; ///< the hierarchy's arrays, reused from substep to substep
};

} // namespace

std::unique_ptr<Stage> makeProjectStage(const Scene& scene)
{
    return std::make_unique<ProjectStage>(scene);
}

} // namespace spindrift
