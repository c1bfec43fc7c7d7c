// SPDX-License-Identifier: Apache-2.0
/// @file Sph.cpp
/// @brief The diffuse SPH solver's five stages, in substep order: `sphMove` (ballistic move,
/// body forces, boundaries, sources), `sphWeights` (W on cells, Phi on faces), `sphRasterise`
/// (particle velocities to faces), `sphSolve` (unknowns, divergence targets, Poisson solve) and
/// `sphGather` (FLIP with slip, PIC blend); in two-way mode `sphWeights` counts the liquid as
/// full, `coupledProject` replaces the liquid's `project` and `sphSolve`, and `convertSpray`
/// turns dense spray into liquid. They share one workspace of particle-aligned scratch.
#include "core/Multigrid.h"
#include "sph/Sph.h"
#include "stages/Stage.h"

namespace spindrift {

namespace {

struct Shared {
    sph::Settings settings;
    sph::Workspace ws;
    MultigridStorage multigrid; ///< the SPH or coupled solve's hierarchy arrays, reused
};

class SphStage : public Stage {
public:
    explicit SphStage(std::shared_ptr<Shared> shared) : mShared(std::move(shared)) {}

protected:
    std::shared_ptr<Shared> mShared;
};

class SphMove final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphMove"; }
    void run(SimState& s, StepContext& ctx) override
    {
        sph::move(s, ctx.scene, mShared->settings, mShared->ws, ctx.dt);
    }
};

class SphWeights final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphWeights"; }
    void run(SimState& s, StepContext&) override
    {
        sph::computeWeights(s, mShared->settings, mShared->ws);
    }
};

class SphRasterise final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphRasterise"; }
    void run(SimState& s, StepContext&) override
    {
        sph::rasterise(s, mShared->settings, mShared->ws);
    }
};

class SphSolve final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphSolve"; }
    void run(SimState& s, StepContext& ctx) override
    {
        sph::solve(s, ctx.scene, mShared->settings, ctx.dt, ctx.diag, &mShared->multigrid);
    }
};

/// Two-way: the SPH weights with the liquid's cells counted as full.
class SphWeightsCoupled final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphWeights"; }
    void run(SimState& s, StepContext& ctx) override
    {
        sph::computeWeights(s, mShared->settings, mShared->ws);
        sph::fillLiquid(s, ctx.scene);
    }
};

/// Two-way: the liquid's projection and the SPH solve as one system.
class CoupledProject final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "coupledProject"; }
    void run(SimState& s, StepContext& ctx) override
    {
        sph::solveCoupled(s, ctx.scene, mShared->settings, ctx.dt, ctx.diag,
                          &mShared->multigrid);
    }
};

/// Two-way: dense spray becomes level-set liquid while spray.conversion is active.
class ConvertSpray final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "convertSpray"; }
    void run(SimState& s, StepContext& ctx) override
    {
        if (ctx.scene.spray.conversion.active(s.time))
            sph::convertDense(s, ctx.scene, mShared->settings);
    }
};

class SphGather final : public SphStage {
public:
    using SphStage::SphStage;
    const char* name() const override { return "sphGather"; }
    void run(SimState& s, StepContext& ctx) override
    {
        sph::gather(s, ctx.scene, mShared->settings, mShared->ws, ctx.dt);
    }
};

} // namespace

std::vector<std::unique_ptr<Stage>> makeTwoWayStages(const Scene& scene,
                                                     std::unique_ptr<Stage> extrapolate)
{
    auto shared = std::make_shared<Shared>();
    shared->settings = sph::Settings::fromScene(scene);
    std::vector<std::unique_ptr<Stage>> stages;
    stages.push_back(std::make_unique<SphMove>(shared));
    stages.push_back(std::make_unique<SphWeightsCoupled>(shared));
    stages.push_back(std::make_unique<SphRasterise>(shared));
    stages.push_back(std::make_unique<CoupledProject>(shared));
    stages.push_back(std::move(extrapolate));
    stages.push_back(std::make_unique<SphGather>(shared));
    if (scene.spray.conversion.on) stages.push_back(std::make_unique<ConvertSpray>(shared));
    return stages;
}

std::vector<std::unique_ptr<Stage>> makeSphStages(const Scene& scene)
{
    auto shared = std::make_shared<Shared>();
    shared->settings = sph::Settings::fromScene(scene);
    std::vector<std::unique_ptr<Stage>> stages;
    stages.push_back(std::make_unique<SphMove>(shared));
    stages.push_back(std::make_unique<SphWeights>(shared));
    stages.push_back(std::make_unique<SphRasterise>(shared));
    stages.push_back(std::make_unique<SphSolve>(shared));
    stages.push_back(std::make_unique<SphGather>(shared));
    return stages;
}

} // namespace spindrift
