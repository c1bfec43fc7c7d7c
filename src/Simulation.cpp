// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Simulation.h>

#include "core/AirProjection.h"
#include "core/Approach.h"
#include "core/Colliders.h"
#include "core/Fields.h"
#include "core/VolumeWatch.h"
#include "io/ClosedSurface.h"
#include "sph/OneWay.h"
#include "stages/Stage.h"


#include <sys/resource.h>

#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <unordered_set>

namespace spindrift {

namespace {
/// The liquid's fastest face, what the step and the CFL record follow. With the air projection
/// the air band's faces may outrun the liquid (air squeezed out of a closing gap): then only the
/// faces within a cell of the liquid count, the ones its surface moves with.
double liquidSpeed(const SimState& s, const Scene& scene)
{
    return scene.solver.airProjection ? maxLiquidFaceVelocity(s) : maxVelocity(*s.velocity);
}
} // namespace


using namespace openvdb;

double peakMemoryMB()
{
    struct rusage usage {};
    getrusage(RUSAGE_SELF, &usage);
    return double(usage.ru_maxrss) / 1024.0; // ru_maxrss is in kB on Linux
}

double stateMemoryMB(const SimState& s)
{
    double bytes = 0;
    for (const GridBase* g : {static_cast<const GridBase*>(s.surface.get()),
                              static_cast<const GridBase*>(s.velocity.get()),
                              static_cast<const GridBase*>(s.pressure.get()),
                              static_cast<const GridBase*>(s.collider.get()),
                              static_cast<const GridBase*>(s.sph.weight.get()),
                              static_cast<const GridBase*>(s.sph.faceWeight.get()),
                              static_cast<const GridBase*>(s.sph.rasterised.get()),
                              static_cast<const GridBase*>(s.sph.spread.get()),
                              static_cast<const GridBase*>(s.sph.velocity.get()),
                              static_cast<const GridBase*>(s.sph.pressure.get()),
                              static_cast<const GridBase*>(s.air.get())})
        if (g) bytes += double(g->memUsage());
    for (const ParticleSet* p : {&s.particles, &s.spray, &s.foam, &s.mist})
        bytes += double(p->memoryBytes());
    return bytes / 1048576.0;
}

Simulation::Simulation(const Scene& scene) : Simulation(scene, makeInitialState(scene)) {}

Simulation::Simulation(const Scene& scene, SimState state)
    : mScene(scene), mState(std::move(state))
{
    mState.reservoirTop = reservoirTopRow(mScene);  // from the scene (a checkpoint holds none)
    // Checkpoints written before the SPH particles had their own set hold them among the
    // markers: move them to `spray`, where every SPH stage looks.
    if (sph::removedBecomeSph(mScene.spray) &&
        mState.particles.moveKindTo(ParticleKind::Spray, mState.spray)) {
        mState.particles.sortByLeaf(*mState.xform);
        mState.spray.sortByLeaf(*mState.xform);
    }
    buildStages();
}

Simulation::~Simulation() = default;

/// The substep, top to bottom. A stage the scene does not need is not built at all.
void Simulation::buildStages()
{
    const SpraySpec& spray = mScene.spray;
    // SPH alone with no level-set liquid needs none of the grid stages.
    const bool grid = !(spray.coupling == SpraySpec::Coupling::SphOnly &&
                        mScene.liquid.initial.empty() && mScene.liquid.sources.empty());
    const bool moving = std::any_of(mScene.colliders.begin(), mScene.colliders.end(),
                                    [](const ShapeSpec& c) { return c.moves(); });
    mMovingColliders = moving;
    if (mScene.domain.follow.enabled()) mStages.push_back(makeFollowWindowStage(mScene));
    if (moving) mStages.push_back(makeMoveCollidersStage(mScene));
    if (grid) {
        if (mScene.pls.enabled) mStages.push_back(makeAdvectParticlesStage(mScene));
        mStages.push_back(makeAdvectStage(mScene));
        if (mScene.pls.enabled) mStages.push_back(makeCorrectLevelSetStage(mScene));
        if (!mScene.liquid.sources.empty()) mStages.push_back(makeLiquidSourcesStage(mScene));
        if (!mScene.liquid.sinks.empty()) mStages.push_back(makeLiquidSinksStage(mScene));
        if (mState.reservoirTop > 0) mStages.push_back(makeReservoirStage(mScene));
        if (mScene.liquid.boundaryLayer.enabled())
            mStages.push_back(makeBoundaryLayerStage(mScene));
        // Friction before the forces: it takes the flow's tangential velocity at the walls, not
        // the gravity the pressure is about to balance (after them, a wetted wall kept a film a
        // cell thick that the unbalanced pressure pushed up: a no-slip dam break gained 17 %).
        if (mScene.physics.wallFriction > 0) mStages.push_back(makeWallFrictionStage(mScene));
        const auto& g = mScene.physics.gravity;
        if (g[0] != 0 || g[1] != 0 || g[2] != 0 || mScene.physics.vorticity > 0)
            mStages.push_back(makeForcesStage(mScene));
        if (spray.twoWay()) {
            for (auto& stage : makeTwoWayStages(mScene, makeExtrapolateStage(mScene)))
                mStages.push_back(std::move(stage));
        } else {
            mStages.push_back(makeProjectStage(mScene));
            mStages.push_back(makeExtrapolateStage(mScene));
        }
        if (spray.enabled() && mScene.pls.enabled && mScene.pls.removedParticles &&
            spray.foamLifetime > 0)
            mStages.push_back(makeFoamStage(mScene));
    }
    if (spray.coupling == SpraySpec::Coupling::SphOnly)
        for (auto& stage : makeSphStages(mScene)) mStages.push_back(std::move(stage));
    if (mScene.mist.enabled) mStages.push_back(makeMistStage(mScene));
    if (spray.oneWay()) mOneWay = std::make_unique<sph::OneWaySpray>(mScene);
}

void Simulation::advanceOneWaySpray(double frameStart, double frameEnd,
                                    const std::function<bool()>& interrupted, FrameStats& stats)
{
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    // The spray sees the liquid as the cache holds it: the closed surface and the MAC faces.
    SimState view = sph::oneWayView(mState, closedSurface(mState), mState.velocity);
    view.time = frameStart;
    try {
        const sph::OneWayStats st = mOneWay->advance(view, frameEnd, interrupted);
        stats.spraySubsteps = st.substeps;
    } catch (...) {
        sph::moveBack(view, mState);
        throw;
    }
    sph::moveBack(view, mState);
    // This frame's removed markers join the spray as they stand now (their flight so far was
    // the same ballistic path in both sets).
    if (!mState.sprayPending.empty()) {
        const std::unordered_set<int64_t> ids(mState.sprayPending.begin(), mState.sprayPending.end());
        const ParticleSet& p = mState.particles;
        for (size_t i = 0; i < p.size(); ++i)
            if (p.kind[i] == ParticleKind::Spray && ids.count(p.id[i]))
                mState.spray.add(p.position[i], p.velocity[i], p.radius[i], ParticleKind::Spray);
        mState.sprayPending.clear();
        mState.spray.sortByLeaf(*mState.xform);
    }
    stats.stageSeconds.emplace_back("oneWaySpray",
                                    std::chrono::duration<double>(Clock::now() - t0).count());
}

std::vector<std::string> Simulation::stageNames() const
{
    std::vector<std::string> names;
    for (const auto& s : mStages) names.emplace_back(s->name());
    if (mOneWay) names.emplace_back("oneWaySpray");
    return names;
}

/// Largest |v| component of the SPH particles, -1 without any; NaN if any is not finite.
double Simulation::maxSprayVelocity() const
{
    // Off and one-way: `particles` holds ballistic removed markers, which set no step length
    // (one-way's spray steps in its own pass); sph_only and two_way: the SPH set, `spray`.
    if (!sph::removedBecomeSph(mScene.spray)) return -1.0;
    const ParticleSet& p = mState.spray;
    return tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, p.size()), -1.0,
        [&](const tbb::blocked_range<size_t>& r, double m) {
            for (size_t i = r.begin(); i != r.end(); ++i) {
                for (int a = 0; a < 3; ++a) {
                    const double v = std::abs(double(p.velocity[i][a]));
                    if (!(v <= m)) m = std::isfinite(v) ? v : std::numeric_limits<double>::quiet_NaN();
                    if (std::isnan(m)) return m;
                }
            }
            return m;
        },
        [](double a, double b) { return std::isnan(a) || std::isnan(b) ? std::nan("") : std::max(a, b); });
}

/// SPH particles * dx^3 / target_particles_per_cell (m^3); 0 without spray.
double Simulation::sprayVolume() const
{
    if (!mScene.spray.enabled()) return 0;
    const double dx = mState.voxelSize();
    const size_t n = mState.spray.size();
    return double(n) * dx * dx * dx / mScene.spray.targetParticlesPerCell;
}

/// The longest step in which the fastest face (liquid, spray or moving collider), with what
/// gravity adds during the step, moves at most @a cfl cells.
/// The fastest liquid or spray source switched on during [t0, t1): its velocity is imposed
/// inside the step, after the step length was chosen from the fields (a 100 m/s jet starting
/// from rest took one 10 ms step and lost 96 % of what it emitted).
static double activeSourceSpeed(const Scene& scene, double t0, double t1)
{
    auto speed = [](const auto& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
    double fastest = 0;
    for (const LiquidSourceSpec& src : scene.liquid.sources)
        if (t1 > src.start && t0 < src.end) fastest = std::max(fastest, speed(src.shape.velocity));
    for (const SphShapeSpec& src : scene.spray.sources)
        if (t1 > src.start && t0 < src.end) fastest = std::max(fastest, speed(src.velocity));
    return fastest;
}

/// A frame whose liquid volume control could not hold stops the run before it is written: a
/// finished run that lost a quarter of its water is not a result.
void Simulation::checkVolumeHeld(const FrameStats& stats) const
{
    const VolumeControlSpec& vc = mScene.liquid.volumeControl;
    if (!vc.enabled || !(vc.maxError > 0) || !(stats.volumeTarget > 0)) return;
    // Two-way spray's exchanges with the liquid move the target (bookSprayExchange).
    const double error = stats.liquidVolume / stats.volumeTarget - 1;
    if (std::abs(error) <= vc.maxError) return;
    char buf[400];
    std::snprintf(buf, sizeof(buf),
                  "frame %d: the liquid's volume is %.1f %% %s its target, beyond "
                  "liquid.volume_control.max_error %g (lower time.cfl, refine "
                  "domain.voxel_size, or raise max_error and resume)",
                  stats.frame, 100 * std::abs(error), error < 0 ? "below" : "above", vc.maxError);
    throw SimulationError(buf);
}

std::string substepsRaisedReason(const FrameStats& s)
{
    return "frame " + std::to_string(s.frame) + ": " + std::to_string(s.substeps) +
           " substeps, more than time.max_substeps, " +
           (s.raisedForApproach ? "so that liquid closing on a wall or collider across air "
                                  "closes at most time.approach_cfl of the gap a step"
                                : "to keep the CFL under time.max_cfl");
}

double Simulation::stepAtCfl(double cfl, double sprayCfl, double timeLeft, bool* byApproach) const
{
    const auto& g = mScene.physics.gravity;
    const double gmag = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    const double spray = maxSprayVelocity();
    const double sprayStep = spray >= 0 || std::isnan(spray)
                                 ? cflStepLength(spray, gmag, mState.voxelSize(), sprayCfl)
                                 : std::numeric_limits<double>::infinity();
    double fastest = liquidSpeed(mState, mScene);
    if (mState.colliderVelocity) fastest = std::max(fastest, maxVelocity(*mState.colliderVelocity));
    if (mMovingColliders)
        fastest = std::max(fastest,
                           colliderTranslationSpeed(mScene, mState.time, mState.time + timeLeft));
    fastest = std::max(fastest, activeSourceSpeed(mScene, mState.time, mState.time + timeLeft));
    const double liquidStep = cflStepLength(fastest, gmag, mState.voxelSize(), cfl);
    // Liquid closing on a solid across air: within the cells this step can cross.
    const double approach =
        approachStepLength(mState, mScene, mScene.time.approachCfl, int(std::ceil(cfl)) + 1);
    if (byApproach) *byApproach = approach < liquidStep && approach < sprayStep;
    return std::min(std::min(liquidStep, approach), sprayStep);
}

/// Split what is left of the frame evenly into steps no longer than @a longest (no sliver
/// step at the frame's end).
static double evenStep(double timeLeft, double longest)
{
    if (!(longest < timeLeft)) return timeLeft;
    return timeLeft / std::max(1.0, std::ceil(timeLeft / longest - 1e-9));
}

double Simulation::substepLength(double timeLeft) const
{
    const double sprayCfl = std::min(mScene.spray.cfl, mScene.time.maxCfl);
    return evenStep(timeLeft, stepAtCfl(liquidCfl(mScene), sprayCfl, timeLeft));
}

FrameStats Simulation::advanceFrame(const std::function<bool()>& interrupted,
                                    const std::function<void(int)>& onSubstep)
{
    using Clock = std::chrono::steady_clock;
    const auto frameStart = Clock::now();
    FrameStats stats;
    const int framesDone = mState.frame + 1;
    stats.frame = cacheFrame(framesDone);
    std::vector<double> stageSeconds(mStages.size(), 0.0);

    const double frameEnd = double(framesDone) / mScene.time.fps;
    const double frameBegin = mState.time;
    const double dx = mState.voxelSize();
    while (mState.time < frameEnd - 1e-12 * frameEnd) {
        if (interrupted && interrupted()) throw Interrupted();
        const double timeLeft = frameEnd - mState.time;
        double dt = substepLength(timeLeft);
        if (stats.substeps + 1 >= mScene.time.maxSubsteps && dt < timeLeft) {
            // The frame should end in this step; it may exceed `cfl` but never `max_cfl`,
            // beyond which the interface loses its volume: then the frame takes more steps.
            bool byApproach = false;
            const double ceiling =
                stepAtCfl(mScene.time.maxCfl, mScene.time.maxCfl, timeLeft, &byApproach);
            if (ceiling >= timeLeft) {
                dt = timeLeft;
                stats.substepsLimited = true;
            } else {
                dt = evenStep(timeLeft, ceiling);
                stats.substepsRaised = true;
                stats.raisedForApproach = stats.raisedForApproach || byApproach;
            }
        }
        stats.maxCfl = std::max(
            stats.maxCfl, std::max(liquidSpeed(mState, mScene), maxSprayVelocity()) * dt / dx);

        SubstepDiagnostics diag;
        StepContext ctx{mScene, dt, diag, dt >= timeLeft};
        const bool measure = mScene.output.stageVolumes;
        if (measure && stats.stageVolumes.empty())
            for (const auto& stage : mStages) stats.stageVolumes.push_back({stage->name()});
        double liquid = measure ? liquidVolume(mState) : 0, spray = measure ? sprayVolume() : 0;
        for (size_t i = 0; i < mStages.size(); ++i) {
            const auto t0 = Clock::now();
            mStages[i]->run(mState, ctx);
            stageSeconds[i] += std::chrono::duration<double>(Clock::now() - t0).count();
            if (!measure) continue;
            const double l = liquidVolume(mState), p = sprayVolume();
            stats.stageVolumes[i].liquid += l - liquid;
            stats.stageVolumes[i].spray += p - spray;
            liquid = l;
            spray = p;
        }
        mState.time = dt >= timeLeft ? frameEnd : mState.time + dt;
        ++stats.substeps;

        stats.pressureIterations = std::max(stats.pressureIterations, diag.pressureIterations);
        stats.sphIterations = std::max(stats.sphIterations, mState.sph.iterations);
        stats.pressureResidual = std::max(stats.pressureResidual, diag.pressureResidual);
        if (!diag.pressureConverged) ++stats.pressureFailures;
        stats.pressureUnknowns = diag.pressureUnknowns;
        stats.pressureIterationsTotal += diag.pressureIterations;
        stats.pressureSolveSeconds += diag.pressureSolveSeconds;
        stats.pressureSetupSeconds += diag.pressureSetupSeconds;
        stats.maxVolumeDivergence =
            std::max(stats.maxVolumeDivergence, std::abs(diag.volumeDivergence));
        if (hasNonFinite(*mState.velocity) || hasNonFinite(*mState.surface) ||
            !std::isfinite(maxSprayVelocity()))
            throw SimulationError("the solver produced NaN or infinite values in frame " +
                                  std::to_string(stats.frame) + ", substep " +
                                  std::to_string(stats.substeps));
        if (onSubstep) onSubstep(stats.substeps);
    }
    if (mOneWay) advanceOneWaySpray(frameBegin, frameEnd, interrupted, stats);
    mState.frame = framesDone;

    for (size_t i = 0; i < mStages.size(); ++i)
        stats.stageSeconds.insert(stats.stageSeconds.begin() + i,
                                  {mStages[i]->name(), stageSeconds[i]});
    measure(stats);
    if (!mVolumeWarned) {
        stats.volumeWarning =
            volumeWarning(mScene, mState, stats.frame, stats.liquidVolume);
        mVolumeWarned = !stats.volumeWarning.empty(); // once a run: report.json has the volumes
    }
    checkVolumeHeld(stats);
    stats.wallSeconds = std::chrono::duration<double>(Clock::now() - frameStart).count();
    stats.peakMemoryMB = peakMemoryMB();
    return stats;
}

FrameStats Simulation::currentStats() const
{
    FrameStats stats;
    stats.frame = cacheFrame(mState.frame);
    measure(stats);
    stats.peakMemoryMB = peakMemoryMB();
    return stats;
}

void Simulation::measure(FrameStats& stats) const
{
    stats.time = mState.time;
    stats.maxVelocity = std::max(liquidSpeed(mState, mScene), maxSprayVelocity());
    stats.liquidVoxels = mState.surface->activeVoxelCount();
    stats.markerParticles = mState.particles.count(ParticleKind::Negative) +
                            mState.particles.count(ParticleKind::Positive);
    stats.sprayParticles = mScene.spray.enabled() ? mState.spray.size()
                                                  : mState.particles.count(ParticleKind::Spray);
    stats.foamParticles = mState.foam.size();
    stats.mistParticles = mState.mist.size();
    stats.bubbleParticles = mState.particles.count(ParticleKind::Bubble);
    if (mScene.spray.enabled()) {
        stats.sprayVolume = sprayVolume();
        stats.sphUnknowns = mState.sph.unknowns;
    }
    stats.velocityVoxels = mState.velocity->activeVoxelCount();
    stats.liquidVolume = liquidVolume(mState);
    stats.volumeTarget = mState.volumeTarget;
}

} // namespace spindrift
