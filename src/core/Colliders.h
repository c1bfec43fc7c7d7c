// SPDX-License-Identifier: Apache-2.0
/// @file Colliders.h
/// @brief The scene's colliders over time (private to the library): static shapes are unioned
/// once; moving ones (a constant velocity, keyframed rigid motion, or a VDB file sequence) are
/// placed at each substep's time, with the solid's velocity on the MAC faces of their band for
/// the Neumann condition u.n = u_solid.n.
#pragma once

#include <spindrift/SimState.h>

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <vector>

namespace spindrift {

/// Rigid placement at one time: x = R (x0 - pivot) + pivot + T, and its rate of change.
struct RigidPose {
    std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1}; ///< R, row major
    openvdb::Vec3d translation{0, 0, 0};                        ///< T (m)
    openvdb::Vec3d pivot{0, 0, 0};
    openvdb::Vec3d linearVelocity{0, 0, 0};                     ///< dT/dt (m/s)
    openvdb::Vec3d angularVelocity{0, 0, 0};                    ///< omega, world (rad/s)
    openvdb::Vec3d apply(const openvdb::Vec3d& x0) const;
    openvdb::Vec3d applyInverse(const openvdb::Vec3d& x) const;
    /// Velocity of the solid point now at world @a x.
    openvdb::Vec3d velocityAt(const openvdb::Vec3d& x) const
    {
        return linearVelocity + angularVelocity.cross(x - pivot - translation);
    }
};

/// The pose of @a shape at time @a t (identity for shapes that do not move rigidly).
RigidPose rigidPoseAt(const ShapeSpec& shape, double t);

/// The fastest translation (m/s) of any collider of @a scene during [t0, t1]: a constant
/// velocity, or the steepest keyframed translate segment overlapping the interval. The step's
/// CFL needs it ahead of the step: the face velocities placed at a step's end miss a collider
/// that starts and stops within one step (a 50 m/s paddle crossed a pool in one step unseen).
double colliderTranslationSpeed(const Scene& scene, double t0, double t1);

/// Refuse a collider sequence with missing files for the scene's frames (one line naming the
/// file) and other collider input this version cannot use.
void checkColliderInput(const Scene& scene);

/// Place the scene's colliders at time @a t into @a s (a ColliderSet used once).
void placeColliders(const Scene& scene, SimState& s, double t);

/// Continue the liquid's field into the surface's band voxels inside the colliders
/// (core/SolidExtension.h), as every advection step does: the initial shapes' own distance
/// says air in a wall that liquid touches, and the first step's change of it reads as a change
/// of volume that volume control would chase (a still pool by a collider wall kicked to 9 mm/s).
/// @a liquid is the shapes' signed distance at a point (unionDistance), which places the free
/// surface's crossings beside the colliders.
void extendSurfaceIntoColliders(SimState& s,
                                const std::function<double(const openvdb::Vec3d&)>& liquid);

class ColliderSet {
public:
    ColliderSet(const Scene& scene, const openvdb::math::Transform& xform);
    ~ColliderSet();
    bool empty() const { return mStatic == nullptr && mMoving.empty(); }
    bool anyMoving() const { return !mMoving.empty(); }

    /// Set @a s.collider to the colliders at time @a t and, if any moves,
    /// @a s.colliderVelocity to the solid's face velocities on their band.
    void place(SimState& s, double t);
    /// The window moved @a delta cells (domain.follow) and now has transform @a xform: the
    /// shapes held in index space move with it.
    void moveWindow(const openvdb::Coord& delta, const openvdb::math::Transform& xform);

private:
    struct Moving;
    openvdb::FloatGrid::Ptr levelSetAt(Moving& m, double t, openvdb::Vec3fGrid::Ptr& velocity);

    const Scene& mScene;
    openvdb::math::Transform::Ptr mXform;
    openvdb::FloatGrid::Ptr mStatic;  ///< union of the static colliders (null: none)
    std::vector<std::unique_ptr<Moving>> mMoving;
};

} // namespace spindrift
