// SPDX-License-Identifier: Apache-2.0
/// @file ActiveBand.cpp
/// @brief `activeBand` (liquid.active_depth): the liquid within the active depth of the surface is
/// simulated; the water below is a still reservoir.
///
/// Deep water barely moves under surface waves (an Airy wave's velocity falls as exp(k z): to 4 %
/// half a wavelength down), so, as narrow-band FLIP solvers do, only a band under the surface is
/// solved. The reservoir holds zero velocity and hydrostatic pressure; the band sees it as a floor
/// (Neumann, zero velocity) at the active depth, so the band keeps its volume exactly and a still
/// sea stays still. Waves longer than about twice the depth feel that floor (their speed tends to
/// the shallow-water speed of the band): choose the depth at least half the longest wavelength.
/// Run after the level set has moved, before forces and the projection read the liquid cells.
#include "core/Fields.h"
#include "stages/Stage.h"

#include <cmath>

namespace spindrift {

namespace {

class ActiveBandStage final : public Stage {
public:
    explicit ActiveBandStage(const Scene& scene) : mScene(scene) {}
    const char* name() const override { return "activeBand"; }
    void run(SimState& s, StepContext&) override { updateActiveBand(s, mScene); }

private:
    const Scene& mScene;
};

} // namespace

void updateActiveBand(SimState& s, const Scene& scene)
{
    if (!(scene.liquid.activeDepth > 0)) return;
    const int depthCells = int(std::ceil(scene.liquid.activeDepth / s.voxelSize() - 1e-9));
    s.activeBand = activeLiquidBand(*s.surface, s.cells, depthCells);
}

std::unique_ptr<Stage> makeActiveBandStage(const Scene& scene)
{
    return std::make_unique<ActiveBandStage>(scene);
}

} // namespace spindrift
