// SPDX-License-Identifier: Apache-2.0
/// @file Mist.cpp
/// @brief `mist`: the secondary, one-way coupled air simulation of Losasso et al. 2008 (Fig. 6)
/// and the mist it carries, last in the substep so it sees the liquid and the spray as the
/// substep leaves them. Its steps (mist/AirSim.h), in order: shed mist from fast spray, fit the
/// air's sparse topology around mist and spray, drag the air toward the spray and the liquid
/// surface, self-advect it, project it, and move the mist with it. Built only when the scene
/// has a "mist" object; it writes nothing the liquid or the spray read.
#include "mist/AirSim.h"
#include "stages/Stage.h"

#include <functional>

namespace spindrift {

namespace {

class MistStage final : public Stage {
public:
    explicit MistStage(const Scene& scene) : mSettings(mist::Settings::fromScene(scene)) {}
    const char* name() const override { return "mist"; }

    void run(SimState& s, StepContext& ctx) override
    {
        const double dt = ctx.dt;
        const mist::Settings& st = mSettings;
        mist::Workspace& ws = mWorkspace;
        const mist::SprayView spray = mist::sprayView(s, st, dt);
        struct Step {
            const char* name;
            std::function<void()> run;
        };
        const Step steps[] = {
            {"shedMist", [&] { mist::shedMist(s, st, spray, dt); }},
            {"fitAir", [&] { mist::fitAir(s, st, spray, ws); }},
            {"dragAir", [&] { mist::dragAir(s, st, spray, ws, dt); }},
            {"advectAir", [&] { mist::advectAir(s, ws, dt); }},
            {"projectAir", [&] { mist::projectAir(s, st, ws); }},
            {"moveMist", [&] { mist::moveMist(s, st, dt); }},
        };
        for (const Step& step : steps) {
            try {
                step.run();
            } catch (const SimulationError& e) {
                throw SimulationError(std::string("mist, ") + step.name + ": " + e.what());
            }
        }
    }

private:
    mist::Settings mSettings;
    mist::Workspace mWorkspace;
};

} // namespace

std::unique_ptr<Stage> makeMistStage(const Scene& scene)
{
    return std::make_unique<MistStage>(scene);
}

} // namespace spindrift
