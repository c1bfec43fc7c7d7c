// SPDX-License-Identifier: Apache-2.0
/// @file Reservoir.cpp
/// @brief `reservoir` (liquid.active_depth): only a band of the ocean under its still level is
/// simulated; the water below is a still reservoir.
///
/// Deep water barely moves under surface waves (an Airy wave's velocity falls as exp(k z): to 4 %
/// half a wavelength down), so, as narrow-band FLIP solvers do, only the band is solved. The
/// reservoir holds zero velocity and hydrostatic pressure; the band sees it as a floor (Neumann,
/// zero velocity) at the active depth, so the band keeps its volume exactly and a still sea stays
/// still. The level set holds the band as a slab whose bottom face lies inside the reservoir rows,
/// so nothing of the level set, its markers or the grids grows with the depth under it. Waves
/// longer than about twice the depth feel that floor (their speed tends to the shallow-water
/// speed of the band): choose the depth at least half the longest wavelength.
/// Runs after the level set has moved: it puts the slab's bottom face back where it belongs.
#include "core/Fields.h"
#include "stages/Stage.h"

namespace spindrift {

namespace {

class ReservoirStage final : public Stage {
public:
    explicit ReservoirStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "reservoir"; }
    void run(SimState& s, StepContext&) override { imposeReservoir(s, mScene); }

private:
    const Scene& mScene;
};

} // namespace

std::unique_ptr<Stage> makeReservoirStage(const Scene& scene)
{
    return std::make_unique<ReservoirStage>(scene);
}

} // namespace spindrift
