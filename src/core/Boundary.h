// SPDX-License-Identifier: Apache-2.0
/// @file Boundary.h
/// @brief Classification of cells and MAC faces: liquid, air, wall, open side, collider.
///
/// One object per thread (it holds accessors). Solid faces carry the solid's velocity (zero for
/// walls and static colliders). A face is solid if either cell centre is inside the collider, or
/// if a sheet thinner than a cell lies between the two centres: their distances sum to less than
/// a cell and the collider's one-sided slopes along the axis point away from the face on both
/// sides. Faces merely parallel to a nearby surface stay free, so liquid slides along colliders
/// (free slip) but cannot leak through thin ones.
#pragma once

#include <spindrift/SimState.h>

#include <memory>

namespace spindrift {

/// A cell is liquid in the pressure solve only when its centre lies deeper than this many cells
/// inside the surface; a centre on the interface (phi = 0 up to round-off) is the interface,
/// p = 0 there. As a liquid cell it would need a ghost-fluid theta (phi_c / (phi_c - phi_air))
/// below any usable clamp, and a clamped theta puts p = 0 too far out: the cell's pressure comes
/// out clamp * rho g dx, and its neighbours on the surface row, a hair above the interface and
/// so air, then see it through theta ~ phi_c / (phi_c - phi_nb) and drive a flow of
/// clamp * g dt * phi_nb / phi_c between them, without bound as phi_c -> 0 (still water at a level
/// on cell centres reached 0.1 m/s). With the threshold no pair needs the clamp, and a cell whose
/// sign flips with round-off changes the solution by at most kMinTheta * g dt.
constexpr double kMinTheta = 1e-6;

class FluidBoundary {
public:
    FluidBoundary(const SimState& s, const Scene& scene)
        : mState(s), mPhi(s.surface->tree()), mDx(float(s.voxelSize())),
          mLiquidBelow(float(-kMinTheta * s.voxelSize()))
    {
        for (int i = 0; i < 6; ++i) mWall[i] = scene.domain.boundary[i] == BoundaryType::Wall;
        if (s.collider) mSolid = std::make_unique<Acc>(s.collider->tree());
        if (s.colliderVelocity) mSolidVel = std::make_unique<VelAcc>(s.colliderVelocity->tree());
        if (s.seaVelocity) mSeaVel = std::make_unique<VelAcc>(s.seaVelocity->tree());
    }

    float phi(const openvdb::Coord& ijk) { return mPhi.getValue(ijk); }
    float colliderPhi(const openvdb::Coord& ijk)
    {
        return mSolid ? mSolid->getValue(ijk) : std::numeric_limits<float>::max();
    }

    /// Outside the domain through a wall side.
    bool isWall(const openvdb::Coord& ijk) const
    {
        for (int a = 0; a < 3; ++a) {
            if (ijk[a] < 0 && mWall[2 * a]) return true;
            if (ijk[a] >= mState.cells[a] && mWall[2 * a + 1]) return true;
        }
        return false;
    }
    /// Outside the domain through open sides only: pressure is zero there.
    bool isOpenOutside(const openvdb::Coord& ijk) const
    {
        return !mState.inDomain(ijk) && !isWall(ijk);
    }
    /// liquid.active_depth: the still reservoir under the simulated band. The band sees it as a
    /// floor (zero velocity); it is neither liquid nor air to any solve.
    bool isReservoir(const openvdb::Coord& ijk) const
    {
        return ijk.y() < mState.reservoirTop && mState.inDomain(ijk);
    }
    bool isSolidCell(const openvdb::Coord& ijk)
    {
        return isWall(ijk) || (mSolid && mSolid->getValue(ijk) < 0) || isReservoir(ijk);
    }
    bool isLiquid(const openvdb::Coord& ijk)
    {
        return mState.inDomain(ijk) && mPhi.getValue(ijk) < mLiquidBelow &&
               !(mSolid && mSolid->getValue(ijk) < 0) && !isReservoir(ijk);
    }
    /// The face on the negative @a axis side of cell @a ijk (between ijk - e_axis and ijk).
    bool isSolidFace(const openvdb::Coord& ijk, int axis)
    {
        openvdb::Coord lo = ijk;
        lo[axis] -= 1;
        if (isWall(ijk) || isWall(lo)) return true;
        if (isReservoir(ijk) || isReservoir(lo)) return true;
        if (!mSolid) return false;
        const float a = mSolid->getValue(lo), b = mSolid->getValue(ijk);
        if (a < 0 || b < 0) return true;
        if (a + b >= mDx) return false;
        openvdb::Coord lo2 = lo, hi2 = ijk;
        lo2[axis] -= 1;
        hi2[axis] += 1;
        const float slopeLo = (a - mSolid->getValue(lo2)) / mDx;  // < 0: surface ahead (+axis)
        const float slopeHi = (mSolid->getValue(hi2) - b) / mDx;  // > 0: surface behind (-axis)
        return slopeLo < -0.5f && slopeHi > 0.5f;
    }

    /// Velocity (along @a axis) of the solid at the face on the negative @a axis side of cell
    /// @a ijk: zero at walls and static colliders, the collider's motion at moving ones, the
    /// sea's on a side that opens onto it (DomainSpec::seaSide).
    float solidVelocity(const openvdb::Coord& ijk, int axis)
    {
        openvdb::Coord lo = ijk;
        lo[axis] -= 1;
        if (isWall(ijk) || isWall(lo)) return mSeaVel ? mSeaVel->getValue(ijk)[axis] : 0.0f;
        if (!mSolidVel) return 0.0f;
        if (isReservoir(ijk) || isReservoir(lo)) return 0.0f;
        return mSolidVel->getValue(ijk)[axis];
    }

private:
    using Acc = openvdb::tree::ValueAccessor<const openvdb::FloatTree>;
    using VelAcc = openvdb::tree::ValueAccessor<const openvdb::Vec3fTree>;
    const SimState& mState;
    Acc mPhi;
    std::unique_ptr<Acc> mSolid;
    std::unique_ptr<VelAcc> mSolidVel;
    std::unique_ptr<VelAcc> mSeaVel;
    bool mWall[6];
    float mDx;
    float mLiquidBelow;  ///< phi below which a cell is liquid (-kMinTheta dx)
};

} // namespace spindrift
