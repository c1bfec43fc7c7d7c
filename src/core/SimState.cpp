// SPDX-License-Identifier: Apache-2.0
#include <spindrift/SimState.h>

#include <spindrift/Shapes.h>

#include "core/Colliders.h"
#include "core/Fields.h"
#include "core/Ocean.h"
#include "levelset/LevelSetAdvect.h"
#include "levelset/ParticleLevelSet.h"
#include "sph/Sph.h"

#include <openvdb/tools/Interpolation.h>

#include <cmath>

namespace spindrift {

using namespace openvdb;

math::Transform::Ptr makeSimTransform(const DomainSpec& domain)
{
    const double dx = domain.voxelSize;
    auto xform = math::Transform::createLinearTransform(dx);
    xform->postTranslate(Vec3d(domain.min[0], domain.min[1], domain.min[2]) + Vec3d(0.5 * dx));
    return xform;
}

namespace {

bool extendsThroughWalls(const ShapeSpec& s)
{
    return s.type == ShapeSpec::Type::Box || s.type == ShapeSpec::Type::Ocean;
}

/// Every face of the velocity topology takes the waves' velocity at its position.
void setOceanVelocity(SimState& s, const OceanSpec& ocean)
{
    if (ocean.waves.empty()) return;
    const OceanField sea(ocean);
    tree::LeafManager<Vec3fTree> leaves(s.velocity->tree());
    leaves.foreach([&](Vec3fTree::LeafNodeType& leaf, size_t) {
        for (auto it = leaf.beginValueOn(); it; ++it) {
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Vec3d face = it.getCoord().asVec3d();
                face[a] -= 0.5;
                const Vec3d p = s.xform->indexToWorld(face);
                u[a] += float(sea.velocity({p[0], p[1], p[2]})[a]);
            }
            it.setValue(u);
        }
    });
}

} // namespace

double exactInitialVolume(const Scene& scene)
{
    const DomainSpec& d = scene.domain;
    if (!scene.colliders.empty() || scene.liquid.initial.empty()) return -1;
    const BBoxd domain(Vec3d(d.min[0], d.min[1], d.min[2]), Vec3d(d.max[0], d.max[1], d.max[2]));
    std::vector<BBoxd> bounds;
    double exact = 0;
    for (const ShapeSpec& shape : scene.liquid.initial) {
        BBoxd b;
        if (shape.type == ShapeSpec::Type::Box) {
            b = BBoxd(Vec3d(shape.min[0], shape.min[1], shape.min[2]),
                      Vec3d(shape.max[0], shape.max[1], shape.max[2]));
            b.min() = maxComponent(b.min(), domain.min());
            b.max() = minComponent(b.max(), domain.max());
            if (!b.isSorted()) continue;  // outside the domain: no liquid
            exact += b.volume();
        } else if (shape.type == ShapeSpec::Type::Sphere) {
            const Vec3d c(shape.center[0], shape.center[1], shape.center[2]);
            b = BBoxd(c - Vec3d(shape.radius), c + Vec3d(shape.radius));
            if (!domain.isInside(b)) return -1;
            exact += 4.0 / 3.0 * M_PI * std::pow(shape.radius, 3);
        } else {
            return -1;
        }
        for (const BBoxd& other : bounds)
            if (other.hasOverlap(b)) return -1;
        bounds.push_back(b);
    }
    return exact > 0 ? exact : -1;
}

namespace {

/// Move the band's surface out by @a shift (m, negative: in).
FloatGrid::Ptr shiftedSurface(const FloatGrid& surface, double shift)
{
    FloatGrid::Ptr g = surface.deepCopy();
    tree::LeafManager<FloatTree> leaves(g->tree());
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        for (auto it = leaf.beginValueOn(); it; ++it) it.setValue(float(*it - shift));
    });
    return g;
}

/// Shift the initial surface by the fraction of a cell (at most half) that makes it hold the
/// shapes' exact volume, when its samples miss more than 1 % of it: sampled at cell centres, a
/// sheet one cell thick holds 63 % of itself, and volume control would hold that, or push the
/// rest in at its fastest rate (kinetic energy from nowhere). Resolved shapes (edges and
/// corners rounded by a tenth of a percent) are left as sampled. Bisection: the measured volume
/// grows with the shift in steps of 1/64 of a cell, which stall a secant. Returns the share
/// held before.
double holdExactVolume(SimState& s, double exact)
{
    const double held = liquidVolume(s) / exact;
    if (std::abs(held - 1) <= 0.01) return held;
    const FloatGrid::Ptr original = s.surface;
    const double dx = s.voxelSize();
    double lo = held < 1 ? 0 : -0.5 * dx, hi = held < 1 ? 0.5 * dx : 0;
    for (int k = 0; k < 12; ++k) {  // 2^-12 of half a cell: below the measure's steps
        const double mid = 0.5 * (lo + hi);
        s.surface = shiftedSurface(*original, mid);
        (liquidVolume(s) < exact ? lo : hi) = mid;
    }
    s.surface = shiftedSurface(*original, 0.5 * (lo + hi));
    s.surface->setName("surface");
    return held;
}

} // namespace

SimState makeInitialState(const Scene& scene)
{
    openvdb::initialize();  // registers the grid and attribute types the cache writes
    checkColliderInput(scene);
    SimState s;
    const DomainSpec& d = scene.domain;
    s.xform = makeSimTransform(d);
    for (int a = 0; a < 3; ++a)
        s.cells[a] = int(std::lround((d.max[a] - d.min[a]) / d.voxelSize));
    const BBoxd domainBox(Vec3d(d.min[0], d.min[1], d.min[2]), Vec3d(d.max[0], d.max[1], d.max[2]));

    // A liquid box that reaches a wall is extended through it (and the domain clip is pushed
    // out at walls), so walls are never mistaken for a liquid surface: the level set meets a
    // wall at a right angle, as the advection's ghost cells keep it. Open sides clip.
    const double pad = (kLevelSetHalfWidth + 2) * d.voxelSize;
    std::vector<ShapeSpec> liquid = scene.liquid.initial;
    BBoxd clip = domainBox;
    for (int a = 0; a < 3; ++a) {
        if (d.boundary[2 * a] == BoundaryType::Wall) {
            clip.min()[a] -= pad;
            for (ShapeSpec& shape : liquid)
                if (extendsThroughWalls(shape) && shape.min[a] <= d.min[a])
                    shape.min[a] = d.min[a] - pad;
        }
        if (d.boundary[2 * a + 1] == BoundaryType::Wall) {
            clip.max()[a] += pad;
            for (ShapeSpec& shape : liquid)
                if (extendsThroughWalls(shape) && shape.max[a] >= d.max[a])
                    shape.max[a] = d.max[a] + pad;
        }
    }
    // liquid.active_depth: the ocean is simulated as a slab whose bottom face lies in the rows of
    // the still reservoir (stages/Reservoir.cpp).
    s.reservoirTop = reservoirTopRow(scene);
    if (s.reservoirTop > 0)
        for (ShapeSpec& shape : liquid)
            if (shape.type == ShapeSpec::Type::Ocean)
                shape.min[1] = reservoirBottomFace(scene, s.reservoirTop);
    s.surface = unionOfShapes(liquid, *s.xform, kLevelSetHalfWidth, &clip);
    outsideBeyond(s.surface->tree(), s.cellBox());
    s.surface->setName("surface");
    placeColliders(scene, s, 0.0);
    if (s.collider) extendSurfaceIntoColliders(s, unionDistance(liquid, *s.xform, kLevelSetHalfWidth, &clip));
    if (const double exact = exactInitialVolume(scene); exact > 0)
        s.initialVolumeHeld = holdExactVolume(s, exact);

    s.velocity = makeVelocityGrid(*s.xform);
    fitVelocityTopology(s, extrapolationCells(scene));
    for (const ShapeSpec& shape : scene.liquid.initial)
        if (shape.type == ShapeSpec::Type::Ocean) setOceanVelocity(s, shape.ocean);
    // Initial velocities: every face inside a moving shape takes the shape's velocity.
    for (const ShapeSpec& shape : scene.liquid.initial) {
        const Vec3f v(float(shape.velocity[0]), float(shape.velocity[1]),
                      float(shape.velocity[2]));
        if (v == Vec3f(0.0f)) continue;
        FloatGrid::Ptr ls = shapeToLevelSet(shape, *s.xform, kLevelSetHalfWidth);
        auto acc = ls->getConstAccessor();
        for (auto it = s.velocity->beginValueOn(); it; ++it) {
            Vec3f u = *it;
            for (int a = 0; a < 3; ++a) {
                Vec3d face = it.getCoord().asVec3d();
                face[a] -= 0.5;
                if (tools::BoxSampler::sample(acc, face) < 0) u[a] = v[a];
            }
            it.setValue(u);
        }
    }
    if (scene.pls.enabled) {
        seedMarkers(*s.surface, s.cellBox(), s.particles,
                    PlsSettings::fromScene(scene), /*seed=*/0, s.collider.get());
        s.particles.sortByLeaf(*s.xform);
        imposeReservoir(s, scene);
    }
    if (scene.spray.enabled()) sph::seedInitial(s, scene); // into s.spray, apart from the markers
    s.pressure = FloatGrid::create(0.0f);
    s.pressure->setTransform(s.xform->copy());
    s.pressure->setName("pressure");
    s.volumeTarget = liquidVolume(s);
    return s;
}

} // namespace spindrift
