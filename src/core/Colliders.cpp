// SPDX-License-Identifier: Apache-2.0
/// @file Colliders.cpp
/// @brief Colliders at a time: static union, rigidly placed shapes, interpolated VDB sequences,
/// and the solid's face velocities (see Colliders.h).
#include "core/Colliders.h"

#include "core/Fields.h"
#include "core/SolidExtension.h"
#include "core/Window.h"
#include "levelset/Normalize.h"

#include <spindrift/Assets.h>
#include <spindrift/Shapes.h>

#include <openvdb/math/Operators.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>

namespace spindrift {

using namespace openvdb;
using LeafT = FloatTree::LeafNodeType;

// ---------------------------------------------------------------------------------------------
// Rigid motion

Vec3d RigidPose::apply(const Vec3d& x0) const
{
    const Vec3d r = x0 - pivot;
    const auto& R = rotation;
    return Vec3d(R[0] * r[0] + R[1] * r[1] + R[2] * r[2], R[3] * r[0] + R[4] * r[1] + R[5] * r[2],
                 R[6] * r[0] + R[7] * r[1] + R[8] * r[2]) + pivot + translation;
}

Vec3d RigidPose::applyInverse(const Vec3d& x) const
{
    const Vec3d r = x - pivot - translation;
    const auto& R = rotation; // R^-1 = R^T
    return Vec3d(R[0] * r[0] + R[3] * r[1] + R[6] * r[2], R[1] * r[0] + R[4] * r[1] + R[7] * r[2],
                 R[2] * r[0] + R[5] * r[1] + R[8] * r[2]) + pivot;
}

namespace {

/// Beyond the domain's walls the colliders copy their last cell (the ghost-cell rule the level
/// set follows there, LevelSetAdvect.h): a collider standing on the floor continues through it,
/// as a liquid box reaching a wall does. Ended at the wall, it had a face along the floor with
/// the outside below it, and the liquid's field continued into its bottom cells read the ghost
/// row under the floor: the initial state's ghosts (the shapes' air) and the advection's (a copy
/// of the last cell) gave two continuations, and a 1.5-cell wall on the floor between pools at
/// two levels changed the measured volume by 0.04 % in the first step, which volume control
/// answered at 1.9e-3 m/s.
void continueThroughWalls(FloatTree& tree, const CoordBBox& domain, const DomainSpec& d)
{
    bool wall[6];
    for (int i = 0; i < 6; ++i) wall[i] = d.boundary[i] == BoundaryType::Wall;
    std::vector<FloatTree::LeafNodeType*> straddling;
    for (auto leaf = tree.beginLeaf(); leaf; ++leaf)
        if (!domain.isInside(leaf->getNodeBoundingBox())) straddling.push_back(&*leaf);
    // Each ghost reads a cell inside the domain, which no leaf here changes.
    tbb::parallel_for(size_t(0), straddling.size(), [&](size_t n) {
        FloatTree::LeafNodeType& leaf = *straddling[n];
        tree::ValueAccessor<const FloatTree> acc(tree);
        for (auto it = leaf.beginValueAll(); it; ++it) {
            const Coord c = it.getCoord();
            if (domain.isInside(c)) continue;
            Coord in = c;
            bool open = false;
            for (int a = 0; a < 3 && !open; ++a) {
                if (c[a] < domain.min()[a]) {
                    open = !wall[2 * a];
                    in[a] = domain.min()[a];
                } else if (c[a] > domain.max()[a]) {
                    open = !wall[2 * a + 1];
                    in[a] = domain.max()[a];
                }
            }
            if (open) continue;
            it.setValue(acc.getValue(in));
        }
    });
}

Eigen::Quaterniond keyRotation(const std::array<double, 5>& k)
{
    const Eigen::Vector3d axis = Eigen::Vector3d(k[1], k[2], k[3]).normalized();
    return Eigen::Quaterniond(Eigen::AngleAxisd(k[4] * M_PI / 180.0, axis));
}

/// The segment of @a keys holding @a t: index of its first key and the fraction into it; held
/// (fraction 0 on the end key, zero rate) before the first and after the last key.
template<typename Keys>
std::pair<size_t, double> segmentAt(const Keys& keys, double t, bool& moving)
{
    moving = false;
    if (keys.size() < 2 || t <= keys.front()[0]) return {0, 0.0};
    if (t >= keys.back()[0]) return {keys.size() - 1, 0.0};
    size_t i = 0;
    while (keys[i + 1][0] <= t) ++i;
    moving = true;
    return {i, (t - keys[i][0]) / (keys[i + 1][0] - keys[i][0])};
}

} // namespace

double colliderTranslationSpeed(const Scene& scene, double t0, double t1)
{
    double fastest = 0;
    for (const ShapeSpec& c : scene.colliders) {
        if (c.velocityGiven && c.motion.empty()) {
            fastest = std::max(fastest, Vec3d(c.velocity[0], c.velocity[1], c.velocity[2]).length());
            continue;
        }
        const auto& keys = c.motion.translate;
        for (size_t i = 0; i + 1 < keys.size(); ++i) {
            const auto& a = keys[i];
            const auto& b = keys[i + 1];
            if (b[0] <= a[0] || b[0] < t0 || a[0] > t1) continue;
            const Vec3d d(b[1] - a[1], b[2] - a[2], b[3] - a[3]);
            fastest = std::max(fastest, d.length() / (b[0] - a[0]));
        }
    }
    return fastest;
}

RigidPose rigidPoseAt(const ShapeSpec& shape, double t)
{
    RigidPose pose;
    if (shape.velocityGiven && shape.motion.empty()) {
        const Vec3d v(shape.velocity[0], shape.velocity[1], shape.velocity[2]);
        pose.translation = v * t;
        pose.linearVelocity = v;
        return pose;
    }
    const RigidMotion& m = shape.motion;
    pose.pivot = Vec3d(m.pivot[0], m.pivot[1], m.pivot[2]);
    if (!m.translate.empty()) {
        bool moving;
        const auto [i, f] = segmentAt(m.translate, t, moving);
        const auto& a = m.translate[i];
        const auto& b = m.translate[std::min(i + 1, m.translate.size() - 1)];
        for (int c = 0; c < 3; ++c) {
            pose.translation[c] = (1 - f) * a[c + 1] + f * b[c + 1];
            if (moving) pose.linearVelocity[c] = (b[c + 1] - a[c + 1]) / (b[0] - a[0]);
        }
    }
    if (!m.rotate.empty()) {
        bool moving;
        const auto [i, f] = segmentAt(m.rotate, t, moving);
        const Eigen::Quaterniond qa = keyRotation(m.rotate[i]);
        Eigen::Quaterniond qb = keyRotation(m.rotate[std::min(i + 1, m.rotate.size() - 1)]);
        if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs(); // slerp's short way, and omega's
        const Eigen::Matrix3d R = qa.slerp(f, qb).toRotationMatrix();
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) pose.rotation[3 * r + c] = R(r, c);
        if (moving) {
            // Slerp turns at a constant rate about the world axis of qb qa^-1.
            const Eigen::AngleAxisd step(qb * qa.inverse());
            const double dt = m.rotate[i + 1][0] - m.rotate[i][0];
            const Eigen::Vector3d w = step.axis() * (step.angle() / dt);
            pose.angularVelocity = Vec3d(w[0], w[1], w[2]);
        }
    }
    return pose;
}

// ---------------------------------------------------------------------------------------------
// Placement

namespace {

FloatGrid::Ptr emptyLevelSet(const math::Transform& xform, float background)
{
    FloatGrid::Ptr g = FloatGrid::create(background);
    g->setTransform(xform.copy());
    g->setGridClass(GRID_LEVEL_SET);
    return g;
}

/// Clamp every active voxel of @a tree to the band (|phi| < background), prune and flood fill.
void finishLevelSet(FloatTree& tree)
{
    const float bg = tree.background();
    tree::LeafManager<FloatTree> leaves(tree);
    leaves.foreach([&](LeafT& leaf, size_t) {
        for (auto it = leaf.beginValueOn(); it; ++it)
            if (!(std::abs(*it) < bg)) leaf.setValueOff(it.pos(), *it < 0 ? -bg : bg);
    });
    tools::pruneLevelSet(tree);
    tools::signedFloodFill(tree);
}

/// @a base (at rest, in the sim transform, band wider than @a band) moved by @a pose: each
/// voxel of the leaves the moved band reaches samples the base where it came from. Distances
/// are kept by rigid motion, so the result is a level set again.
FloatGrid::Ptr placeRigid(const FloatGrid& base, const RigidPose& pose, float band)
{
    const math::Transform& xf = base.transform();
    FloatGrid::Ptr out = emptyLevelSet(xf, band);
    FloatTree& tree = out->tree();
    for (auto leaf = base.tree().cbeginLeaf(); leaf; ++leaf) {
        const CoordBBox b = leaf->getNodeBoundingBox();
        BBoxd moved;
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3d c((corner & 1) ? b.max().x() + 1 : b.min().x() - 1,
                          (corner & 2) ? b.max().y() + 1 : b.min().y() - 1,
                          (corner & 4) ? b.max().z() + 1 : b.min().z() - 1);
            moved.expand(xf.worldToIndex(pose.apply(xf.indexToWorld(c))));
        }
        const Coord lo = Coord::floor(moved.min()), hi = Coord::ceil(moved.max());
        const int d = int(LeafT::DIM);
        for (int x = lo.x() & ~(d - 1); x <= hi.x(); x += d)
            for (int y = lo.y() & ~(d - 1); y <= hi.y(); y += d)
                for (int z = lo.z() & ~(d - 1); z <= hi.z(); z += d) tree.touchLeaf(Coord(x, y, z));
    }
    tree::LeafManager<FloatTree> leaves(tree);
    leaves.foreach([&](LeafT& leaf, size_t) {
        tree::ValueAccessor<const FloatTree> acc(base.tree());
        for (Index i = 0; i < LeafT::SIZE; ++i) {
            const Coord ijk = leaf.offsetToGlobalCoord(i);
            const Vec3d from = xf.worldToIndex(pose.applyInverse(xf.indexToWorld(ijk)));
            const float v = tools::BoxSampler::sample(acc, from);
            if (std::abs(v) < band) leaf.setValueOn(i, v);
            else leaf.setValueOff(i, v < 0 ? -band : band);
        }
    });
    finishLevelSet(tree);
    return out;
}

/// A velocity grid over @a collider's band with @a faceVelocity(face world position, axis).
template<typename F>
Vec3fGrid::Ptr bandFaceVelocity(const FloatGrid& collider, const F& faceVelocity)
{
    Vec3fGrid::Ptr vel = makeVelocityGrid(collider.transform());
    vel->setName("collider_velocity");
    vel->tree().topologyUnion(collider.tree());
    const math::Transform& xf = collider.transform();
    tree::LeafManager<Vec3fTree> leaves(vel->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        auto f = faceVelocity;  // per-thread copy (it may hold accessors)
        for (auto it = leaf.beginValueOn(); it; ++it) {
            Vec3f u;
            for (int a = 0; a < 3; ++a) {
                Vec3d face = it.getCoord().asVec3d();
                face[a] -= 0.5;
                u[a] = float(f(it.getCoord(), xf.indexToWorld(face), a));
            }
            it.setValue(u);
        }
    });
    return vel;
}

} // namespace

struct ColliderSet::Moving {
    const ShapeSpec* spec = nullptr;
    FloatGrid::Ptr base;                   ///< rigid: the shape at rest
    std::map<int, FloatGrid::Ptr> frames;  ///< sequence: loaded files by number
};

void checkColliderInput(const Scene& scene)
{
    for (const ShapeSpec& c : scene.colliders) {
        if (!c.isSequence()) continue;
        // Frame f of the run ends at t = f / fps, which needs file number start + f.
        for (int f = 0; f <= scene.time.frames; ++f) {
            const std::string file = c.sequenceFile(c.startFrame + f);
            std::error_code ec;
            if (!std::filesystem::is_regular_file(file, ec))
                throw InputError(c.jsonPath + ".file: no such file " + file + " (frame " +
                                 std::to_string(f) + " of the run needs file number " +
                                 std::to_string(c.startFrame + f) + ")");
        }
    }
}

ColliderSet::ColliderSet(const Scene& scene, const math::Transform& xform)
    : mScene(scene), mXform(xform.copy())
{
    std::vector<ShapeSpec> still;
    for (const ShapeSpec& c : scene.colliders) {
        if (!c.moves()) {
            still.push_back(c);
            continue;
        }
        auto m = std::make_unique<Moving>();
        m->spec = &c;
        // One voxel more than the band, so samples near its edge still see true distances.
        if (!c.isSequence()) m->base = shapeToLevelSet(c, xform, kLevelSetHalfWidth + 1.0f);
        mMoving.push_back(std::move(m));
    }
    if (!still.empty()) mStatic = unionOfShapes(still, xform, kLevelSetHalfWidth);
}

ColliderSet::~ColliderSet() = default;

void ColliderSet::moveWindow(const Coord& delta, const math::Transform& xform)
{
    mXform = xform.copy();
    if (mStatic) shiftIndexSpace(*mStatic, delta, xform);
    for (auto& m : mMoving) {
        if (m->base) shiftIndexSpace(*m->base, delta, xform);
        for (auto& [n, g] : m->frames) shiftIndexSpace(*g, delta, xform);
    }
}

FloatGrid::Ptr ColliderSet::levelSetAt(Moving& m, double t, Vec3fGrid::Ptr& velocity)
{
    const double dx = mXform->voxelSize()[0];
    const float band = float(kLevelSetHalfWidth * dx);
    const ShapeSpec& spec = *m.spec;
    if (!spec.isSequence()) {
        const RigidPose pose = rigidPoseAt(spec, t);
        FloatGrid::Ptr g = placeRigid(*m.base, pose, band);
        velocity = bandFaceVelocity(
            *g, [pose](const Coord&, const Vec3d& x, int a) { return pose.velocityAt(x)[a]; });
        return g;
    }

    // A sequence: file number start + t fps, linear between files.
    const double number = spec.startFrame + t * mScene.time.fps;
    const int n0 = int(std::floor(number + 1e-9));
    const double f = std::max(0.0, number - n0);
    auto frame = [&](int n) -> const FloatGrid& {
        auto it = m.frames.find(n);
        if (it == m.frames.end()) {
            ShapeSpec one = spec;
            one.file = spec.sequenceFile(n);
            it = m.frames.emplace(n, loadLevelSetAsset(one, *mXform, kLevelSetHalfWidth)).first;
        }
        return *it->second;
    };
    const FloatGrid& a = frame(n0);
    const FloatGrid* b = f > 1e-9 ? &frame(n0 + 1) : nullptr;
    for (auto it = m.frames.begin(); it != m.frames.end();) // keep only the two in use
        it = it->first < n0 ? m.frames.erase(it) : std::next(it);

    FloatGrid::Ptr g = a.deepCopy();
    if (b) {
        g->tree().topologyUnion(b->tree());
        tree::LeafManager<FloatTree> leaves(g->tree());
        leaves.foreach([&](LeafT& leaf, size_t) {
            tree::ValueAccessor<const FloatTree> A(a.tree()), B(b->tree());
            for (auto it = leaf.beginValueOn(); it; ++it)
                it.setValue(float((1 - f) * A.getValue(it.getCoord()) +
                                  f * B.getValue(it.getCoord())));
        });
        finishLevelSet(g->tree());
    }
    if (spec.velocityGiven) {
        const Vec3d v(spec.velocity[0], spec.velocity[1], spec.velocity[2]);
        velocity = bandFaceVelocity(*g, [v](const Coord&, const Vec3d&, int ax) { return v[ax]; });
        return g;
    }
    // The surface's normal speed from the level set equation: phi_t + v.grad(phi) = 0, so
    // v = -phi_t grad(phi) / |grad(phi)|^2, with phi_t between the two files. Only where both
    // files hold a true distance (inside both bands); zero elsewhere.
    const FloatGrid& next = b ? *b : frame(n0 + 1 <= spec.startFrame + mScene.time.frames
                                               ? n0 + 1 : n0);
    const double fps = mScene.time.fps;
    struct SurfaceSpeed {
        tree::ValueAccessor<const FloatTree> A, B, phi;
        float bg;
        double dx, fps;
        Vec3d cell(const Coord& c)
        {
            const float a = A.getValue(c), b = B.getValue(c);
            if (!(std::abs(a) < bg && std::abs(b) < bg)) return Vec3d(0.0);
            Vec3d grad;
            for (int ax = 0; ax < 3; ++ax) {
                Coord p = c, m = c;
                p[ax] += 1;
                m[ax] -= 1;
                grad[ax] = (phi.getValue(p) - phi.getValue(m)) / (2 * dx);
            }
            const double g2 = grad.lengthSqr();
            if (g2 < 0.25) return Vec3d(0.0);  // a kink (medial axis): no reliable normal
            return grad * (-(b - a) * fps / g2);
        }
        double operator()(const Coord& ijk, const Vec3d&, int ax)
        {
            Coord lo = ijk;
            lo[ax] -= 1;
            return 0.5 * (cell(ijk)[ax] + cell(lo)[ax]);
        }
    };
    velocity = bandFaceVelocity(*g, SurfaceSpeed{tree::ValueAccessor<const FloatTree>(a.tree()),
                                                 tree::ValueAccessor<const FloatTree>(next.tree()),
                                                 tree::ValueAccessor<const FloatTree>(g->tree()),
                                                 band, dx, fps});
    return g;
}

void placeColliders(const Scene& scene, SimState& s, double t)
{
    if (scene.colliders.empty()) return;
    ColliderSet(scene, *s.xform).place(s, t);
}

namespace {

/// The voxels beside a crossing of the free surface (a sign change to a neighbour outside the
/// colliders) that @a exact does not hold take the distance those crossings give and join
/// @a exact: 1 / sqrt(sum over axes of 1 / d_a^2), with d_a the nearer crossing on axis a as a
/// fraction of a cell (fast sweeping's seed, exact for a plane). The crossing's place comes from
/// the shapes themselves (@a liquid): beside a face that ends on a collider the voxels measure
/// to that face, and the crossing between two of them was off by up to 0.1 dx (the column
/// beside a wall between pools at odd fractions then sloshed at 0.02-0.4 m/s).
void holdFreeSurfaceCrossings(FloatGrid& phi, const FloatTree& solidTree, const BoolTree& near,
                              BoolTree& exact, double onFace,
                              const std::function<double(const Vec3d&)>& liquid)
{
    std::vector<std::pair<Coord, float>> seeds;
    {
        tree::ValueAccessor<const FloatTree> value(phi.tree());
        tree::ValueAccessor<const FloatTree> solid(solidTree);
        tree::ValueAccessor<const BoolTree> inNear(near), held(exact);
        const math::Transform& xform = phi.transform();
        const double dx = phi.voxelSize()[0];
        const float band = phi.background();
        const auto outside = [&](const Coord& c) { return solid.getValue(c) >= float(onFace); };
        for (auto leaf = phi.tree().cbeginLeaf(); leaf; ++leaf) {
            if (!inNear.isValueOn(leaf->origin())) continue;
            for (auto it = leaf->cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                const float v = *it;
                if (held.isValueOn(c) || !outside(c) || std::abs(v) >= band) continue;
                const Vec3d from = xform.indexToWorld(c);
                const bool inside = v < 0;  // the voxel's side, as the grid says
                double inverse = 0;
                for (int a = 0; a < 3; ++a) {
                    double nearest = 2;  // the nearer crossing on this axis, as a fraction
                    for (int side = -1; side <= 1; side += 2) {
                        Coord n = c;
                        n[a] += side;
                        if (!value.isValueOn(n) || !outside(n) || (value.getValue(n) < 0) == (v < 0))
                            continue;
                        Vec3d step(0.0);
                        step[a] = side * dx;
                        double lo = 0, hi = 1; // the grid's sides at the ends: a shape's
                                                // surface through a voxel centre is +-0 there
                        for (int i = 0; i < 24; ++i) {  // bisection: 6e-8 of a cell
                            const double mid = 0.5 * (lo + hi);
                            ((liquid(from + mid * step) < 0) == inside ? lo : hi) = mid;
                        }
                        nearest = std::min(nearest, 0.5 * (lo + hi));
                    }
                    if (nearest <= 1) inverse += 1.0 / std::max(nearest * nearest, 1e-12);
                }
                if (inverse == 0) continue;
                const float seed = float((inside ? -dx : dx) / std::sqrt(inverse));
                // A value that already places the crossing within 1e-4 dx is the shapes' own
                // distance to it: kept as it is, not moved by the bisection's round-off.
                seeds.emplace_back(c, std::abs(seed - v) < 1e-4f * float(dx) ? v : seed);
            }
        }
    }
    tree::ValueAccessor<FloatTree> value(phi.tree());
    tree::ValueAccessor<BoolTree> held(exact);
    for (const auto& [c, v] : seeds) {
        value.setValueOn(c, v);
        held.setValueOn(c);
    }
}

} // namespace

void extendSurfaceIntoColliders(SimState& s, const std::function<double(const Vec3d&)>& liquid)
{
    // Cells centred on a collider's face count as inside it: a liquid shape that ends on the
    // face (a box up to a wall through a column of cell centres) gives them phi = 0, a column
    // of air between the liquid and the wall that the water then fell into at 0.8-1.6 m/s.
    if (!s.collider) return;
    extendIntoSolid(s.surface->tree(), s.collider->tree(), s.voxelSize(), 1e-3);
    // The shapes' own distance also measures to faces that end on a collider (a pool up to a
    // wall is -0.5 dx beside it where the still surface says -1), and the first steps'
    // reinitialisation straightened it out: a change of measure of 5e-5 that volume control
    // answered with 2-5e-4 m/s beside thin walls. Settled here (6 rounds of 3 iterations, 5.4
    // cells of pseudo-time), the first step's change is 1e-7 m/s. Only the leaves within a leaf
    // of a collider's band voxels take part: over the whole band an ocean started 0.4 s later.
    BoolTree near(false);
    {
        tree::ValueAccessor<const FloatTree> solid(s.collider->tree());
        const int size = int(FloatTree::LeafNodeType::DIM);
        for (auto leaf = s.surface->tree().cbeginLeaf(); leaf; ++leaf) {
            bool touches = false;
            for (auto it = leaf->cbeginValueOn(); it && !touches; ++it)
                touches = solid.getValue(it.getCoord()) < 0;
            if (touches)
                near.fill(CoordBBox(leaf->origin() - Coord(size),
                                    leaf->origin() + Coord(2 * size - 1)),
                          true, true);
        }
    }
    // A voxel whose nearest point on the shapes' surface (x - phi grad phi) lies clear of the
    // colliders holds a true distance to the free surface: the settling keeps it, and only the
    // voxels that measured to a face against a collider take their values from it. Settled
    // with the rest, the surface voxel beside such a face moved with its deep neighbour's
    // correction (0.09 dx beside a 1.5-cell wall between pools at odd fractions, which the
    // first projection answered at 3.6e-2 m/s).
    BoolTree exact(false);
    {
        tree::ValueAccessor<const FloatTree> phi(s.surface->tree());
        tree::ValueAccessor<const FloatTree> solid(s.collider->tree());
        tree::ValueAccessor<const BoolTree> inNear(near);
        tree::ValueAccessor<BoolTree> mark(exact);
        const double dx = s.voxelSize(), clear = 0.5 * dx;
        for (auto leaf = s.surface->tree().cbeginLeaf(); leaf; ++leaf) {
            if (!inNear.isValueOn(leaf->origin())) continue;
            for (auto it = leaf->cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                if (solid.getValue(c) < clear || std::abs(*it) >= phi.tree().background()) continue;
                Vec3d g = math::ISGradient<math::CD_2ND>::result(phi, c);
                if (!(g.length() > 1e-6)) continue;
                g.normalize();
                const Vec3d nearest = c.asVec3d() - (double(*it) / dx) * g;
                if (tools::BoxSampler::sample(solid, nearest) >= clear) mark.setValueOn(c);
            }
        }
    }
    holdFreeSurfaceCrossings(*s.surface, s.collider->tree(), near, exact, 1e-3 * s.voxelSize(),
                             liquid);
    for (int round = 0; round < 6; ++round) {
        BoolTree continued(false);
        extendIntoSolid(s.surface->tree(), s.collider->tree(), s.voxelSize(), 0.0, &continued);
        continued.topologyUnion(exact);
        normalizeLevelSet(*s.surface, int(LEVEL_SET_HALF_WIDTH), &near, &continued,
                          kNormalizeTolerance, &s.collider->tree());
    }
    extendIntoSolid(s.surface->tree(), s.collider->tree(), s.voxelSize());
}

void ColliderSet::place(SimState& s, double t)
{
    const float band = float(kLevelSetHalfWidth * s.voxelSize());
    FloatGrid::Ptr all = mStatic ? mStatic->deepCopy() : emptyLevelSet(*mXform, band);
    Vec3fGrid::Ptr velocity;
    for (auto& m : mMoving) {
        Vec3fGrid::Ptr v;
        FloatGrid::Ptr g = levelSetAt(*m, t, v);
        if (!velocity) {
            velocity = v;
        } else {
            // Where colliders overlap, the face takes the velocity of the one it is deeper in.
            auto acc = velocity->getAccessor();
            auto own = g->getConstAccessor();
            auto sofar = all->getConstAccessor();
            for (auto it = v->cbeginValueOn(); it; ++it)
                if (own.getValue(it.getCoord()) < sofar.getValue(it.getCoord()))
                    acc.setValue(it.getCoord(), *it);
        }
        tools::csgUnion(all->tree(), g->tree());
    }
    continueThroughWalls(all->tree(), s.cellBox(), mScene.domain);
    all->setName("collider");
    s.collider = all;
    s.colliderVelocity = velocity;
}

} // namespace spindrift
