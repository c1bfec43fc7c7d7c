// SPDX-License-Identifier: Apache-2.0
/// @file LevelSetAdvect.h
/// @brief Semi-Lagrangian update of a narrow-band level set, shared by the `advect` stage (MAC
/// velocity, walls, colliders) and `spindrift verify` (analytic velocity fields).
#pragma once

#include "core/SparseClip.h"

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

/// Make every inside (negative) tile wholly outside @a domain an outside one. The flood fill
/// cannot tell there: beyond walls the band's ghost cells copy the domain's values out to the
/// edge of the kept region without crossing zero, so it calls the whole space behind a wall
/// that liquid touches inside, and every later clip against the kept region voxelized those
/// tiles across the wall's full area (1.3 GB for a 40 x 30 x 10 m domain at 1 cm). Ghost values
/// the solver reads are band voxels; these tiles are only ever read as signs.
inline void outsideBeyond(openvdb::FloatTree& tree, const openvdb::CoordBBox& domain)
{
    using namespace openvdb;
    const float background = tree.background();
    auto it = tree.beginValueOff();
    it.setMaxDepth(FloatTree::ValueOffIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (!(*it < 0) || !it.isTileValue()) continue;
        CoordBBox box;
        it.getBoundingBox(box);
        if (!domain.hasOverlap(box)) it.setValue(background);
    }
}

/// Reinitialise phi to |grad phi| = 1 on its band (LevelSetTracker's PDE), trim the band back to
/// its half width and flood the signs of the tiles inside (and, given the simulation @a domain,
/// call the tiles beyond it outside; see outsideBeyond). Normalising comes first: a full
/// tank's only crossing is the one clipping makes at the edge of the kept region, and
/// normalisation is what turns it into band values. (FastSweeping's sdfToSdf was measured as
/// the alternative: it lost the whole Zalesak sphere at 50^3 and ran 20x slower.)
inline void reinitializeLevelSet(openvdb::FloatGrid& surface,
                                 const openvdb::CoordBBox* domain = nullptr)
{
    openvdb::tools::LevelSetTracker<openvdb::FloatGrid> tracker(surface);
    tracker.normalize();
    tracker.prune();
    openvdb::tools::signedFloodFill(surface.tree());
    if (domain) outsideBeyond(surface.tree(), *domain);
}

/// Grow the band by @a dilation cells (the step's displacement), give every band voxel the value
/// of a per-thread functor `float(const Coord&)` from @a makeValue() (it reads the old phi, still
/// owned by @a surface during the loop), clip to @a keep, and reinitialise (above) unless
/// @a normalize is false. The particle level set passes false: its markers must correct the
/// advected phi before reinitialisation moves it, and it reinitialises itself.
template<typename ValueFactory>
void resampleLevelSet(openvdb::FloatGrid& surface, int dilation, const openvdb::CoordBBox& keep,
                      const ValueFactory& makeValue, bool normalize = true,
                      const openvdb::CoordBBox* domain = nullptr)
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
    clipSparse(*phi, keep);
    surface.setTree(phi);
    if (normalize) reinitializeLevelSet(surface, domain);
}

} // namespace spindrift
