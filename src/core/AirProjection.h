// SPDX-License-Identifier: Apache-2.0
/// @file AirProjection.h
/// @brief The extrapolated air velocity made divergence free in the band the advection reads.
///
/// The level set moves with the velocity interpolated at the interface, and the interface lies
/// in cells whose far faces are air faces, set by extrapolation. Extrapolated along the normal,
/// those faces are not divergence free: where the liquid spreads, converges or two surfaces
/// approach, the interface cells' fluxes do not balance and the level set gains or loses what
/// the liquid's own (projected) flux does not. That was most of the particle level set's loss on
/// a dam break at CFL 3 (27 % in 2 s, half of it where a bore runs over the layer it left).
/// Solving once more, over the air cells of the band (liquid and solid faces held, the band's
/// outer edge and open sides at zero potential), takes that divergence out of the air.
#pragma once

#include <spindrift/SimState.h>

namespace spindrift {

class MultigridStorage;

/// Make the air cells within @a bandCells of the liquid divergence free: u_f -= grad q on the
/// faces between them (and to the band's outer edge), faces of liquid cells and solid faces
/// untouched. Enclosed air (a pocket with no way out) keeps its net inflow, spread evenly.
/// Returns the number of unknowns.
size_t projectAirBand(SimState& s, const Scene& scene, int bandCells,
                      MultigridStorage* storage = nullptr);

/// Largest |u| component over the faces with a cell centre less than a cell from the liquid
/// (phi < dx on either side): the faces the surface moves with. The step is chosen from it
/// when the air is projected: the band's outer faces may run faster than the liquid (air
/// squeezed out of a closing gap), and the surface's motion, not theirs, is what a step must
/// resolve (counting them too cost 20 % more substeps on a dam break for no volume).
double maxLiquidFaceVelocity(const SimState& s);

} // namespace spindrift
