// SPDX-License-Identifier: Apache-2.0
/// @file Normalize.h
/// @brief `normalizeLevelSet`: LevelSetTracker::normalize() (its defaults: HJWENO5 gradient,
/// forward Euler, LEVEL_SET_HALF_WIDTH iterations of the |grad phi| = 1 PDE), with each leaf's
/// 19-point stencils read from a dense copy of the leaf and a 3-voxel halo instead of an
/// accessor walk per stencil value. At tolerance 0, bitwise the tracker's values.
#pragma once

#include <openvdb/Grid.h>
#include <openvdb/openvdb.h>

namespace spindrift {

/// How far |grad phi| may be from 1 at a voxel that reinitialisation then leaves alone.
///
/// The normalisation PDE is not interface-preserving: its WENO stencils reach three cells,
/// so a voxel at the surface moves with the band's outer rows even where the field already is
/// a distance. Applied to the whole band every substep, that moved the surface in step with
/// its own waves: a 0.25 mm slosh in a closed tank gained 3x its energy in 10 s (with the
/// extrapolation band at 3 cells instead of 5, the outer rows held still and it kept it), and
/// still water beside colliders, which seeded it at 1e-5 m/s, grew to 1.6e-3 m/s. Voxels within
/// 2 % of a distance are left as they are: the slosh's energy holds to its swing (+-20 %) and
/// still water beside walls stays at round-off, and the Enright and Zalesak verify cases are
/// unchanged (-1.9 % and -6.3 % volume, against -2.0 % and -6.6 %). At 0.3 % and 0.1 % (some
/// voxels moved, some not) the slosh grew 9x and 4.6x; 5 % took a thin sheet's spray-volume
/// test past its bound.
constexpr float kNormalizeTolerance = 0.02f;

/// Reinitialise the active values of level set @a phi in place by @a iterations steps of
/// LevelSetTracker's normalisation PDE (dt = 0.3 dx each); inactive values are read, never
/// changed. Given @a region, only the leaves whose origin it holds active are changed; given
/// @a held, the voxels it holds active keep their values (the liquid's field continued into a
/// collider, which the iterations read but do not own: core/SolidExtension.h). A voxel whose
/// |grad phi| is within @a tolerance of 1 keeps its value in that iteration (0: every voxel
/// moves, bitwise the tracker).
void normalizeLevelSet(openvdb::FloatGrid& phi,
                       int iterations = int(openvdb::LEVEL_SET_HALF_WIDTH),
                       const openvdb::BoolTree* region = nullptr,
                       const openvdb::BoolTree* held = nullptr,
                       float tolerance = kNormalizeTolerance,
                       const openvdb::FloatTree* solid = nullptr);

} // namespace spindrift
