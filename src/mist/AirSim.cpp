// SPDX-License-Identifier: Apache-2.0
/// @file AirSim.cpp
/// @brief The mist's air simulation and particles (see AirSim.h).
#include "mist/AirSim.h"

#include <spindrift/Simulation.h>

#include "core/Fields.h"
#include "core/MacSampler.h"
#include "core/Poisson.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <tuple>

namespace spindrift::mist {

using namespace openvdb;
using VecLeaf = Vec3fTree::LeafNodeType;

namespace {

/// Cells just above the liquid surface join the air this many cells beyond `reach`, so the
/// surface's drag acts on the air around the mist and not only under it.
constexpr int kSurfaceReach = 2;

Coord leafOrigin(const Coord& c)
{
    const Int32 mask = ~Int32(VecLeaf::DIM - 1);
    return Coord(c.x() & mask, c.y() & mask, c.z() & mask);
}

auto leafKey(const Coord& c) { return std::make_tuple(c.x(), c.y(), c.z()); }

/// SplitMix64's finaliser: a cheap, well-mixed 64-bit hash (deterministic, no global state).
uint64_t mix(uint64_t x)
{
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}
/// Uniform in [0, 1) from the top 24 bits of @a h.
float unit(uint64_t h) { return float(h >> 40) * (1.0f / 16777216.0f); }

/// Indices i < n with pred(i), ascending. Fixed blocks: the result never depends on threads.
template<typename Pred>
std::vector<size_t> select(size_t n, const Pred& pred)
{
    constexpr size_t kBlock = 4096;
    const size_t blocks = (n + kBlock - 1) / kBlock;
    std::vector<size_t> offset(blocks + 1, 0);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        size_t c = 0;
        for (size_t i = b * kBlock, e = std::min(n, i + kBlock); i < e; ++i) c += pred(i) ? 1 : 0;
        offset[b + 1] = c;
    });
    for (size_t b = 0; b < blocks; ++b) offset[b + 1] += offset[b];
    std::vector<size_t> out(offset[blocks]);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        size_t o = offset[b];
        for (size_t i = b * kBlock, e = std::min(n, i + kBlock); i < e; ++i)
            if (pred(i)) out[o++] = i;
    });
    return out;
}

/// A face is an air face when either of its cells is an air unknown.
bool isAirFace(tree::ValueAccessor<const BoolTree>& air, const Coord& voxel, int a)
{
    if (air.isValueOn(voxel)) return true;
    Coord lo = voxel;
    lo[a] -= 1;
    return air.isValueOn(lo);
}

/// Air index-space position of the face on the negative @a a side of @a voxel.
Vec3d facePosition(const Coord& voxel, int a)
{
    Vec3d f = voxel.asVec3d();
    f[a] -= 0.5;
    return f;
}

/// phi below which the surface level set still measures a distance: within one air cell, but
/// never out to the narrow band's edge, where phi saturates at its background.
float surfaceBand(const SimState& s, const Workspace& ws)
{
    return std::min(float(ws.xform->voxelSize()[0]), 0.99f * s.surface->background());
}

/// One per thread: what an air cell is, and the velocity a face toward a boundary carries.
class AirCells {
public:
    enum Kind { Air, Liquid, Solid, Wall, Open };
    enum Role { Unknown, Dirichlet, Neumann };

    AirCells(const SimState& s, const Settings& st, const Workspace& ws)
        : mState(s), mSettings(st), mAir(*ws.xform), mCells(ws.cells), mPhi(s.surface->tree()),
          mLiquidVel(s.velocity->tree())
    {
        if (s.collider) mSolid.emplace(s.collider->tree());
        if (s.colliderVelocity) mSolidVel.emplace(s.colliderVelocity->tree());
        if (ws.unknowns) mUnknown.emplace(*ws.unknowns);
    }

    Vec3d world(const Vec3d& airIndex) const { return mAir.indexToWorld(airIndex); }
    /// Liquid phi at a world position (trilinear).
    float phiAt(const Vec3d& w)
    {
        return tools::BoxSampler::sample(mPhi, mState.xform->worldToIndex(w));
    }

    /// What cell @a c is, from its centre; @a phi gets the liquid's phi there (inside the domain).
    Kind kind(const Coord& c, float* phi = nullptr)
    {
        for (int a = 0; a < 3; ++a) {
            if (c[a] < 0) return mSettings.wall[2 * a] ? Wall : Open;
            if (c[a] >= mCells[a]) return mSettings.wall[2 * a + 1] ? Wall : Open;
        }
        const Vec3d w = world(c.asVec3d());
        const Vec3d ijk = mState.xform->worldToIndex(w);
        if (mSolid && tools::BoxSampler::sample(*mSolid, ijk) < 0) return Solid;
        const float p = tools::BoxSampler::sample(mPhi, ijk);
        if (phi) *phi = p;
        return p < 0 ? Liquid : Air;
    }

    /// Unknown (an air cell of this substep), Dirichlet (the still air around them, open sides)
    /// or Neumann (liquid, colliders, walls).
    Role role(const Coord& c, Kind& k)
    {
        if (mUnknown && mUnknown->isValueOn(c)) {
            k = Air;
            return Unknown;
        }
        k = kind(c);
        return (k == Air || k == Open) ? Dirichlet : Neumann;
    }

    /// Velocity along @a a of the boundary of kind @a k at the face on the negative @a a side of
    /// @a voxel: the liquid's (one-way: the air follows it, never the reverse), the collider's,
    /// zero at walls.
    float boundaryVelocity(Kind k, const Coord& voxel, int a)
    {
        if (k == Wall) return 0.0f;
        const Vec3d ijk = mState.xform->worldToIndex(world(facePosition(voxel, a)));
        if (k == Liquid) return sampleComponent(mLiquidVel, a, ijk);
        return mSolidVel ? sampleComponent(*mSolidVel, a, ijk) : 0.0f;
    }
    /// The liquid's velocity along @a a at world position @a w.
    float liquidVelocity(const Vec3d& w, int a)
    {
        return sampleComponent(mLiquidVel, a, mState.xform->worldToIndex(w));
    }

private:
    const SimState& mState;
    const Settings& mSettings;
    const math::Transform& mAir;
    Coord mCells;
    tree::ValueAccessor<const FloatTree> mPhi;
    tree::ValueAccessor<const Vec3fTree> mLiquidVel;
    std::optional<tree::ValueAccessor<const FloatTree>> mSolid;
    std::optional<tree::ValueAccessor<const Vec3fTree>> mSolidVel;
    std::optional<tree::ValueAccessor<const BoolTree>> mUnknown;
};

/// The air's faces in the shared Poisson builder (one per thread).
struct AirFaces {
    AirCells cells;
    tree::ValueAccessor<const Vec3fTree> air;
    FaceTerm face(const Coord&, const Coord& nb, const Coord& faceVoxel, int a)
    {
        AirCells::Kind k = AirCells::Air;
        switch (cells.role(nb, k)) {
        case AirCells::Unknown: return {FaceTerm::Unknown, 1.0, double(air.getValue(faceVoxel)[a])};
        case AirCells::Dirichlet:
            return {FaceTerm::Dirichlet, 1.0, double(air.getValue(faceVoxel)[a])};
        case AirCells::Neumann: break;
        }
        return {FaceTerm::Neumann, 0.0, double(cells.boundaryVelocity(k, faceVoxel, a))};
    }
    double rhs(const Coord&, double flux) const { return -flux; }
};

/// The spray particles within reach of the air's faces (@a reach: the face voxels dilated by the
/// deposit's stencil), binned by air leaf: spray far from any mist costs one lookup.
SprayBins binSpray(const SprayView& spray, const math::Transform& air, const BoolTree& reach)
{
    struct Key {
        Coord leaf;
        int64_t id;
        size_t index;
    };
    const std::vector<size_t> idx = select(spray.size(), [&](size_t i) { return spray.isSpray(i); });
    std::vector<Key> all(idx.size());
    std::vector<uint8_t> near(idx.size(), 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, idx.size(), 1024),
                      [&](const tbb::blocked_range<size_t>& r) {
                          tree::ValueAccessor<const BoolTree> acc(reach);
                          for (size_t k = r.begin(); k != r.end(); ++k) {
                              const size_t i = idx[k];
                              const Coord c = Coord::floor(air.worldToIndex(Vec3d(spray.position(i))));
                              all[k] = {leafOrigin(c), spray.set->id[i], i};
                              near[k] = acc.isValueOn(c) ? 1 : 0;
                          }
                      });
    const std::vector<size_t> kept = select(all.size(), [&](size_t k) { return near[k] != 0; });
    std::vector<Key> keys(kept.size());
    tbb::parallel_for(size_t(0), kept.size(), [&](size_t j) { keys[j] = all[kept[j]]; });
    tbb::parallel_sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
        return std::make_tuple(a.leaf.x(), a.leaf.y(), a.leaf.z(), a.id) <
               std::make_tuple(b.leaf.x(), b.leaf.y(), b.leaf.z(), b.id);
    });
    SprayBins out;
    out.index.resize(keys.size());
    for (size_t k = 0; k < keys.size(); ++k) {
        out.index[k] = keys[k].index;
        if (out.bins.empty() || out.bins.back().origin != keys[k].leaf)
            out.bins.push_back({keys[k].leaf, k, k});
        out.bins.back().end = k + 1;
    }
    return out;
}

/// Kernel-weighted spray deposit on the faces of one air leaf: per axis, each particle spreads a
/// weight of 1 trilinearly over that axis' face lattice (as the MAC sampler reads it), so w sums
/// spray particles and m their momentum. Reads only the bins of the leaf and its 26 neighbours.
/// Returns false when no spray reaches the leaf.
bool depositSpray(const VecLeaf& leaf, const SprayView& spray, const Workspace& ws,
                  std::vector<double>& w, std::vector<double>& m)
{
    const CoordBBox box = leaf.getNodeBoundingBox();
    const int dim = int(VecLeaf::DIM);
    bool any = false;
    for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dz = -1; dz <= 1; ++dz) {
                const SprayBins::Bin* bin =
                    ws.spray.find(leaf.origin().offsetBy(dx * dim, dy * dim, dz * dim));
                if (!bin) continue;
                for (size_t k = bin->begin; k < bin->end; ++k) {
                    const size_t i = ws.spray.index[k];
                    const Vec3d p = ws.xform->worldToIndex(Vec3d(spray.position(i)));
                    const Vec3f v = spray.velocity(i);
                    for (int a = 0; a < 3; ++a) {
                        Vec3d q = p;
                        q[a] += 0.5;
                        const Coord base = Coord::floor(q);
                        const Vec3d f = q - base.asVec3d();
                        for (int corner = 0; corner < 8; ++corner) {
                            const Coord c = base.offsetBy(corner & 1, (corner >> 1) & 1, corner >> 2);
                            if (!box.isInside(c)) continue;
                            const double wt = ((corner & 1) ? f[0] : 1 - f[0]) *
                                              (((corner >> 1) & 1) ? f[1] : 1 - f[1]) *
                                              ((corner >> 2) ? f[2] : 1 - f[2]);
                            const Index n = VecLeaf::coordToOffset(c);
                            w[a * VecLeaf::SIZE + n] += wt;
                            m[a * VecLeaf::SIZE + n] += wt * v[a];
                            any = true;
                        }
                    }
                }
            }
    return any;
}

} // namespace

// ---------------------------------------------------------------------------------------------

Settings Settings::fromScene(const Scene& scene)
{
    const MistSpec& m = scene.mist;
    Settings st;
    st.coarsening = m.coarsening;
    st.sourceSpeed = m.sourceSpeed;
    st.rate = m.rate;
    st.sprayDrag = m.sprayDrag;
    st.surfaceDrag = m.surfaceDrag;
    st.particleDrag = m.particleDrag;
    st.lifetime = m.lifetime;
    st.radius = float(m.radius > 0 ? m.radius : 0.25 * scene.domain.voxelSize);
    st.maxParticles = m.maxParticles;
    st.sprayPerCell = scene.spray.targetParticlesPerCell;
    st.oneWay = scene.spray.oneWay();
    st.sphSpray = scene.spray.enabled();
    st.fps = scene.time.fps;
    const auto& g = scene.physics.gravity;
    st.gravity = Vec3f(float(g[0]), float(g[1]), float(g[2]));
    for (int i = 0; i < 6; ++i) st.wall[i] = scene.domain.boundary[i] == BoundaryType::Wall;
    st.solver = scene.solver;
    // The air only carries mist, which shows its motion, not its volume: a relative residual of
    // 1e-4 leaves a divergence no mist particle can show, at a fraction of a 1e-6 solve's cost.
    st.solver.pressureTolerance = std::max(scene.solver.pressureTolerance, 1e-4);
    return st;
}

SprayView sprayView(const SimState& s, const Settings& st, double dt)
{
    SprayView v;
    v.gravity = st.gravity;
    if (st.sphSpray) {
        v.set = &s.spray;
        v.everyKind = true;
        if (st.oneWay) v.lead = float(std::max(0.0, s.time + dt - double(s.frame) / st.fps));
    } else {
        v.set = &s.particles;
    }
    return v;
}

const SprayBins::Bin* SprayBins::find(const Coord& origin) const
{
    const auto it = std::lower_bound(bins.begin(), bins.end(), origin, [](const Bin& b, const Coord& o) {
        return leafKey(b.origin) < leafKey(o);
    });
    return it != bins.end() && it->origin == origin ? &*it : nullptr;
}

math::Transform::Ptr airTransform(const SimState& s, int coarsening)
{
    const double dxAir = s.voxelSize() * coarsening;
    const Vec3d corner = s.xform->indexToWorld(Vec3d(-0.5)); // domain.min
    math::Transform::Ptr xform = math::Transform::createLinearTransform(dxAir);
    xform->postTranslate(corner + Vec3d(0.5 * dxAir));
    return xform;
}

Coord airCells(const SimState& s, int c)
{
    // Centre (i + 1/2) c inside the domain's n cells: i < n / c - 1/2.
    Coord n;
    for (int a = 0; a < 3; ++a) n[a] = std::max(1, (2 * s.cells[a] + c - 1) / (2 * c));
    return n;
}

size_t shedMist(SimState& s, const Settings& st, const SprayView& spray, double dt)
{
    const double each = st.rate * dt;
    if (!(each > 0)) return 0;
    const float fast2 = float(st.sourceSpeed * st.sourceSpeed);
    const std::vector<size_t> fast = select(spray.size(), [&](size_t i) {
        return spray.isSpray(i) && spray.velocity(i).lengthSqr() > fast2;
    });
    if (fast.empty()) return 0;

    // Shed in an order shuffled by a hash of (id, time): the particles that take the fractional
    // remainder change every substep, and the result does not depend on the spray's storage order.
    uint64_t timeBits = 0;
    std::memcpy(&timeBits, &s.time, sizeof(timeBits));
    const uint64_t seed = mix(timeBits);
    struct Shedder {
        uint64_t key;
        int64_t id;
        size_t index;
    };
    std::vector<Shedder> order(fast.size());
    tbb::parallel_for(size_t(0), fast.size(), [&](size_t k) {
        const int64_t id = spray.set->id[fast[k]];
        order[k] = {mix(uint64_t(id) ^ seed), id, fast[k]};
    });
    tbb::parallel_sort(order.begin(), order.end(), [](const Shedder& a, const Shedder& b) {
        return a.key != b.key ? a.key < b.key : a.id < b.id;
    });

    // Shedder k owns this substep's mist [owed(k), owed(k + 1)): on average `each` particles,
    // exactly floor(carry + n each) in all, the rest carried to the next substep.
    const double carry = s.mistCarry;
    const auto owed = [&](size_t k) { return size_t(std::floor(carry + double(k) * each)); };
    const size_t total = owed(order.size());
    s.mistCarry = carry + double(order.size()) * each - double(total);
    ParticleSet& m = s.mist;
    const int64_t room = std::max<int64_t>(0, st.maxParticles - int64_t(m.size()));
    const size_t count = std::min(total, size_t(room));
    if (count == 0) return 0;

    const size_t base = m.size();
    m.position.resize(base + count);
    m.velocity.resize(base + count);
    m.radius.resize(base + count, st.radius);
    m.id.resize(base + count);
    m.kind.resize(base + count, ParticleKind::Mist);
    m.age.resize(base + count, 0.0f);
    m.buckets.clear();
    const float dx = float(s.voxelSize());
    const int64_t firstId = m.nextId;
    tbb::parallel_for(size_t(0), order.size(), [&](size_t k) {
        const size_t begin = owed(k), end = std::min(owed(k + 1), count);
        if (begin >= end) return;
        const Vec3f x = spray.position(order[k].index), v = spray.velocity(order[k].index);
        for (size_t j = begin; j < end; ++j) {
            const int64_t id = firstId + int64_t(j);
            const uint64_t h0 = mix(uint64_t(id)), h1 = mix(h0), h2 = mix(h1);
            const Vec3f jitter(unit(h0) - 0.5f, unit(h1) - 0.5f, unit(h2) - 0.5f);
            m.position[base + j] = x + dx * jitter;
            m.velocity[base + j] = v;
            m.id[base + j] = id;
        }
    });
    m.nextId += int64_t(count);
    return count;
}

void fitAir(SimState& s, const Settings& st, const SprayView& spray, Workspace& ws)
{
    ws.xform = airTransform(s, st.coarsening);
    ws.cells = airCells(s, st.coarsening);
    ws.unknowns.reset();

    // Seeds: the air cells holding a mist particle or a fast spray particle (a union of
    // per-thread trees: the same set whatever the threads).
    const BoolTree exemplar(false);
    tbb::enumerable_thread_specific<BoolTree> local(exemplar);
    const auto mark = [&](size_t n, const auto& position, const auto& take) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024),
                          [&](const tbb::blocked_range<size_t>& r) {
                              tree::ValueAccessor<BoolTree> acc(local.local());
                              for (size_t i = r.begin(); i != r.end(); ++i)
                                  if (take(i))
                                      acc.setValueOn(
                                          ws.xform->worldToIndexCellCentered(Vec3d(position(i))));
                          });
    };
    mark(s.mist.size(), [&](size_t i) { return s.mist.position[i]; }, [](size_t) { return true; });
    const float fast2 = float(st.sourceSpeed * st.sourceSpeed);
    mark(spray.size(), [&](size_t i) { return spray.position(i); },
         [&](size_t i) { return spray.isSpray(i) && spray.velocity(i).lengthSqr() > fast2; });
    BoolTree::Ptr seeds = std::make_shared<BoolTree>(false);
    local.combine_each([&](const BoolTree& t) { seeds->topologyUnion(t); });

    BoolTree::Ptr cells = std::make_shared<BoolTree>(false);
    if (!seeds->empty()) {
        tools::dilateActiveValues(*seeds, st.reach, tools::NN_FACE_EDGE_VERTEX, tools::IGNORE_TILES);
        cells = std::make_shared<BoolTree>(*seeds);
        tools::dilateActiveValues(*cells, kSurfaceReach, tools::NN_FACE_EDGE_VERTEX,
                                  tools::IGNORE_TILES);
        const float band = surfaceBand(s, ws);
        tree::LeafManager<BoolTree> leaves(*cells);
        leaves.foreach([&](BoolTree::LeafNodeType& leaf, size_t) {
            AirCells kinds(s, st, ws);
            tree::ValueAccessor<const BoolTree> inner(*seeds);
            for (auto it = leaf.beginValueOn(); it; ++it) {
                float phi = 0;
                const bool air = kinds.kind(it.getCoord(), &phi) == AirCells::Air;
                if (!air || !(inner.isValueOn(it.getCoord()) || phi < band)) it.setValueOff();
            }
        });
        tools::pruneInactive(*cells);
    }
    ws.unknowns = cells;

    // Faces: every face of an air cell (its own voxel holds the - faces, the + neighbours the
    // + faces). A face keeps its previous velocity if it was air; new faces start still.
    BoolTree faces(*cells);
    tools::dilateActiveValues(faces, 1, tools::NN_FACE, tools::IGNORE_TILES);
    Vec3fTree::Ptr faceTree = std::make_shared<Vec3fTree>(Vec3f(0.0f));
    faceTree->topologyUnion(faces);
    const Vec3fTree* previous = s.air ? &s.air->tree() : nullptr;
    tree::LeafManager<Vec3fTree> faceLeaves(*faceTree);
    faceLeaves.foreach([&](VecLeaf& leaf, size_t) {
        tree::ValueAccessor<const BoolTree> air(*cells);
        std::optional<tree::ValueAccessor<const Vec3fTree>> prev;
        if (previous) prev.emplace(*previous);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            const Vec3f u = prev ? prev->getValue(c) : Vec3f(0.0f);
            Vec3f out(0.0f);
            for (int a = 0; a < 3; ++a)
                if (isAirFace(air, c, a)) out[a] = u[a];
            it.setValue(out);
        }
    });
    s.air = makeVelocityGrid(*ws.xform);
    s.air->setTree(faceTree);
    s.air->setName("air_velocity");

    // A particle deposits on the faces of its cell's + neighbours, up to two cells on (dragAir).
    BoolTree reach(faces);
    tools::dilateActiveValues(reach, 2, tools::NN_FACE_EDGE_VERTEX, tools::IGNORE_TILES);
    ws.spray = binSpray(spray, *ws.xform, reach);
}

void dragAir(SimState& s, const Settings& st, const SprayView& spray, const Workspace& ws,
             double dt)
{
    if (!s.air || !ws.unknowns || ws.unknowns->empty()) return;
    const bool sprayDrag = st.sprayDrag > 0 && !ws.spray.bins.empty();
    const bool surfaceDrag = st.surfaceDrag > 0;
    if (!sprayDrag && !surfaceDrag) return;
    // Spray particles filling an air cell: n_t per liquid cell, coarsening^3 liquid cells.
    const double full = st.sprayPerCell * std::pow(double(st.coarsening), 3);
    const float surfaceRelax = float(1.0 - std::exp(-st.surfaceDrag * dt));
    const float band = surfaceBand(s, ws);
    tree::LeafManager<Vec3fTree> leaves(s.air->tree());
    leaves.foreach([&](VecLeaf& leaf, size_t) {
        std::vector<double> w, m;
        bool hasSpray = false;
        if (sprayDrag) {
            w.assign(3 * VecLeaf::SIZE, 0.0);
            m.assign(3 * VecLeaf::SIZE, 0.0);
            hasSpray = depositSpray(leaf, spray, ws, w, m);
        }
        AirCells cells(s, st, ws);
        tree::ValueAccessor<const BoolTree> air(*ws.unknowns);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                if (!isAirFace(air, c, a)) continue;
                const Index n = a * VecLeaf::SIZE + it.pos();
                if (hasSpray && w[n] > 0) {
                    // Sparse spray drags the air less: the rate scales with its volume fraction.
                    const double fraction = std::min(1.0, w[n] / full);
                    const double relax = 1.0 - std::exp(-st.sprayDrag * fraction * dt);
                    u[a] += float((m[n] / w[n] - u[a]) * relax);
                }
                if (surfaceDrag) {
                    const Vec3d f = cells.world(facePosition(c, a));
                    const float phi = cells.phiAt(f);
                    if (phi >= 0 && phi < band)
                        u[a] += (cells.liquidVelocity(f, a) - u[a]) * surfaceRelax;
                }
            }
            it.setValue(u);
        }
    });
}

void advectAir(SimState& s, const Workspace& ws, double dt)
{
    if (!s.air || !ws.unknowns || ws.unknowns->empty()) return;
    const Vec3fTree old(s.air->tree());
    const double toCells = dt / ws.xform->voxelSize()[0]; // m/s to cells in one step
    tree::LeafManager<Vec3fTree> leaves(s.air->tree());
    leaves.foreach([&](VecLeaf& leaf, size_t) {
        tree::ValueAccessor<const Vec3fTree> src(old);
        tree::ValueAccessor<const BoolTree> air(*ws.unknowns);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                if (!isAirFace(air, c, a)) continue;
                const Vec3d x = facePosition(c, a);
                // Faces beyond the region read as still air (the grid's background).
                u[a] = sampleComponent(src, a, x - toCells * sampleVelocity(src, x));
            }
            it.setValue(u);
        }
    });
}

void projectAir(SimState& s, const Settings& st, Workspace& ws)
{
    ws.iterations = 0;
    ws.residual = 0;
    ws.converged = true;
    if (!s.air || !ws.unknowns) return;
    const Index64 n = ws.unknowns->activeVoxelCount();
    if (n == 0) return;

    Int32Tree::Ptr index = tools::poisson::createIndexTree(*ws.unknowns);
    PoissonMatrix A{Index32(n)};
    PoissonVector b{Index32(n), 0.0};
    std::vector<uint8_t> dirichlet(n, 0);
    assemblePoisson(*index, A, b, dirichlet, [&] {
        return AirFaces{AirCells(s, st, ws), tree::ValueAccessor<const Vec3fTree>(s.air->tree())};
    });
    // An air pocket sealed by liquid and walls has no p = 0 face.
    fixNeumannBodies(A, b, dirichlet);
    PoissonVector q{Index32(n), 0.0};
    const math::pcg::State state = solvePoisson(A, b, q, st.solver, *index);
    ws.iterations = state.iterations;
    ws.residual = state.relativeError;
    ws.converged = state.success;
    if (!q.isFinite())
        throw SimulationError("the air's pressure solve produced NaN (" + std::to_string(n) +
                              " air cells)");

    // u_f -= q_hi - q_lo on faces of air cells (q = 0 in the still air around them); faces
    // toward boundaries take the boundary's velocity, as the solve assumed.
    tree::LeafManager<Vec3fTree> leaves(s.air->tree());
    leaves.foreach([&](VecLeaf& leaf, size_t) {
        AirCells cells(s, st, ws);
        tree::ValueAccessor<const Int32Tree> idx(*index);
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const Coord hi = it.getCoord();
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Coord lo = hi;
                lo[a] -= 1;
                AirCells::Kind kLo = AirCells::Air, kHi = AirCells::Air;
                const AirCells::Role rLo = cells.role(lo, kLo), rHi = cells.role(hi, kHi);
                if (rLo != AirCells::Unknown && rHi != AirCells::Unknown) {
                    u[a] = 0.0f;
                } else if (rLo == AirCells::Neumann) {
                    u[a] = cells.boundaryVelocity(kLo, hi, a);
                } else if (rHi == AirCells::Neumann) {
                    u[a] = cells.boundaryVelocity(kHi, hi, a);
                } else {
                    const double qLo = rLo == AirCells::Unknown ? q[Index32(idx.getValue(lo))] : 0.0;
                    const double qHi = rHi == AirCells::Unknown ? q[Index32(idx.getValue(hi))] : 0.0;
                    u[a] -= float(qHi - qLo);
                }
            }
            it.setValue(u);
        }
    });
}

void moveMist(SimState& s, const Settings& st, double dt)
{
    ParticleSet& m = s.mist;
    if (m.empty()) return;
    const float h = float(dt);
    const float relax = float(1.0 - std::exp(-st.particleDrag * dt));
    const float lifetime = float(st.lifetime);
    const BBoxd domain(s.xform->indexToWorld(Vec3d(-0.5)),
                       s.xform->indexToWorld(s.cells.asVec3d() - Vec3d(0.5)));
    std::vector<uint8_t> keep(m.size(), 1);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m.size(), 512),
                      [&](const tbb::blocked_range<size_t>& r) {
        std::optional<MacSampler> air;
        if (s.air) air.emplace(*s.air);
        auto phi = s.surface->getConstAccessor();
        std::optional<FloatGrid::ConstAccessor> solid;
        if (s.collider) solid.emplace(s.collider->getConstAccessor());
        for (size_t i = r.begin(); i != r.end(); ++i) {
            Vec3f& x = m.position[i];
            Vec3f& v = m.velocity[i];
            // The air outside its simulated region is still (the grid's background).
            const Vec3f u = air ? (*air)(x) : Vec3f(0.0f);
            v += relax * (u - v);
            x += h * v;
            m.age[i] += h;
            const Vec3d ijk = s.xform->worldToIndex(Vec3d(x));
            if (!(m.age[i] <= lifetime) || !domain.isInside(Vec3d(x)) ||
                tools::BoxSampler::sample(phi, ijk) < 0 ||
                (solid && tools::BoxSampler::sample(*solid, ijk) < 0))
                keep[i] = 0;
        }
    });
    if (std::find(keep.begin(), keep.end(), uint8_t(0)) != keep.end()) m.compact(keep);
    m.sortByLeaf(*s.xform);
}

} // namespace spindrift::mist
