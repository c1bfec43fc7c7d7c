// SPDX-License-Identifier: Apache-2.0
#include "core/Multigrid.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <openvdb/tree/LeafManager.h>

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

/// std::allocator that leaves new elements uninitialised: a level's arrays are written in full
/// by parallel loops, and zeroing them first (serially, page by page) cost more than the setup.
template<typename T>
struct NoInit : std::allocator<T> {
    template<typename U>
    struct rebind {
        using other = NoInit<U>;
    };
    NoInit() = default;
    template<typename U>
    NoInit(const NoInit<U>&) noexcept {}
    template<typename U>
    void construct(U* p) noexcept(std::is_nothrow_default_constructible<U>::value)
    {
        ::new (static_cast<void*>(p)) U;
    }
    template<typename U, typename... Args>
    void construct(U* p, Args&&... args)
    {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};
template<typename T>
using Buffer = std::vector<T, NoInit<T>>;

/// One level: its operator in CSR form (diagonal first in each row), its cells, and the
/// aggregate each cell belongs to on the next level.
struct Level {
    size_t n = 0;
    Buffer<Index32> start;   ///< n + 1 row offsets
    Buffer<Index32> column;
    Buffer<double> value;
    Buffer<double> invDiag;
    std::vector<Coord> cell; ///< cell of each unknown (index space of this level)
    Buffer<Index32> red, black;
    Buffer<Index32> parent;  ///< row on the next level (empty on the coarsest)
    Buffer<Index32> childStart, children; ///< rows of the level above, by aggregate
    Buffer<double> x, b, r;  ///< work vectors (x is zeroed where a cycle starts)
    Buffer<Index32> scratchColumn; ///< the Galerkin product's fixed-width rows
    Buffer<double> scratchValue;

    void finish()
    {
        invDiag.resize(n);
        // The colours' row lists in ascending order, in two parallel passes over blocks.
        constexpr size_t kBlock = 4096;
        const size_t blocks = (n + kBlock - 1) / kBlock;
        std::vector<size_t> redAt(blocks + 1, 0), blackAt(blocks + 1, 0);
        auto isBlack = [&](size_t i) { return ((cell[i].x() + cell[i].y() + cell[i].z()) & 1) != 0; };
        tbb::parallel_for(size_t(0), blocks, [&](size_t k) {
            size_t reds = 0;
            for (size_t i = k * kBlock; i < std::min(n, (k + 1) * kBlock); ++i) {
                invDiag[i] = 1.0 / value[start[i]];
                reds += isBlack(i) ? 0 : 1;
            }
            redAt[k + 1] = reds;
            blackAt[k + 1] = std::min(n, (k + 1) * kBlock) - k * kBlock - reds;
        });
        for (size_t k = 0; k < blocks; ++k) {
            redAt[k + 1] += redAt[k];
            blackAt[k + 1] += blackAt[k];
        }
        red.resize(redAt.back());
        black.resize(blackAt.back());
        tbb::parallel_for(size_t(0), blocks, [&](size_t k) {
            size_t nr = redAt[k], nb = blackAt[k];
            for (size_t i = k * kBlock; i < std::min(n, (k + 1) * kBlock); ++i)
                (isBlack(i) ? black[nb++] : red[nr++]) = Index32(i);
        });
        x.resize(n);
        b.resize(n);
        r.resize(n);
    }

    /// One Gauss-Seidel pass over the rows of one colour: they share no entry, so in parallel.
    void relax(const Buffer<Index32>& rows)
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

/// Number the aggregates (c >> 1) of @a fine's cells in the order its rows first reach them,
/// into fine.parent and coarse.cell. Rows follow VDB leaves, so on the finest levels the cells
/// of one aligned block of 2^shift cells (a leaf at level 0, shift 3) are one contiguous run of
/// rows, and an aggregate never leaves its block: each run numbers its own aggregates in
/// parallel, then the runs' counts are summed in order, the same numbering a serial pass
/// gives. If the runs are not so (a coarse level, or rows in another order), it is serial.
void numberAggregates(Level& fine, Level& coarse, int shift)
{
    const size_t n = fine.n;
    coarse.cell.clear();
    fine.parent.resize(n);
    std::vector<size_t> runStart;
    if (shift >= 1) {
        auto block = [&](size_t i) {
            const Coord& c = fine.cell[i];
            return Coord(c.x() >> shift, c.y() >> shift, c.z() >> shift);
        };
        for (size_t i = 0; i < n; ++i)
            if (i == 0 || block(i) != block(i - 1)) runStart.push_back(i);
        // Valid only if no block's rows are split into two runs.
        std::vector<Coord> blocks(runStart.size());
        for (size_t r = 0; r < runStart.size(); ++r) blocks[r] = block(runStart[r]);
        std::sort(blocks.begin(), blocks.end());
        if (std::adjacent_find(blocks.begin(), blocks.end()) != blocks.end()) runStart.clear();
    }
    if (runStart.empty()) {
        Int32Tree ids(-1);
        tree::ValueAccessor<Int32Tree> acc(ids);
        for (size_t i = 0; i < n; ++i) {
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
        return;
    }
    runStart.push_back(n);
    const size_t runs = runStart.size() - 1;
    const int side = 1 << (shift - 1); // aggregates across a block
    std::vector<Index32> count(runs + 1, 0);
    // First pass: local ids (in fine.parent) and each run's count.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, runs, 16), [&](const auto& rg) {
        std::vector<Int32> local(size_t(side) * side * side);
        for (size_t r = rg.begin(); r != rg.end(); ++r) {
            std::fill(local.begin(), local.end(), -1);
            Int32 next = 0;
            for (size_t i = runStart[r]; i < runStart[r + 1]; ++i) {
                const Coord& c = fine.cell[i];
                const int x = (c.x() >> 1) & (side - 1), y = (c.y() >> 1) & (side - 1),
                          z = (c.z() >> 1) & (side - 1);
                Int32& id = local[(size_t(x) * side + size_t(y)) * side + size_t(z)];
                if (id < 0) id = next++;
                fine.parent[i] = Index32(id);
            }
            count[r + 1] = Index32(next);
        }
    });
    for (size_t r = 0; r < runs; ++r) count[r + 1] += count[r];
    coarse.cell.resize(count.back());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, runs, 16), [&](const auto& rg) {
        for (size_t r = rg.begin(); r != rg.end(); ++r)
            for (size_t i = runStart[r]; i < runStart[r + 1]; ++i) {
                const Index32 id = fine.parent[i] + count[r];
                fine.parent[i] = id;
                const Coord& c = fine.cell[i];
                coarse.cell[id] = Coord(c.x() >> 1, c.y() >> 1, c.z() >> 1);
            }
    });
}

/// The next level: cells (i >> 1, j >> 1, k >> 1), numbered in the order the fine rows reach
/// them (fine rows follow VDB leaves, so aggregates stay leaf-local), operator P^T A P / 2.
/// @a shift: log2 of the aligned blocks whose rows are contiguous (3 at the finest level).
void coarsen(Level& fine, Level& coarse, int shift)
{
    numberAggregates(fine, coarse, shift);
    coarse.n = coarse.cell.size();
    // Children of each aggregate, by a counting sort on the parent.
    fine.childStart.assign(coarse.n + 1, 0);
    for (Index32 p : fine.parent) ++fine.childStart[p + 1];
    for (size_t k = 0; k < coarse.n; ++k) fine.childStart[k + 1] += fine.childStart[k];
    fine.children.resize(fine.n);
    {
        Buffer<Index32> fill(fine.childStart.begin(), fine.childStart.end() - 1);
        for (size_t i = 0; i < fine.n; ++i) fine.children[fill[fine.parent[i]]++] = Index32(i);
    }
    // Galerkin rows: a 7-point fine stencil couples only face-adjacent blocks, so each coarse
    // row has at most 7 entries, the diagonal first.
    constexpr int kStencil = 7;
    Buffer<Index32>& cols = coarse.scratchColumn;
    Buffer<double>& vals = coarse.scratchValue;
    cols.resize(coarse.n * kStencil);
    vals.resize(coarse.n * kStencil);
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
    tbb::parallel_for(tbb::blocked_range<size_t>(0, coarse.n, 1024), [&](const auto& rg) {
        for (size_t I = rg.begin(); I != rg.end(); ++I)
            for (int k = 0; k < sizes[I]; ++k) {
                coarse.column[coarse.start[I] + k] = cols[I * kStencil + k];
                coarse.value[coarse.start[I] + k] = vals[I * kStencil + k];
            }
    });
    coarse.finish();
}

} // namespace

struct MultigridHierarchy {
    std::vector<Level> levels; ///< may hold more than `used` (kept for their arrays)
    size_t used = 0;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarsest;
    bool direct = true;
    bool valid = false;

    void vcycle(size_t l)
    {
        Level& L = levels[l];
        if (l + 1 == used) {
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

MultigridStorage::MultigridStorage() = default;
MultigridStorage::~MultigridStorage() = default;

MultigridPreconditioner::MultigridPreconditioner(const PoissonMatrix& A, const Int32Tree& index,
                                                 MultigridStorage* storage)
    : math::pcg::Preconditioner<double>(A), mStorage(storage)
{
    if (storage && storage->mH) mH = std::move(storage->mH);
    else mH = std::make_unique<MultigridHierarchy>();
    mH->used = 0;
    mH->valid = false;
    mH->direct = true;
    const size_t n = A.numRows();
    if (mH->levels.empty()) mH->levels.emplace_back();
    Level& fine = mH->levels.front();
    fine.n = n;
    fine.cell.resize(n);
    tree::LeafManager<const Int32Tree> indexLeaves(index);
    indexLeaves.foreach([&](const Int32Tree::LeafNodeType& leaf, size_t) {
        for (auto it = leaf.cbeginValueOn(); it; ++it)
            if (*it >= 0 && size_t(*it) < n) fine.cell[size_t(*it)] = it.getCoord();
    });
    // The matrix in CSR, the diagonal first in each row.
    fine.start.resize(n + 1);
    fine.start[0] = 0;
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
    mH->used = 1;
    auto& levels = mH->levels;
    while (levels[mH->used - 1].n > kCoarsest && int(mH->used) < kMaxLevels) {
        const size_t l = mH->used - 1;
        if (levels.size() <= l + 1) levels.emplace_back();
        const int shift = int(Int32Tree::LeafNodeType::LOG2DIM) - int(l);
        coarsen(levels[l], levels[l + 1], shift);
        if (double(levels[l].n) / double(levels[l + 1].n) < kMinReduction) {
            levels[l].parent.clear();
            break;
        }
        ++mH->used;
    }
    levels[mH->used - 1].parent.clear();
    const Level& C = levels[mH->used - 1];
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

MultigridPreconditioner::~MultigridPreconditioner()
{
    if (mStorage) mStorage->mH = std::move(mH);
}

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
    for (size_t l = 0; l < mH->used; ++l) sizes.push_back(mH->levels[l].n);
    return sizes;
}

} // namespace spindrift
