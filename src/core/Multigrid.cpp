// SPDX-License-Identifier: Apache-2.0
#include "core/Multigrid.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace spindrift {

using namespace openvdb;

namespace {

/// Below this many unknowns a level is solved directly.
constexpr size_t kCoarsest = 2000;
/// A coarsest level larger than this (coarsening stalled: scattered drops) is smoothed, not
/// factored: a sparse Cholesky of a large 3-D level fills in.
constexpr size_t kLargestDirect = 20000;
constexpr int kCoarsestSweeps = 8;
/// A level that aggregates worse than this (a sheet one cell thick coarsens by 4, not 8) ends
/// the hierarchy: more levels would cost more than they save.
constexpr double kMinReduction = 1.6;
constexpr int kMaxLevels = 16;

/// One level: its operator in CSR form (diagonal first in each row), its cells, and the
/// aggregate each cell belongs to on the next level.
struct Level {
    size_t n = 0;
    std::vector<Index32> start;   ///< n + 1 row offsets
    std::vector<Index32> column;
    std::vector<double> value;
    std::vector<double> invDiag;
    std::vector<Coord> cell;      ///< cell of each unknown (index space of this level)
    std::vector<Index32> red, black;
    std::vector<Index32> parent;  ///< row on the next level (empty on the coarsest)
    std::vector<Index32> childStart, children; ///< rows of the level above, by aggregate
    std::vector<double> x, b, r;  ///< work vectors

    void finish()
    {
        invDiag.resize(n);
        red.clear();
        black.clear();
        for (size_t i = 0; i < n; ++i) {
            invDiag[i] = 1.0 / value[start[i]];
            const Coord& c = cell[i];
            ((c.x() + c.y() + c.z()) & 1 ? black : red).push_back(Index32(i));
        }
        x.assign(n, 0.0);
        b.assign(n, 0.0);
        r.assign(n, 0.0);
    }

    /// One Gauss-Seidel pass over the rows of one colour: they share no entry, so in parallel.
    void relax(const std::vector<Index32>& rows)
    {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, rows.size(), 512), [&](const auto& rg) {
            for (size_t k = rg.begin(); k != rg.end(); ++k) {
                const Index32 i = rows[k];
                double s = b[i];
                for (Index32 e = start[i] + 1; e < start[i + 1]; ++e) s -= value[e] * x[column[e]];
                x[i] = s * invDiag[i];
            }
        });
    }

    void residual()
    {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) {
                double s = b[i];
                for (Index32 e = start[i]; e < start[i + 1]; ++e) s -= value[e] * x[column[e]];
                r[i] = s;
            }
        });
    }
};

/// The next level: cells (i >> 1, j >> 1, k >> 1), numbered in the order the fine rows reach
/// them (fine rows follow VDB leaves, so aggregates stay leaf-local), operator P^T A P / 2.
Level coarsen(Level& fine)
{
    Level coarse;
    Int32Tree ids(-1);
    tree::ValueAccessor<Int32Tree> acc(ids);
    fine.parent.resize(fine.n);
    for (size_t i = 0; i < fine.n; ++i) {
        const Coord& c = fine.cell[i];
        const Coord cc(c.x() >> 1, c.y() >> 1, c.z() >> 1);
        Int32 id = acc.getValue(cc);
        if (id < 0) {
            id = Int32(coarse.cell.size());
            acc.setValue(cc, id);
            coarse.cell.push_back(cc);
        }
        fine.parent[i] = Index32(id);
    }
    coarse.n = coarse.cell.size();
    // Children of each aggregate, by a counting sort on the parent.
    fine.childStart.assign(coarse.n + 1, 0);
    for (Index32 p : fine.parent) ++fine.childStart[p + 1];
    for (size_t k = 0; k < coarse.n; ++k) fine.childStart[k + 1] += fine.childStart[k];
    fine.children.resize(fine.n);
    {
        std::vector<Index32> fill(fine.childStart.begin(), fine.childStart.end() - 1);
        for (size_t i = 0; i < fine.n; ++i) fine.children[fill[fine.parent[i]]++] = Index32(i);
    }
    // Galerkin rows: a 7-point fine stencil couples only face-adjacent blocks, so each coarse
    // row has at most 7 entries, the diagonal first.
    constexpr int kStencil = 7;
    std::vector<Index32> cols(coarse.n * kStencil);
    std::vector<double> vals(coarse.n * kStencil);
    std::vector<uint8_t> sizes(coarse.n, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, coarse.n, 256), [&](const auto& rg) {
        for (size_t I = rg.begin(); I != rg.end(); ++I) {
            Index32* c = &cols[I * kStencil];
            double* v = &vals[I * kStencil];
            int m = 1;
            c[0] = Index32(I);
            v[0] = 0;
            for (Index32 k = fine.childStart[I]; k < fine.childStart[I + 1]; ++k) {
                const Index32 i = fine.children[k];
                for (Index32 e = fine.start[i]; e < fine.start[i + 1]; ++e) {
                    const Index32 J = fine.parent[fine.column[e]];
                    int slot = 0;
                    while (slot < m && c[slot] != J) ++slot;
                    if (slot == m) {
                        if (m == kStencil) continue;  // not a 7-point operator: cannot happen
                        c[m] = J;
                        v[m++] = 0;
                    }
                    v[slot] += 0.5 * fine.value[e];
                }
            }
            sizes[I] = uint8_t(m);
        }
    });
    coarse.start.assign(coarse.n + 1, 0);
    for (size_t I = 0; I < coarse.n; ++I) coarse.start[I + 1] = coarse.start[I] + sizes[I];
    coarse.column.resize(coarse.start.back());
    coarse.value.resize(coarse.start.back());
    for (size_t I = 0; I < coarse.n; ++I)
        for (int k = 0; k < sizes[I]; ++k) {
            coarse.column[coarse.start[I] + k] = cols[I * kStencil + k];
            coarse.value[coarse.start[I] + k] = vals[I * kStencil + k];
        }
    coarse.finish();
    return coarse;
}

} // namespace

struct MultigridPreconditioner::Hierarchy {
    std::vector<Level> levels;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarsest;
    bool direct = true;
    bool valid = false;

    void vcycle(size_t l)
    {
        Level& L = levels[l];
        if (l + 1 == levels.size()) {
            if (direct) {
                Eigen::Map<const Eigen::VectorXd> b(L.b.data(), Eigen::Index(L.n));
                Eigen::Map<Eigen::VectorXd>(L.x.data(), Eigen::Index(L.n)) = coarsest.solve(b);
                return;
            }
            // Sweeps forward then the same sweeps reversed: a symmetric approximate solve.
            std::fill(L.x.begin(), L.x.end(), 0.0);
            for (int k = 0; k < kCoarsestSweeps; ++k) L.relax(L.red), L.relax(L.black);
            for (int k = 0; k < kCoarsestSweeps; ++k) L.relax(L.black), L.relax(L.red);
            return;
        }
        std::fill(L.x.begin(), L.x.end(), 0.0);
        L.relax(L.red);
        L.relax(L.black);
        L.residual();
        Level& C = levels[l + 1];
        tbb::parallel_for(tbb::blocked_range<size_t>(0, C.n, 1024), [&](const auto& rg) {
            for (size_t I = rg.begin(); I != rg.end(); ++I) {
                double s = 0;
                for (Index32 k = L.childStart[I]; k < L.childStart[I + 1]; ++k)
                    s += L.r[L.children[k]];
                C.b[I] = s;
            }
        });
        vcycle(l + 1);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, L.n, 1024), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) L.x[i] += C.x[L.parent[i]];
        });
        L.relax(L.black);
        L.relax(L.red);
    }
};

MultigridPreconditioner::MultigridPreconditioner(const PoissonMatrix& A, const Int32Tree& index)
    : math::pcg::Preconditioner<double>(A), mH(std::make_unique<Hierarchy>())
{
    const size_t n = A.numRows();
    Level fine;
    fine.n = n;
    fine.cell.resize(n);
    for (auto it = index.cbeginValueOn(); it; ++it)
        if (*it >= 0 && size_t(*it) < n) fine.cell[size_t(*it)] = it.getCoord();
    // The matrix in CSR, the diagonal first in each row.
    fine.start.assign(n + 1, 0);
    for (size_t i = 0; i < n; ++i) fine.start[i + 1] = fine.start[i] + A.getConstRow(Index32(i)).size();
    fine.column.resize(fine.start.back());
    fine.value.resize(fine.start.back());
    std::atomic<bool> ok{true};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const auto& rg) {
        for (size_t i = rg.begin(); i != rg.end(); ++i) {
            Index32 e = fine.start[i] + 1;
            double diag = 0;
            const auto row = A.getConstRow(Index32(i));
            for (auto it = row.cbegin(); it; ++it) {
                if (it.column() == i) {
                    diag = *it;
                } else {
                    fine.column[e] = it.column();
                    fine.value[e++] = *it;
                }
            }
            fine.column[fine.start[i]] = Index32(i);
            fine.value[fine.start[i]] = diag;
            if (!(diag > 0) || e != fine.start[i + 1]) ok = false;
        }
    });
    if (!ok || n == 0) return;
    fine.finish();
    mH->levels.push_back(std::move(fine));
    while (mH->levels.back().n > kCoarsest && int(mH->levels.size()) < kMaxLevels) {
        Level next = coarsen(mH->levels.back());
        if (double(mH->levels.back().n) / double(next.n) < kMinReduction) {
            mH->levels.back().parent.clear();
            break;
        }
        mH->levels.push_back(std::move(next));
    }
    const Level& C = mH->levels.back();
    if (C.n > kLargestDirect) {
        mH->direct = false;
        mH->valid = true;
        return;
    }
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(C.value.size());
    for (size_t i = 0; i < C.n; ++i)
        for (Index32 e = C.start[i]; e < C.start[i + 1]; ++e)
            entries.emplace_back(Eigen::Index(i), Eigen::Index(C.column[e]), C.value[e]);
    Eigen::SparseMatrix<double> M(Eigen::Index(C.n), Eigen::Index(C.n));
    M.setFromTriplets(entries.begin(), entries.end());
    mH->coarsest.compute(M);
    mH->valid = mH->coarsest.info() == Eigen::Success;
}

MultigridPreconditioner::~MultigridPreconditioner() = default;

bool MultigridPreconditioner::isValid() const { return mH->valid; }

void MultigridPreconditioner::apply(const PoissonVector& r, PoissonVector& z)
{
    Level& fine = mH->levels.front();
    std::copy(r.data(), r.data() + fine.n, fine.b.begin());
    mH->vcycle(0);
    std::copy(fine.x.begin(), fine.x.end(), z.data());
}

std::vector<size_t> MultigridPreconditioner::levelSizes() const
{
    std::vector<size_t> sizes;
    for (const Level& l : mH->levels) sizes.push_back(l.n);
    return sizes;
}

} // namespace spindrift
