// SPDX-License-Identifier: Apache-2.0
/// The leaf-cached samplers (core/LeafBlock.h, core/MacSampler.h) read a dense copy of a leaf
/// and its halo instead of the tree. They must give the tree's samples wherever the sample
/// falls: inside the block, across its halo's edge, in a tile, in the background, and while
/// following samples from leaf to leaf (phi OpenVDB's BoxSampler, the MAC velocity MacSampler,
/// both bitwise); and trilinear sampling must reproduce a linear field exactly (to
/// float rounding).
#include "core/LeafBlock.h"
#include "core/LeafMasks.h"
#include "core/MacSampler.h"
#include "core/Rk2Path.h"
#include "core/Tiles.h"
#include "core/Fields.h"
#include "levelset/LevelSetAdvect.h"
#include "levelset/Normalize.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/SignedFloodFill.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

using namespace spindrift;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

/// Index-space points in leaf order, each jittered up to @a spread voxels from its leaf, as
/// markers are after a move: most inside the block, some across its edge or in the next leaf.
template<typename TreeT>
std::vector<Vec3d> pointsByLeaf(const TreeT& tree, double spread, int perLeaf, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> inLeaf(0.0, 8.0), jitter(-spread, spread);
    std::vector<Vec3d> out;
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) {
        const Vec3d o = leaf->origin().asVec3d();
        for (int n = 0; n < perLeaf; ++n)
            out.push_back(o + Vec3d(inLeaf(rng), inLeaf(rng), inLeaf(rng)) +
                          Vec3d(jitter(rng), jitter(rng), jitter(rng)));
    }
    // Points far outside the narrow band: the deep inside tiles and the outside background.
    for (int n = 0; n < 200; ++n)
        out.push_back(Vec3d(jitter(rng), jitter(rng), jitter(rng)) * 10.0);
    for (int n = 0; n < 200; ++n) out.push_back(Vec3d(200.0) + Vec3d(jitter(rng), 0, 0));
    return out;
}

/// Velocities with components uniform in [-2, 2] at every voxel of [@a lo, @a hi].
void fillRandomVelocities(openvdb::Vec3fGrid& mac, std::mt19937& rng, const Coord& lo,
                          const Coord& hi)
{
    std::uniform_real_distribution<float> value(-2.0f, 2.0f);
    auto w = mac.getAccessor();
    for (int i = lo[0]; i <= hi[0]; ++i)
        for (int j = lo[1]; j <= hi[1]; ++j)
            for (int k = lo[2]; k <= hi[2]; ++k) {
                const float x = value(rng), y = value(rng), z = value(rng);
                w.setValue(Coord(i, j, k), openvdb::Vec3f(x, y, z));
            }
}

} // namespace

TEST(LeafCachedSamplers, PhiEqualsOpenVdbsBoxSamplerBitwiseInBlocksTilesAndBackground)
{
    // A sphere of radius 40 voxels: a narrow band of leaves around inside tiles.
    auto phi = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(40.0f, openvdb::Vec3f(0.0f),
                                                                       1.0f, 3.0f);
    openvdb::tools::signedFloodFill(phi->tree());
    ASSERT_GT(phi->tree().activeTileCount() + phi->tree().leafCount(), 100u);
    auto acc = phi->getConstAccessor();
    for (double spread : {0.5, 3.0, 12.0}) {
        LeafCachedBoxSampler<openvdb::FloatTree> cached(phi->tree());
        size_t n = 0, inside = 0;
        for (const Vec3d& p : pointsByLeaf(phi->tree(), spread, 40, 7u)) {
            const float expected = openvdb::tools::BoxSampler::sample(acc, p);
            ASSERT_EQ(cached(p), expected) << "at " << p << ", spread " << spread;
            ++n;
            if (expected < 0) ++inside;
        }
        EXPECT_GT(inside, n / 10) << "the points sample both sides";
    }
}

/// The level set's advection samples (monotone triquadratic, sampleLevelSet) read from a
/// dense block around each leaf with a halo, as the advect stage does, and fall back to the
/// tree where the 27 values leave it: bitwise the tree's samples, in blocks, across their
/// edges, in tiles and in the background.
TEST(LeafCachedSamplers, LevelSetFromALeafBlockEqualsTheTreeSampleBitwise)
{
    auto phi = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(40.0f, openvdb::Vec3f(0.0f),
                                                                       1.0f, 3.0f);
    openvdb::tools::signedFloodFill(phi->tree());
    auto acc = phi->getConstAccessor();
    for (int halo : {2, 5}) {
        LeafBlock<openvdb::FloatTree> block(phi->tree(), halo);
        size_t n = 0;
        for (const Vec3d& p : pointsByLeaf(phi->tree(), 0.5 + halo, 30, 11u)) {
            const Coord leaf = LeafBlock<openvdb::FloatTree>::leafOf(floorCoord(p));
            if (n++ % 30 == 0) block.load(leaf); // a block per leaf, as the stage loads them
            ASSERT_EQ(sampleLevelSet(block, p), sampleLevelSet(acc, p)) << "at " << p;
        }
        EXPECT_GT(n, 1000u);
    }
}

/// VelocityBlock::velocity shares the three staggered stencils' floors: bitwise the three
/// component samples it stands for, inside the block and beyond its halo.
TEST(LeafCachedSamplers, BlockVelocityEqualsItsThreeComponentSamplesBitwise)
{
    openvdb::Vec3fGrid mac(openvdb::Vec3f(0.0f));
    std::mt19937 rng(9);
    fillRandomVelocities(mac, rng, Coord(-8), Coord(15));
    VelocityBlock block(mac.tree(), 2);
    block.load(Coord(0));
    auto acc = mac.getConstAccessor();
    std::uniform_real_distribution<double> around(-5.0, 13.0);
    for (int n = 0; n < 5000; ++n) {
        const Vec3d p(around(rng), around(rng), around(rng));
        const Vec3d v = block.velocity(p);
        // Compared in double: the traces use the components as doubles, so a float rounding
        // the compiler dropped would change them though float(v[a]) still agreed.
        for (int a = 0; a < 3; ++a)
            ASSERT_EQ(v[a], double(sampleComponent(acc, a, p))) << "component " << a << " at " << p;
    }
}

TEST(LeafCachedSamplers, VelocitiesSampledTogetherEqualEachSampledAloneBitwise)
{
    // velocities<N> and followingVelocities<N> interleave N samples' sums where the block
    // holds them all, and fall back to one sample after another where it does not (points
    // across the halo's edge, beyond the block): every value equals the single sample's, in
    // double as the traces use it and in float as the markers do.
    openvdb::Vec3fGrid mac(openvdb::Vec3f(0.0f));
    std::mt19937 rng(17);
    fillRandomVelocities(mac, rng, Coord(-8), Coord(23, 15, 15));
    VelocityBlock together(mac.tree(), 2), alone(mac.tree(), 2), following(mac.tree(), 2),
        followingAlone(mac.tree(), 2);
    together.load(Coord(0));
    alone.load(Coord(0));
    std::uniform_real_distribution<double> inside(-1.5, 8.5), around(-5.0, 21.0);
    int inBlock = 0;
    for (int n = 0; n < 4000; ++n) {
        // Mostly sets the block holds whole; one in four has a point anywhere.
        Vec3d p[3];
        for (Vec3d& x : p) x = Vec3d(inside(rng), inside(rng), inside(rng));
        if (n % 4 == 0) p[n % 3] = Vec3d(around(rng), around(rng), around(rng));
        Vec3d v[3];
        together.velocities(p, v);
        bool held = true;
        for (int i = 0; i < 3; ++i) {
            held = held && together.holds(floorCoord(p[i])) &&
                   together.holds(floorCoord(p[i]).offsetBy(1));
            const Vec3d one = alone.velocity(p[i]);
            for (int a = 0; a < 3; ++a) ASSERT_EQ(v[i][a], one[a]) << "point " << i << " at " << p[i];
        }
        inBlock += held;
        // Four points in a row for the markers' float samples, the block following them.
        Vec3d q[4];
        for (int i = 0; i < 4; ++i) q[i] = p[i % 3] + Vec3d(0.25 * i);
        openvdb::Vec3f f[4];
        following.followingVelocities(q, f);
        for (int i = 0; i < 4; ++i) {
            const openvdb::Vec3f one = followingAlone.followingVelocity(q[i]);
            for (int a = 0; a < 3; ++a) ASSERT_EQ(f[i][a], one[a]) << "marker " << i << " at " << q[i];
        }
    }
    EXPECT_GT(inBlock, 1000); // the interleaved path was taken
}

TEST(Rk2Path, PointsMovedTogetherEndWhereEachMovedAloneEnds)
{
    // rk2Paths<N> steps N points in lockstep while all have time left, then each goes on
    // alone; every point must end bitwise where rk2Path takes it. The field swirls at a speed
    // that grows with the radius, so points far out take more sub-steps than those near the
    // axis, and the clamp (a box) stops some.
    const auto velocity = [](const Vec3d& x) {
        const double r = std::sqrt(x[0] * x[0] + x[1] * x[1]);
        return Vec3d(-x[1] * (1 + r), x[0] * (1 + r), 0.3);
    };
    const auto clamp = [](Vec3d x) {
        for (int a = 0; a < 3; ++a) x[a] = std::clamp(x[a], -4.0, 4.0);
        return x;
    };
    const auto together = [&](const Vec3d (&x)[4], Vec3d (&v)[4]) {
        for (int i = 0; i < 4; ++i) v[i] = velocity(x[i]);
    };
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-3.5, 3.5);
    int different = 0;
    for (int n = 0; n < 2000; ++n) {
        Vec3d x[4], start[4];
        for (int i = 0; i < 4; ++i) x[i] = start[i] = Vec3d(u(rng), u(rng), u(rng)) * (i + 1) / 4.0;
        const double h = 0.05 + 0.1 * (n % 7);
        rk2Paths<4>(x, h, 0.5, together, velocity, clamp);
        for (int i = 0; i < 4; ++i) {
            const Vec3d one = rk2Path(start[i], h, 0.5, velocity, clamp);
            for (int a = 0; a < 3; ++a) ASSERT_EQ(x[i][a], one[a]) << "point " << i << " of set " << n;
        }
        // The sets whose points take different numbers of sub-steps are the case at stake.
        const auto steps = [&](const Vec3d& s) {
            return int(std::ceil(velocity(s).length() * h / 0.5));
        };
        different += steps(start[0]) != steps(start[3]);
    }
    EXPECT_GT(different, 200);
}

TEST(LeafCachedSamplers, PhiOfALinearFieldIsExactAcrossLeafEdges)
{
    // phi = a . x + b over a 3x3x3 block of leaves: trilinear sampling reproduces it exactly
    // (to float rounding), wherever the stencil falls.
    openvdb::FloatGrid grid(0.0f);
    const Vec3d a(0.25, -0.5, 0.125);
    const double b = 1.5;
    auto w = grid.getAccessor();
    for (int i = -8; i < 16; ++i)
        for (int j = -8; j < 16; ++j)
            for (int k = -8; k < 16; ++k)
                w.setValue(Coord(i, j, k), float(a.dot(Vec3d(i, j, k)) + b));
    LeafCachedBoxSampler<openvdb::FloatTree> cached(grid.tree());
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-7.0, 14.0);
    for (int n = 0; n < 5000; ++n) {
        const Vec3d p(u(rng), u(rng), u(rng));
        EXPECT_NEAR(cached(p), a.dot(p) + b, 1e-5) << "at " << p;
    }
}

TEST(LeafCachedSamplers, MacVelocityEqualsTheTreeSamplerBitwiseAndALinearFieldExactly)
{
    // A MAC grid of a linear velocity u = A x + c, each component stored at its face
    // (voxel ijk's component a sits at ijk - 0.5 e_a), over a 3x3x3 block of leaves.
    openvdb::Vec3fGrid mac(openvdb::Vec3f(0.0f));
    const openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(0.1);
    mac.setTransform(xf);
    const openvdb::Mat3d A(0.3, -0.2, 0.1, 0.05, 0.4, -0.3, -0.1, 0.2, 0.25);
    const Vec3d c(1.0, -2.0, 0.5);
    auto field = [&](int comp, const Vec3d& x) { return (A * x)[comp] + c[comp]; };
    auto w = mac.getAccessor();
    for (int i = -8; i < 16; ++i)
        for (int j = -8; j < 16; ++j)
            for (int k = -8; k < 16; ++k) {
                openvdb::Vec3f v;
                for (int comp = 0; comp < 3; ++comp) {
                    Vec3d face(i, j, k);
                    face[comp] -= 0.5;
                    v[comp] = float(field(comp, face));
                }
                w.setValue(Coord(i, j, k), v);
            }
    LeafCachedMacSampler cached(mac);
    MacSampler tree(mac);
    // The positions are stored, as particles' are: GCC 12's SLP vectorizer drops the rounding
    // of a Vec3f made from a Vec3d and used at once (measured), which would hand the two
    // samplers different points.
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> inner(-6.5, 14.5);
    std::vector<openvdb::Vec3f> points;
    for (int n = 0; n < 5000; ++n)
        points.emplace_back(xf->indexToWorld(Vec3d(inner(rng), inner(rng), inner(rng))));
    size_t sampled = 0;
    for (const openvdb::Vec3f& world : points) {
        const openvdb::Vec3f got = cached(world), expected = tree(world);
        ASSERT_EQ(got, expected) << "at " << world;
        const Vec3d ijk = xf->worldToIndex(Vec3d(world));
        for (int comp = 0; comp < 3; ++comp)
            EXPECT_NEAR(got[comp], field(comp, ijk), 1e-5)
                << "component " << comp << " at " << world;
        ++sampled;
    }
    EXPECT_EQ(sampled, 5000u);
}

TEST(LeafCachedSamplers, FollowingMovesTheBlockOnlyAfterARunOfMisses)
{
    openvdb::FloatGrid grid(0.0f);
    auto w = grid.getAccessor();
    for (int i = 0; i < 24; ++i) w.setValue(Coord(i, 0, 0), float(i));
    LeafBlock<openvdb::FloatTree> block(grid.tree(), 2);
    EXPECT_TRUE(block.follow(Coord(1, 0, 0))); // the first sample loads its leaf
    EXPECT_EQ(block.leafOrigin(), Coord(0));
    EXPECT_TRUE(block.follow(Coord(8, 0, 0)));  // in the halo: no reload
    EXPECT_FALSE(block.follow(Coord(12, 0, 0))); // one stray sample: the tree serves it
    EXPECT_EQ(block.leafOrigin(), Coord(0));
    for (int n = 0; n < 4; ++n) EXPECT_FALSE(block.follow(Coord(12, 0, 0)));
    EXPECT_TRUE(block.follow(Coord(12, 0, 0))); // the sixth miss in a row moves the block
    EXPECT_EQ(block.leafOrigin(), Coord(8, 0, 0));
    float v[2][2][2];
    block.stencil(Coord(12, 0, 0), v);
    EXPECT_EQ(v[0][0][0], 12.0f);
    EXPECT_EQ(v[1][0][0], 13.0f);
}

/// normalizeLevelSet at tolerance 0 is LevelSetTracker::normalize() with its 19-point stencils read from a
/// dense copy of each leaf and a 3-voxel halo: bitwise the tracker's values, active and
/// inactive, on a level set whose |grad phi| is far from 1, whose band crosses leaf edges, the
/// interior's tiles and the background, and has inactive voxels inside its leaves.
TEST(LeafCachedStencils, NormalizeEqualsLevelSetTrackerBitwise)
{
    using openvdb::FloatGrid;
    auto a = openvdb::tools::createLevelSetSphere<FloatGrid>(
        2.0f, openvdb::Vec3f(0.33f, -0.17f, 0.04f), 0.1f, 3.0f);
    size_t n = 0;
    for (auto it = a->tree().beginValueOn(); it; ++it, ++n) {
        const Vec3d x = a->indexToWorld(it.getCoord());
        it.setValue(*it * float(1.6 + 0.5 * std::sin(3.0 * x[0]) * std::cos(2.0 * x[1])));
        if (n % 7 == 0) it.setValueOff();
    }
    auto b = a->deepCopy();
    normalizeLevelSet(*a, int(openvdb::LEVEL_SET_HALF_WIDTH), nullptr, nullptr, 0.0f);
    openvdb::tools::LevelSetTracker<FloatGrid> tracker(*b);
    tracker.normalize();

    ASSERT_EQ(a->tree().leafCount(), b->tree().leafCount());
    size_t compared = 0;
    for (auto leaf = b->tree().cbeginLeaf(); leaf; ++leaf) {
        const auto* mine = a->tree().probeConstLeaf(leaf->origin());
        ASSERT_NE(mine, nullptr);
        for (openvdb::Index i = 0; i < leaf->SIZE; ++i, ++compared) {
            ASSERT_EQ(mine->getValue(i), leaf->getValue(i)) << leaf->offsetToGlobalCoord(i);
            ASSERT_EQ(mine->isValueOn(i), leaf->isValueOn(i));
        }
    }
    EXPECT_GT(compared, 50000u);
    size_t insideTiles = 0; // the stencils near the interior read its tiles' values
    auto tile = b->tree().cbeginValueOff();
    tile.setMaxDepth(openvdb::FloatTree::ValueOffCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) insideTiles += tile.isTileValue() && *tile < 0;
    EXPECT_GT(insideTiles, 0u);
    // And the PDE did its work: next to the interface |grad phi| (central differences) moves
    // towards 1 from the distortion's 1.1-2.1.
    auto gradientError = [](const FloatGrid& g) {
        auto acc = g.getConstAccessor();
        double sum = 0;
        size_t count = 0;
        for (auto it = g.cbeginValueOn(); it; ++it) {
            if (std::abs(*it) > 0.1f) continue;
            const Coord c = it.getCoord();
            double g2 = 0;
            for (int k = 0; k < 3; ++k) {
                Coord lo = c, hi = c;
                lo[k] -= 1;
                hi[k] += 1;
                g2 += std::pow((acc.getValue(hi) - acc.getValue(lo)) / 0.2, 2);
            }
            sum += std::abs(std::sqrt(g2) - 1.0);
            ++count;
        }
        return sum / double(count);
    };
    auto distorted = openvdb::tools::createLevelSetSphere<FloatGrid>(
        2.0f, openvdb::Vec3f(0.33f, -0.17f, 0.04f), 0.1f, 3.0f);
    for (auto it = distorted->tree().beginValueOn(); it; ++it) {
        const Vec3d x = distorted->indexToWorld(it.getCoord());
        it.setValue(*it * float(1.6 + 0.5 * std::sin(3.0 * x[0]) * std::cos(2.0 * x[1])));
    }
    const double errorBefore = gradientError(*distorted);
    normalizeLevelSet(*distorted);
    EXPECT_GT(errorBefore, 0.4);
    EXPECT_LT(gradientError(*distorted), 0.5 * errorBefore);
}

/// levelSetInterior builds OpenVDB's sdfInteriorMask from the level set's own nodes: the same
/// voxels, tiles voxelized, at the surface's iso and below it (the projection's -theta_min
/// cells), for a level set with inside tiles at two tree levels, leaf edges and inactive
/// band voxels.
TEST(LeafCachedStencils, LevelSetInteriorEqualsOpenVdbsInteriorMaskVoxelForVoxel)
{
    using openvdb::BoolTree;
    using openvdb::FloatGrid;
    auto phi = openvdb::tools::createLevelSetSphere<FloatGrid>(
        4.0f, openvdb::Vec3f(0.33f, -0.17f, 0.04f), 0.1f, 3.0f);
    // An inside tile of a whole 128^3 node beside it (as a deep sea's interior is).
    phi->tree().addTile(2, Coord(1024, 0, 0), -0.3f, false);
    size_t n = 0;
    for (auto it = phi->tree().beginValueOn(); it; ++it)
        if (++n % 5 == 0) it.setValueOff();
    size_t bigTiles = 0;
    auto tile = phi->tree().cbeginValueOff();
    tile.setMaxDepth(openvdb::FloatTree::ValueOffCIter::LEAF_DEPTH - 2);
    for (; tile; ++tile) bigTiles += tile.isTileValue() && *tile < 0;
    ASSERT_GT(bigTiles, 0u);
    for (const float iso : {0.0f, -0.03f, 0.05f}) {
        BoolTree::Ptr mine = levelSetInterior(phi->tree(), iso);
        BoolTree::Ptr theirs = openvdb::tools::sdfInteriorMask(phi->tree(), iso);
        EXPECT_EQ(mine->activeVoxelCount(), theirs->activeVoxelCount()) << iso;
        mine->voxelizeActiveTiles();
        theirs->voxelizeActiveTiles();
        BoolTree onlyMine(*mine), onlyTheirs(*theirs);
        onlyMine.topologyDifference(*theirs);
        onlyTheirs.topologyDifference(*mine);
        EXPECT_EQ(onlyMine.activeVoxelCount(), 0u) << iso;
        EXPECT_EQ(onlyTheirs.activeVoxelCount(), 0u) << iso;
    }
}

TEST(LeafCachedStencils, SparseClipEqualsOpenVdbsClipInValuesAndStates)
{
    using openvdb::CoordBBox;
    using openvdb::FloatGrid;
    auto phi = openvdb::tools::createLevelSetSphere<FloatGrid>(
        4.0f, openvdb::Vec3f(0.3f, -0.2f, 0.1f), 0.1f, 3.0f);
    openvdb::FloatTree& tree = phi->tree();
    // Tiles the box cuts, wholly outside it and inside it: inactive inside, active, at the
    // leaf's parent level and a 128^3 node's.
    tree.addTile(1, Coord(-96, 0, 0), -0.3f, false);
    tree.addTile(1, Coord(-64, 8, 0), 0.7f, true);
    tree.addTile(1, Coord(200, 200, 200), -0.3f, false);
    tree.addTile(2, Coord(128, 0, 0), -0.3f, false);
    const CoordBBox keep(Coord(-70, -29, -13), Coord(131, 23, 37));
    openvdb::FloatTree theirs(tree), mine(tree);
    theirs.clip(keep);
    clipSparse(mine, keep);
    const CoordBBox look(Coord(-100, -60, -60), Coord(300, 300, 300));
    size_t differing = 0, checked = 0;
    openvdb::tree::ValueAccessor<const openvdb::FloatTree> a(mine), b(theirs);
    for (int x = look.min().x(); x <= look.max().x(); ++x)
        for (int y = look.min().y(); y <= look.max().y(); y += (x % 7 == 0 ? 1 : 5))
            for (int z = look.min().z(); z <= look.max().z(); ++z) {
                const Coord c(x, y, z);
                ++checked;
                differing += a.getValue(c) != b.getValue(c) || a.isValueOn(c) != b.isValueOn(c);
            }
    EXPECT_GT(checked, 1000000u);
    EXPECT_EQ(differing, 0u);
    EXPECT_EQ(mine.activeVoxelCount(), theirs.activeVoxelCount());
}

/// The tile walk reads the nodes' tables, a value iterator steps through every slot: the same
/// tiles (box, level, value, state) at every level, the root's included, and the same tree after
/// rewriting the inside tiles' values beyond a box as OpenVDB's iterator would.
TEST(LeafCachedStencils, TileWalkVisitsAndRewritesTheTilesOpenVdbsValueIteratorDoes)
{
    using openvdb::CoordBBox;
    using openvdb::FloatTree;
    using openvdb::Index;
    auto phi = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        4.0f, openvdb::Vec3f(0.3f, -0.2f, 0.1f), 0.1f, 3.0f);
    openvdb::tools::signedFloodFill(phi->tree()); // inside tiles at the lower levels
    FloatTree& tree = phi->tree();
    tree.addTile(1, Coord(-96, 0, 0), -0.3f, false);
    tree.addTile(1, Coord(-64, 8, 0), 0.7f, true);
    tree.addTile(2, Coord(-4096 + 128, 0, 0), -0.2f, false);
    tree.addTile(3, Coord(8192, 0, 0), -0.1f, false); // a root tile
    tree.addTile(3, Coord(-8192, 0, 0), 0.4f, true);
    struct Tile {
        CoordBBox box;
        Index level;
        float value;
        bool active;
        bool operator<(const Tile& o) const { return box.min() < o.box.min(); }
        bool operator==(const Tile& o) const
        {
            return box == o.box && level == o.level && value == o.value && active == o.active;
        }
    };
    std::vector<Tile> theirs, mine;
    auto it = tree.cbeginValueAll();
    it.setMaxDepth(FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (!it.isTileValue()) continue;
        CoordBBox box;
        it.getBoundingBox(box);
        theirs.push_back({box, Index(FloatTree::RootNodeType::LEVEL - it.getDepth()), *it,
                          it.isValueOn()});
    }
    forEachTile(
        tree, [](float, bool) { return true; },
        [&](const CoordBBox& box, Index level, float value, bool active) {
            mine.push_back({box, level, value, active});
        });
    std::sort(theirs.begin(), theirs.end());
    std::sort(mine.begin(), mine.end());
    EXPECT_GT(theirs.size(), 30000u); // the top nodes' slots
    size_t inside = 0;
    for (const Tile& t : theirs) inside += t.value < 0 && t.level < 3;
    EXPECT_GT(inside, 2u);
    EXPECT_TRUE(mine == theirs);

    const CoordBBox domain(Coord(-40), Coord(40));
    FloatTree a(tree), b(tree);
    auto off = b.beginValueOff();
    off.setMaxDepth(FloatTree::ValueOffIter::LEAF_DEPTH - 1);
    for (; off; ++off) {
        if (!(*off < 0) || !off.isTileValue()) continue;
        CoordBBox box;
        off.getBoundingBox(box);
        if (!domain.hasOverlap(box)) off.setValue(9.0f);
    }
    replaceTileValues(
        a, [](float value, bool active) { return !active && value < 0; },
        [&](const CoordBBox& box, float) {
            return domain.hasOverlap(box) ? std::nullopt : std::optional<float>(9.0f);
        });
    std::vector<Tile> after[2];
    for (int k = 0; k < 2; ++k)
        forEachTile(
            k == 0 ? a : b, [](float, bool) { return true; },
            [&](const CoordBBox& box, Index level, float value, bool active) {
                after[k].push_back({box, level, value, active});
            });
    std::sort(after[0].begin(), after[0].end());
    std::sort(after[1].begin(), after[1].end());
    EXPECT_TRUE(after[0] == after[1]);
    size_t rewritten = 0;
    for (const Tile& t : after[0]) rewritten += t.value == 9.0f;
    EXPECT_GT(rewritten, 2u);
    EXPECT_EQ(a.leafCount(), tree.leafCount());
    EXPECT_TRUE(a.hasSameTopology(b));
}

/// A sphere moved 2.6 cells in one semi-Lagrangian step: the band grows only where the
/// interface came towards its edge, yet holds every voxel within the half width of the moved
/// sphere, at its distance.
TEST(LevelSetBand, GrowsToTheMovedInterfaceAndHoldsItsHalfWidth)
{
    using openvdb::FloatGrid;
    const float dx = 0.05f, radius = 0.61f;
    const Vec3d centre(0.013, -0.021, 0.007), shift(2.6, 0.0, 0.0); // index units
    auto phi = openvdb::tools::createLevelSetSphere<FloatGrid>(
        radius, openvdb::Vec3f(centre), dx, kLevelSetHalfWidth);
    const FloatGrid::Ptr old = phi->deepCopy();
    const size_t oldBand = size_t(phi->tree().activeVoxelCount());
    const openvdb::CoordBBox keep(Coord(-60), Coord(60));
    resampleLevelSet(*phi, int(std::ceil(shift.x())) + 1, keep, [&] {
        return [acc = openvdb::tree::ValueAccessor<const openvdb::FloatTree>(old->tree())](
                   const Coord& c) mutable { return sampleLevelSet(acc, c.asVec3d() - Vec3d(2.6, 0, 0)); };
    });
    const Vec3d moved = centre / double(dx) + shift;
    openvdb::tree::ValueAccessor<const openvdb::FloatTree> acc(phi->tree());
    size_t covered = 0, missing = 0;
    double worst = 0;
    for (int x = -25; x <= 25; ++x)
        for (int y = -25; y <= 25; ++y)
            for (int z = -25; z <= 25; ++z) {
                const Coord c(x, y, z);
                const double d = (c.asVec3d() - moved).length() - radius / dx; // cells
                if (std::abs(d) < kLevelSetHalfWidth - 0.5) {
                    ++covered;
                    if (!acc.isValueOn(c)) ++missing;
                }
                if (std::abs(d) < 2.0) worst = std::max(worst, std::abs(acc.getValue(c) / dx - d));
            }
    EXPECT_GT(covered, 10000u);
    EXPECT_EQ(missing, 0u);
    // Triquadratic interpolation and three WENO5 passes: within a tenth of a cell near the surface.
    EXPECT_LT(worst, 0.1);
    // Nothing was left where the sphere moved away: about the old band's size, not twice it.
    EXPECT_LT(double(phi->tree().activeVoxelCount()), 1.2 * double(oldBand));
}

TEST(LeafMasks, BoxDilationEqualsOpenVdbsVertexDilationVoxelForVoxel)
{
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> at(-21, 26);
    for (const int radius : {1, 2, 3, 5, 7}) {
        openvdb::BoolTree mine(false);
        // Scattered voxels and a slab, across leaf edges and the origin.
        for (int n = 0; n < 60; ++n) mine.setValueOn(Coord(at(rng), at(rng), at(rng)));
        for (int x = -3; x <= 9; ++x)
            for (int z = -9; z <= 4; ++z) mine.setValueOn(Coord(x, 12, z));
        openvdb::BoolTree theirs(mine);
        dilateBox(mine, radius);
        openvdb::tools::dilateActiveValues(theirs, radius, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::IGNORE_TILES);
        EXPECT_EQ(mine.activeVoxelCount(), theirs.activeVoxelCount()) << radius;
        openvdb::BoolTree onlyMine(mine), onlyTheirs(theirs);
        onlyMine.topologyDifference(theirs);
        onlyTheirs.topologyDifference(mine);
        EXPECT_EQ(onlyMine.activeVoxelCount(), 0u) << radius;
        EXPECT_EQ(onlyTheirs.activeVoxelCount(), 0u) << radius;
    }
}
