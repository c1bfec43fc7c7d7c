// SPDX-License-Identifier: Apache-2.0
/// @file test_air_projection.cpp
/// @brief `solver.air_projection`: the air band made divergence free, and the volume the
/// particle level set then keeps on a breaking dam (volume control off; exact: the start's).
#include <gtest/gtest.h>

#include <spindrift/Scene.h>
#include <spindrift/SimState.h>
#include <spindrift/Simulation.h>

#include "core/AirProjection.h"
#include "core/Boundary.h"
#include "core/Fields.h"

#include <cmath>
#include <cstdio>
#include <string>

using namespace spindrift;

namespace {

/// The issue's dam break: a 0.3 x 0.4 x 0.3 m column in a 1.2 x 0.6 x 0.3 m tank (open top),
/// free slip, volume control and spray off, 24 fps, @a frames frames at @a dx.
Scene damBreak(double dx, int frames, bool airProjection)
{
    char text[1024];
    std::snprintf(text, sizeof text, R"({ "name": "air",
        "domain": { "min": [0,0,0], "max": [1.2,0.6,0.3], "voxel_size": %.17g },
        "time": { "fps": 24, "frames": %d },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.3,0.4,0.3] } ],
                    "volume_control": { "enabled": false } },
        "solver": { "air_projection": %s },
        "spray": { "coupling": "off" } })",
                  dx, frames, airProjection ? "true" : "false");
    return parseScene(text, "/");
}

/// Net outflow of cell @a c over its six faces (m/s: sum of u . n).
double outflow(const openvdb::Vec3fTree& u, const openvdb::Coord& c)
{
    double flux = 0;
    for (int a = 0; a < 3; ++a) {
        openvdb::Coord hi = c;
        hi[a] += 1;
        flux += u.getValue(hi)[a] - u.getValue(c)[a];
    }
    return flux;
}

/// Loss |1 - V/V0| of the dam break after @a frames.
double damBreakLoss(double dx, int frames, bool airProjection)
{
    Simulation sim(damBreak(dx, frames, airProjection));
    const double v0 = liquidVolume(sim.state());
    for (int f = 0; f < frames; ++f) sim.advanceFrame();
    return std::abs(1 - liquidVolume(sim.state()) / v0);
}

} // namespace

TEST(AirProjection, LeavesTheBandsAirDivergenceFreeAndTheLiquidsFacesAlone)
{
    // Half a second into the dam break at 3 cm (the front has struck the far wall): the state's
    // extrapolated air, projected once more by hand.
    const Scene scene = damBreak(0.03, 12, false);
    Simulation sim(scene);
    for (int f = 0; f < 12; ++f) sim.advanceFrame();
    SimState& s = const_cast<SimState&>(sim.state());
    const openvdb::Vec3fTree before(s.velocity->tree());
    const int band = extrapolationCells(scene);
    const size_t unknowns = projectAirBand(s, scene, band);
    ASSERT_GT(unknowns, 100u);

    // Air cells of the band with all six faces in it whose faces are not all held (a way out):
    // the divergence before and after; every face of a liquid cell unchanged, bit for bit.
    FluidBoundary fb(s, scene);
    const float bandWorld = float(band * s.voxelSize());
    double worstBefore = 0, worstAfter = 0;
    size_t airCells = 0, liquidFaces = 0, changedLiquidFaces = 0;
    for (auto it = s.velocity->tree().cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        if (!s.inDomain(c)) continue;
        for (int a = 0; a < 3; ++a) {
            openvdb::Coord lo = c;
            lo[a] -= 1;
            if (fb.isLiquid(lo) || fb.isLiquid(c)) {
                ++liquidFaces;
                if ((*it)[a] != before.getValue(c)[a]) ++changedLiquidFaces;
            }
        }
        if (fb.isLiquid(c) || fb.isSolidCell(c) || !(fb.phi(c) < bandWorld)) continue;
        bool allFaces = true, wayOut = false;
        for (int a = 0; a < 3 && allFaces; ++a)
            for (int side = -1; side <= 1; side += 2) {
                openvdb::Coord nb = c, face = c;
                nb[a] += side;
                if (side > 0) face = nb;
                allFaces = allFaces && s.velocity->tree().isValueOn(face);
                wayOut = wayOut || !(fb.isSolidFace(face, a) || fb.isLiquid(nb));
            }
        if (!allFaces || !wayOut) continue;
        ++airCells;
        worstBefore = std::max(worstBefore, std::abs(outflow(before, c)));
        worstAfter = std::max(worstAfter, std::abs(outflow(s.velocity->tree(), c)));
    }
    std::printf("%zu unknowns; %zu air cells: worst |div u| dx %.3e m/s before, %.3e after; "
                "%zu liquid faces, %zu changed\n",
                unknowns, airCells, worstBefore, worstAfter, liquidFaces, changedLiquidFaces);
    ASSERT_GT(airCells, 100u);
    EXPECT_GT(worstBefore, 0.05) << "the extrapolated air is not divergence free to begin with";
    // The solve's tolerance (solver.pressure_tolerance, 1e-6 relative): float faces round at
    // 1e-7 of the fastest face (a few m/s).
    EXPECT_LT(worstAfter, 1e-5 * std::max(1.0, worstBefore));
    EXPECT_GT(liquidFaces, 1000u);
    EXPECT_EQ(changedLiquidFaces, 0u);
}

TEST(AirProjection, ABreakingDamKeepsNineTenthsOfItsVolumeWithoutVolumeControl)
{
    // The particle level set alone, 2 s (it strikes the far wall, runs up it and breaks back),
    // at 3 and 2 cm: measured 5.7 % and 6.3 % lost with the air projected, 28.7 % and 27.4 %
    // without (the extrapolated air's divergence at the interface, most of it where the
    // returning bore runs over the layer it left). The issue's bound is 10 %.
    const double coarse = damBreakLoss(0.03, 48, true);
    const double coarseWithout = damBreakLoss(0.03, 48, false);
    const double fine = damBreakLoss(0.02, 48, true);
    std::printf("dam break 2 s, volume lost: 3 cm %.1f %% (without the air projection %.1f %%), "
                "2 cm %.1f %%\n",
                100 * coarse, 100 * coarseWithout, 100 * fine);
    EXPECT_LT(coarse, 0.10);
    EXPECT_LT(fine, 0.10);
    EXPECT_GT(coarseWithout, 2 * coarse) << "the air projection is what keeps the volume";
}
