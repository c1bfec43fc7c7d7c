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
    if (scene.spray.oneWay()) {
        // One-way spray is its own set, apart from the level set's markers.
        std::swap(s.particles, s.spray);
        sph::seedInitial(s, scene);
        std::swap(s.particles, s.spray);
    } else if (scene.spray.enabled()) {
        sph::seedInitial(s, scene);
    }
    s.pressure = FloatGrid::create(0.0f);
    s.pressure->setTransform(s.xform->copy());
    s.pressure->setName("pressure");
    s.volumeTarget = liquidVolume(s);
    return s;
}

} // namespace spindrift
