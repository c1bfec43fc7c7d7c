// SPDX-License-Identifier: Apache-2.0
/// @file Fields.h
/// @brief Helpers shared by the stages for the state's grids (private to the library).
#pragma once

#include <spindrift/SimState.h>

#include <openvdb/tools/Interpolation.h>

#include "core/LeafStencil.h"

namespace spindrift {

/// Narrow-band half width of the liquid and collider level sets, in voxels.
constexpr float kLevelSetHalfWidth = 4.0f;

/// An empty MAC velocity grid (GRID_STAGGERED, contravariant) in @a xform.
openvdb::Vec3fGrid::Ptr makeVelocityGrid(const openvdb::math::Transform& xform);

/// tools::sdfInteriorMask(tree, iso) for a level set: every voxel of its leaves below @a iso
/// (active or not) and every tile below it, built from the level set's own nodes in parallel.
/// OpenVDB's tests each tile slot of the mask's nodes through an accessor, serially at the top:
/// 6 ms a call on a 64^3 dam break, called a few times each substep.
openvdb::BoolTree::Ptr levelSetInterior(const openvdb::FloatTree& tree, float iso);

/// Domain cells whose centre is inside the liquid (phi < @a iso), interior tiles voxelized.
openvdb::BoolTree::Ptr liquidCells(const openvdb::FloatGrid& surface, const openvdb::Coord& cells,
                                   float iso = 0.0f);

/// The liquid cells the solver simulates: liquidCells above the still reservoir of
/// liquid.active_depth (rows j >= SimState::reservoirTop).
openvdb::BoolTree::Ptr simulatedLiquidCells(const SimState& s, float iso = 0.0f);

/// liquid.active_depth: the first simulated row (cells j below it are the reservoir; 0: none).
int reservoirTopRow(const Scene& scene);

/// World y of the simulated slab's bottom face, (kLevelSetHalfWidth + 1) cells under the
/// reservoir's top row, so its whole band lies in the reservoir.
double reservoirBottomFace(const Scene& scene, int reservoirTop);

/// Hold the reservoir as it is: phi in its rows is the slab's bottom face again, and no markers
/// live there (a no-op without a reservoir).
void imposeReservoir(SimState& s, const Scene& scene);

/// Make the velocity grid's active voxels the liquid cells dilated by @a bandCells, clipped to
/// the domain plus its + faces. New voxels start at zero; voxels that leave are dropped.
void fitVelocityTopology(SimState& state, int bandCells);

/// The CFL the liquid steps at: time.cfl (lowered to max_cfl); in two_way the smaller of that
/// and spray.cfl, since liquid and spray are one system in one solve and the liquid's markers
/// become its spray (at time.cfl 2 a thin sheet falling onto a block ended with liquid + spray
/// 5-12 % off its volume, within 5 % at 1).
double liquidCfl(const Scene& scene);

/// Width (cells) of the band of air velocities the next advection reads: ceil(liquidCfl) + 2
/// unless the scene sets solver.extrapolation_cells.
int extrapolationCells(const Scene& scene);

/// The longest step over which a face moving at @a fastest (m/s) and accelerated by @a gravity
/// (m/s^2) crosses at most @a cfl cells of size @a dx: the smaller of cfl dx / (u + sqrt(g dx))
/// (the step at CFL <= 1) and the root of (u + g dt) dt = cfl dx, which keeps gravity's own
/// gain inside the bound above CFL 1 (at 100 g and CFL 5 the first alone let a step end at 25).
double cflStepLength(double fastest, double gravity, double dx, double cfl);

/// The 64 sub-sample points of cell @a ijk (index space), for volume fractions: a rank-1
/// (Korobov) lattice, point i at ((i + 1/2)/64, {(19 i + 1/2)/64}, {(41 i + 1/2)/64}) - 1/2.
/// Each axis sees 64 distinct offsets, 1/64 of a cell apart.
constexpr int kSubSamples = 64;

/// How much of a sub-sample is liquid, from its phi in cells: 1 below -w/2, 0 above w/2, linear
/// between, w = 8/64 of a cell. A sample counted 0 or 1 makes the measure a staircase: a flat
/// surface crossing one offset flips a sample in every cell along it at once (28 cells = 0.44
/// cells of volume in a 7 x 4 pool), and volume control, which reads the measure every substep,
/// chases the step into a limit cycle (still water by a collider wall at 6 mm/s). With the ramp
/// the sum over the 64 offsets along an axis is exactly linear in a flat surface's height; under
/// a tilted plane it is continuous and grows at most 1.6x faster than the exact volume (a flipped
/// sample alone: 15x), and the lattice's quadrature error falls from 0.05 to 0.024 of a cell.
/// Sheets thinner than w are below what the measure resolves.
constexpr double kSampleRamp = 8.0 / kSubSamples;
inline double sampleWetness(double phiCells)
{
    const double w = 0.5 - phiCells / kSampleRamp;
    return w <= 0.0 ? 0.0 : (w >= 1.0 ? 1.0 : w);
}
/// The sub-samples' offsets from a cell's centre, and per axis the trilinear octant (0 below
/// the centre, 1 above) and the fraction across it. ijk + offset is exact (an offset has 7
/// fractional bits, a double holds ijk's 31 integer bits and 22 more), so every cell's
/// sub-samples and fractions come from this one table.
struct SubSampleOffsets {
    openvdb::Vec3d offset[kSubSamples];
    int octant[kSubSamples][3];
    double fraction[kSubSamples][3];
};
inline const SubSampleOffsets& subSampleOffsets()
{
    static const SubSampleOffsets table = [] {
        SubSampleOffsets t{};
        for (int i = 0; i < kSubSamples; ++i) {
            const openvdb::Vec3d n(i, (19 * i) % kSubSamples, (41 * i) % kSubSamples);
            t.offset[i] = (n + 0.5) / kSubSamples - 0.5; // in (-1/2, 1/2)
            for (int d = 0; d < 3; ++d) {
                const double o = t.offset[i][d];
                t.octant[i][d] = o < 0 ? 0 : 1;
                t.fraction[i][d] = o < 0 ? o + 1 : o;
            }
        }
        return t;
    }();
    return table;
}
template<typename F>
void forEachSubSample(const openvdb::Coord& ijk, F&& f)
{
    const SubSampleOffsets& table = subSampleOffsets();
    for (int i = 0; i < kSubSamples; ++i) f(ijk.asVec3d() + table.offset[i]);
}

/// Fraction of cell @a ijk where the trilinear interpolant of phi is negative, from its 64
/// sub-samples (each weighted by sampleWetness) when the interface may cross the cell
/// (|phi| < dx), else 0 or 1. Unlike the
/// smeared Heaviside clamp(1/2 - phi/dx) it stays right for sheets thinner than a cell, whose
/// phi never reaches -dx/2 (the smeared form counts them as half a cell thick).
template<typename AccessorT>
double cellLiquidFraction(AccessorT& phi, const openvdb::Coord& ijk, double dx)
{
    const float centre = phi.getValue(ijk);
    if (centre >= dx) return 0.0;
    if (centre <= -dx) return 1.0;
    // The cell spans the eight trilinear octants around its centre: read the 27 values once
    // (from the leaf's buffer when they lie in one leaf).
    float v[3][3][3];
    fetchBlock<3>(phi, ijk.offsetBy(-1), v);
    const double invDx = 1.0 / dx;
    double wet = 0;
    const SubSampleOffsets& table = subSampleOffsets();
    for (int s = 0; s < kSubSamples; ++s) {
        const int* lo = table.octant[s];
        const double* t = table.fraction[s];
        auto at = [&](int i, int j, int k) { return double(v[lo[0] + i][lo[1] + j][lo[2] + k]); };
        const double x00 = at(0, 0, 0) + t[2] * (at(0, 0, 1) - at(0, 0, 0));
        const double x01 = at(0, 1, 0) + t[2] * (at(0, 1, 1) - at(0, 1, 0));
        const double x10 = at(1, 0, 0) + t[2] * (at(1, 0, 1) - at(1, 0, 0));
        const double x11 = at(1, 1, 0) + t[2] * (at(1, 1, 1) - at(1, 1, 0));
        const double y0 = x00 + t[1] * (x01 - x00), y1 = x10 + t[1] * (x11 - x10);
        wet += sampleWetness((y0 + t[0] * (y1 - y0)) * invDx);
    }
    return wet / kSubSamples;
}

/// Fraction of cell @a ijk that is liquid and not solid: its 64 sub-samples weighted by how
/// liquid the trilinear liquid phi and how open the collider's make them (sampleWetness). Used
/// for cells within a cell of a collider's surface, so a collider moving through the liquid
/// changes the measured volume smoothly instead of a whole cell at a time as its surface
/// crosses cell centres.
template<typename AccessorT>
double cellLiquidFractionOutsideSolid(AccessorT& phi, AccessorT& solid, const openvdb::Coord& ijk,
                                      double dx)
{
    const double invDx = 1.0 / dx;
    double wet = 0;
    forEachSubSample(ijk, [&](const openvdb::Vec3d& x) {
        const double liquid = sampleWetness(openvdb::tools::BoxSampler::sample(phi, x) * invDx);
        if (liquid > 0.0)
            wet += liquid *
                   (1.0 - sampleWetness(openvdb::tools::BoxSampler::sample(solid, x) * invDx));
    });
    return wet / kSubSamples;
}

/// Largest |u| component magnitude over the active faces (m/s).
double maxVelocity(const openvdb::Vec3fGrid& velocity);

/// liquidVolume counted over the cells of @a box only (clipped to the domain, collider cells
/// excluded), each cell by cellLiquidFraction: what a local edit (a source, a sink) changes,
/// at the cost of the box, not of the whole liquid.
double liquidVolumeIn(const SimState& state, const openvdb::CoordBBox& box);

/// True if any active value is NaN or infinite.
bool hasNonFinite(const openvdb::FloatGrid& grid);
bool hasNonFinite(const openvdb::Vec3fGrid& grid);

} // namespace spindrift
