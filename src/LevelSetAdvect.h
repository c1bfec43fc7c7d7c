// SPDX-License-Identifier: Apache-2.0
/// @file LevelSetAdvect.h
/// @brief Semi-Lagrangian update of a narrow-band level set, shared by the `advect` stage (MAC
/// velocity, walls, colliders) and `spindrift verify` (analytic velocity fields).
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace spindrift {

/// Triquadratic interpolation of phi at index-space @a ijk, clamped to the min/max of the eight
/// surrounding voxels. The quadratic keeps thin features far better than trilinear, but alone it
/// overshoots next to a thinning sheet and creates spurious zero crossings (blobs of new liquid);
/// the clamp makes it monotone without giving up its accuracy in smooth regions.
template<typename AccessorT>
float sampleLevelSet(AccessorT& acc, const openvdb::Vec3d& ijk)
{
    using namespace openvdb;
    const Coord base(int(std::floor(ijk[0])), int(std::floor(ijk[1])), int(std::floor(ijk[2])));
    float lo = std::numeric_limits<float>::max(), hi = -lo;
    for (int d = 0; d < 8; ++d) {
        const float v = acc.getValue(base.offsetBy(d & 1, (d >> 1) & 1, (d >> 2) & 1));
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
    return std::clamp(float(tools::QuadraticSampler::sample(acc, ijk)), lo, hi);
}

/// Reinitialise phi to |grad phi| = 1 on its band (LevelSetTracker's PDE), trim the band back to
/// its half width and flood the signs of the tiles inside. Normalising comes first: a full
/// tank's only crossing is the one clipping makes at the edge of the kept region, and
/// normalisation is what turns it into band values. (FastSweeping's sdfToSdf was measured as
/// the alternative: it lost the whole Zalesak sphere at 50^3 and ran 20x slower.)
inline void reinitializeLevelSet(openvdb::FloatGrid& surface)
{
    openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(surface);
    tracker.normalize();
    tracker.prune();
    openvdb::tools::signedFloodFill(surface.tree());
}

/// Grow the band by @a dilation cells (the step's displacement), give every band voxel the value
/// of a per-thread functor `float(const Coord&)` from @a makeValue() (it reads the old phi, still
/// owned by @a surface during the loop), clip to @a keep, and reinitialise (above) unless
/// @a normalize is false. The particle level set passes false: its markers must correct the
/// advected phi before reinitialisation moves it, and it reinitialises itself.
template<typename ValueFactory>
void resampleLevelSet(openvdb::FloatGrid& surface, int dilation, const openvdb::CoordBBox& keep,
                      const ValueFactory& makeValue, bool normalize = true)
{
    using namespace openvdb;
    const float background = surface.tree().background();
    auto phi = std::make_shared<FloatTree>(surface.tree());
    tools::dilateActiveValues(*phi, dilation, tools::NN_FACE, tools::IGNORE_TILES);
    tree::LeafManager<FloatTree> leaves(*phi);
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        auto value = makeValue();
        for (auto it = leaf.beginValueOn(); it; ++it)
            it.setValue(std::clamp(value(it.getCoord()), -background, background));
    });
    phi->clip(keep);
    surface.setTree(phi);
    if (normalize) reinitializeLevelSet(surface);
}

} // namespace spindrift
