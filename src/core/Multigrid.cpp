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

/// Rows in blocks of this many for the colouring's two parallel passes.
constexpr size_t kBlock = 4096;

/// One level. Its rows are stored red first, then black (by the parity of the cell's i + j +
/// k), each colour in the order the level was built ("build order": the PCG's rows on the
/// finest level, the aggregates' numbering below). A half-sweep then streams one contiguous
/// half of the matrix and vectors instead of every other row of all of them. Each row keeps
/// its entries in build order, so every sum is taken in the same order as over unpermuted
/// rows: the cycle's arithmetic does not depend on the storage order.
///
/// The off-diagonal entries are kept kWidth to a row (a 7-point operator has at most six, on
/// every level), a row with fewer padded with zeros against x's last element, which is always
/// zero: a fixed-length row needs no offsets, and subtracting 0 * 0 leaves a sum's bits as
/// they are.
struct Level {
    static constexpr int kWidth = 6;
    size_t n = 0;
    size_t reds = 0;         ///< rows [0, reds) are red, [reds, n) black
    Buffer<Index32> column;  ///< kWidth per row: stored rows, n where padded
    Buffer<double> value;    ///< kWidth per row: 0 where padded
    Buffer<double> diag, invDiag;
    std::vector<Coord> cell; ///< cell of each unknown (index space of this level), build order
    Buffer<Index32> order;   ///< build-order row of each stored row
    Buffer<Index32> rank;    ///< stored row of each build-order row
    Buffer<Index32> aggregate; ///< next level's build-order row of each build-order row
    Buffer<Index32> parent;  ///< next level's stored row of each stored row (empty on the coarsest)
    Buffer<Index32> childStart, children; ///< stored rows, by the next level's stored row
    Buffer<double> x, b, r;  ///< work vectors, stored order (r: the residual before restriction);
                             ///< x has one more element, the padding's zero

    /// order and rank from the cells' colours, in two parallel passes over blocks.
    void colour()
    {
        const size_t blocks = (n + kBlock - 1) / kBlock;
        std::vector<size_t> redAt(blocks + 1, 0), blackAt(blocks + 1, 0);
        auto isBlack = [&](size_t i) { return ((cell[i].x() + cell[i].y() + cell[i].z()) & 1) != 0; };
        tbb::parallel_for(size_t(0), blocks, [&](size_t k) {
            size_t r = 0;
            const size_t end = std::min(n, (k + 1) * kBlock);
            for (size_t i = k * kBlock; i < end; ++i) r += isBlack(i) ? 0 : 1;
            redAt[k + 1] = r;
            blackAt[k + 1] = end - k * kBlock - r;
        });
        for (size_t k = 0; k < blocks; ++k) {
            redAt[k + 1] += redAt[k];
            blackAt[k + 1] += blackAt[k];
        }
        reds = redAt.back();
        order.resize(n);
        rank.resize(n);
        tbb::parallel_for(size_t(0), blocks, [&](size_t k) {
            size_t nr = redAt[k], nb = reds + blackAt[k];
            for (size_t i = k * kBlock; i < std::min(n, (k + 1) * kBlock); ++i) {
                const size_t at = isBlack(i) ? nb++ : nr++;
                order[at] = Index32(i);
                rank[i] = Index32(at);
            }
        });
    }

    /// Room for n rows' entries.
    void allocate()
    {
        column.resize(n * kWidth);
        value.resize(n * kWidth);
        diag.resize(n);
    }

    void finish()
    {
        invDiag.resize(n);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) invDiag[i] = 1.0 / diag[i];
        });
        x.resize(n + 1);
        x[n] = 0;
        b.resize(n);
        r.resize(n);
    }

    /// b[i] - the off-diagonal terms of row i, in the row's order.
    double offDiagonal(size_t i, double s) const
    {
        const Index32* c = &column[i * kWidth];
        const double* v = &value[i * kWidth];
        for (int k = 0; k < kWidth; ++k) s -= v[k] * x[c[k]];
        return s;
    }

    /// One Gauss-Seidel pass over the rows [begin, end) of one colour: they share no entry, so
    /// in parallel. With @a in, each row's right-hand side is first gathered from it, and with
    /// @a out its new value scattered to it (the finest level's b and x are the PCG's r and z,
    /// in the PCG's order). With @a res, each row's residual after its update goes there, read
    /// while the row is in cache: a pass of one colour reads only the other colour, so it is
    /// the residual that a separate pass would compute.
    void relax(size_t begin, size_t end, const double* in = nullptr, double* out = nullptr,
               double* res = nullptr)
    {
        tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 512), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) {
                if (in) b[i] = in[order[i]];
                x[i] = offDiagonal(i, b[i]) * invDiag[i];
                if (out) out[order[i]] = x[i];
                if (res) res[i] = residual(i);
            }
        });
    }

    /// The red pass from x = 0: every neighbour term is zero, so x = b / diag (the sum it
    /// skips would subtract only zeros). The black rows need not be zeroed: the black pass
    /// that follows reads only red rows and writes every black one.
    void relaxRedFromZero(const double* in = nullptr)
    {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, reds, 2048), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) {
                if (in) b[i] = in[order[i]];
                x[i] = b[i] * invDiag[i];
            }
        });
    }

    void relaxRed(double* out = nullptr) { relax(0, reds, nullptr, out); }
    void relaxBlack(double* out = nullptr) { relax(reds, n, nullptr, out); }

    /// Row i's residual b - A x.
    double residual(size_t i) const { return offDiagonal(i, b[i] - diag[i] * x[i]); }
};

/// Number the aggregates (c >> 1) of @a fine's cells in the order its rows first reach them,
/// into fine.aggregate and coarse.cell. Rows follow VDB leaves, so on the finest levels the cells
/// of one aligned block of 2^shift cells (a leaf at level 0, shift 3) are one contiguous run of
/// rows, and an aggregate never leaves its block: each run numbers its own aggregates in
/// parallel, then the runs' counts are summed in order, the same numbering a serial pass
/// gives. If the runs are not so (a coarse level, or rows in another order), it is serial.
void numberAggregates(Level& fine, Level& coarse, int shift)
{
    const size_t n = fine.n;
    coarse.cell.clear();
    fine.aggregate.resize(n);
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
            fine.aggregate[i] = Index32(id);
        }
        return;
    }
    runStart.push_back(n);
    const size_t runs = runStart.size() - 1;
    const int side = 1 << (shift - 1); // aggregates across a block
    std::vector<Index32> count(runs + 1, 0);
    // First pass: local ids (in fine.aggregate) and each run's count.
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
                fine.aggregate[i] = Index32(id);
            }
            count[r + 1] = Index32(next);
        }
    });
    for (size_t r = 0; r < runs; ++r) count[r + 1] += count[r];
    coarse.cell.resize(count.back());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, runs, 16), [&](const auto& rg) {
        for (size_t r = rg.begin(); r != rg.end(); ++r)
            for (size_t i = runStart[r]; i < runStart[r + 1]; ++i) {
                const Index32 id = fine.aggregate[i] + count[r];
                fine.aggregate[i] = id;
                const Coord& c = fine.cell[i];
                coarse.cell[id] = Coord(c.x() >> 1, c.y() >> 1, c.z() >> 1);
            }
    });
}

/// The next level: cells (i >> 1, j >> 1, k >> 1), numbered in the order the fine rows reach
/// them in build order (fine rows follow VDB leaves, so aggregates stay leaf-local), operator
/// P^T A P / 2, stored by colour like every level.
/// @a shift: log2 of the aligned blocks whose rows are contiguous (3 at the finest level).
void coarsen(Level& fine, Level& coarse, int shift)
{
    numberAggregates(fine, coarse, shift);
    coarse.n = coarse.cell.size();
    coarse.colour();
    fine.parent.resize(fine.n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, fine.n, 4096), [&](const auto& rg) {
        for (size_t i = rg.begin(); i != rg.end(); ++i)
            fine.parent[i] = coarse.rank[fine.aggregate[fine.order[i]]];
    });
    // Children of each aggregate, by a counting sort on the parent over the fine rows in build
    // order (the order the restriction sums them in).
    fine.childStart.assign(coarse.n + 1, 0);
    for (size_t o = 0; o < fine.n; ++o) ++fine.childStart[coarse.rank[fine.aggregate[o]] + 1];
    for (size_t k = 0; k < coarse.n; ++k) fine.childStart[k + 1] += fine.childStart[k];
    fine.children.resize(fine.n);
    {
        Buffer<Index32> fill(fine.childStart.begin(), fine.childStart.end() - 1);
        for (size_t o = 0; o < fine.n; ++o)
            fine.children[fill[coarse.rank[fine.aggregate[o]]]++] = fine.rank[o];
    }
    // Galerkin rows: a 7-point fine stencil couples only face-adjacent blocks, so each coarse
    // row has at most six off-diagonal entries. Each entry sums its terms in the order the
    // children and their rows meet them, the diagonal's first in each row.
    coarse.allocate();
    const Index32 pad = Index32(coarse.n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, coarse.n, 256), [&](const auto& rg) {
        for (size_t I = rg.begin(); I != rg.end(); ++I) {
            Index32* c = &coarse.column[I * Level::kWidth];
            double* v = &coarse.value[I * Level::kWidth];
            int m = 0;
            double d = 0;
            auto add = [&](Index32 J, double a) {
                if (J == I) return void(d += 0.5 * a);
                int slot = 0;
                while (slot < m && c[slot] != J) ++slot;
                if (slot == m) {
                    if (m == Level::kWidth) return;  // not a 7-point operator: cannot happen
                    c[m] = J;
                    v[m++] = 0;
                }
                v[slot] += 0.5 * a;
            };
            for (Index32 k = fine.childStart[I]; k < fine.childStart[I + 1]; ++k) {
                const Index32 i = fine.children[k];
                add(fine.parent[i], fine.diag[i]);
                for (int e = 0; e < Level::kWidth; ++e) {
                    const Index32 j = fine.column[i * Level::kWidth + e];
                    if (j != fine.n) add(fine.parent[j], fine.value[i * Level::kWidth + e]);
                }
            }
            coarse.diag[I] = d;
            for (; m < Level::kWidth; ++m) c[m] = pad, v[m] = 0;
        }
    });
    coarse.finish();
}

} // namespace

struct MultigridHierarchy {
    std::vector<Level> levels; ///< may hold more than `used` (kept for their arrays)
    size_t used = 0;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarsest; ///< in build order
    Eigen::VectorXd coarsestB, coarsestX;
    bool direct = true;
    bool valid = false;

    /// x = one V-cycle on level @a l from x = 0. On the finest level, @a in is the right-hand
    /// side and @a out receives x, both in the PCG's order.
    void vcycle(size_t l, const double* in, double* out)
    {
        Level& L = levels[l];
        if (l + 1 == used) return solveCoarsest(L, in, out);
        Level& C = levels[l + 1];
        // Pre-smoothing, red then black; the black rows' residuals come with their pass,
        // the red rows' (their neighbours have changed) in one more pass over the red half.
        L.relaxRedFromZero(in);
        L.relax(L.reds, L.n, in, nullptr, L.r.data());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, L.reds, 1024), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) L.r[i] = L.residual(i);
        });
        // Restriction: each aggregate sums its cells' residuals, in build order.
        tbb::parallel_for(tbb::blocked_range<size_t>(0, C.n, 1024), [&](const auto& rg) {
            for (size_t I = rg.begin(); I != rg.end(); ++I) {
                double s = 0;
                for (Index32 k = L.childStart[I]; k < L.childStart[I + 1]; ++k)
                    s += L.r[L.children[k]];
                C.b[I] = s;
            }
        });
        vcycle(l + 1, nullptr, nullptr);
        // The correction on the red rows only: the black pass next overwrites every black one.
        tbb::parallel_for(tbb::blocked_range<size_t>(0, L.reds, 2048), [&](const auto& rg) {
            for (size_t i = rg.begin(); i != rg.end(); ++i) L.x[i] += C.x[L.parent[i]];
        });
        // Post-smoothing, black then red: the cycle is symmetric.
        L.relaxBlack(out);
        L.relaxRed(out);
    }

    void solveCoarsest(Level& L, const double* in, double* out)
    {
        if (in)
            tbb::parallel_for(tbb::blocked_range<size_t>(0, L.n, 4096), [&](const auto& rg) {
                for (size_t i = rg.begin(); i != rg.end(); ++i) L.b[i] = in[L.order[i]];
            });
        if (direct) {
            for (size_t i = 0; i < L.n; ++i) coarsestB[L.order[i]] = L.b[i];
            coarsestX = coarsest.solve(coarsestB);
            for (size_t i = 0; i < L.n; ++i) L.x[i] = coarsestX[L.order[i]];
        } else {
            // Sweeps forward then the same sweeps reversed: a symmetric approximate solve.
            std::fill(L.x.begin(), L.x.end(), 0.0);
            for (int k = 0; k < kCoarsestSweeps; ++k) L.relaxRed(), L.relaxBlack();
            for (int k = 0; k < kCoarsestSweeps; ++k) L.relaxBlack(), L.relaxRed();
        }
        if (out)
            tbb::parallel_for(tbb::blocked_range<size_t>(0, L.n, 4096), [&](const auto& rg) {
                for (size_t i = rg.begin(); i != rg.end(); ++i) out[L.order[i]] = L.x[i];
            });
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
    fine.colour();
    // The matrix by colour, each row's off-diagonal entries in the order A holds them. By A's
    // rows (one stream), each written to its stored row (one stream per colour).
    fine.allocate();
    std::atomic<bool> ok{true};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const auto& rg) {
        for (size_t o = rg.begin(); o != rg.end(); ++o) {
            const Index32 i = fine.rank[o];
            Index32* c = &fine.column[size_t(i) * Level::kWidth];
            double* v = &fine.value[size_t(i) * Level::kWidth];
            int m = 0;
            double diag = 0;
            const auto row = A.getConstRow(Index32(o));
            for (auto it = row.cbegin(); it; ++it) {
                if (it.column() == o) {
                    diag = *it;
                } else if (m == Level::kWidth || it.column() >= n) {
                    ok = false;
                } else {
                    c[m] = fine.rank[it.column()];
                    v[m++] = *it;
                }
            }
            for (; m < Level::kWidth; ++m) c[m] = Index32(n), v[m] = 0;
            fine.diag[i] = diag;
            if (!(diag > 0)) ok = false;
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
    // Factored in build order, so that its ordering and arithmetic do not depend on storage.
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(C.value.size());
    for (size_t o = 0; o < C.n; ++o) {
        const size_t i = C.rank[o];
        entries.emplace_back(Eigen::Index(o), Eigen::Index(o), C.diag[i]);
        for (size_t e = i * Level::kWidth; e < (i + 1) * Level::kWidth; ++e)
            if (C.column[e] != C.n)
                entries.emplace_back(Eigen::Index(o), Eigen::Index(C.order[C.column[e]]), C.value[e]);
    }
    Eigen::SparseMatrix<double> M(Eigen::Index(C.n), Eigen::Index(C.n));
    M.setFromTriplets(entries.begin(), entries.end());
    mH->coarsestB.resize(Eigen::Index(C.n));
    mH->coarsestX.resize(Eigen::Index(C.n));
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
    mH->vcycle(0, r.data(), z.data());
}

std::vector<size_t> MultigridPreconditioner::levelSizes() const
{
    std::vector<size_t> sizes;
    for (size_t l = 0; l < mH->used; ++l) sizes.push_back(mH->levels[l].n);
    return sizes;
}

} // namespace spindrift
