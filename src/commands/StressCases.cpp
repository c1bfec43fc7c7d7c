// SPDX-License-Identifier: Apache-2.0
/// @file StressCases.cpp
/// @brief The stress cases: each scene is small (tens of thousands of cells) so the suite runs in
/// minutes, and each states what a correct run must keep. Volumes and energies at t = 0 come from
/// the shapes (boxes, a sphere, particle counts), not from the solver.
#include "commands/StressCases.h"

#include <cmath>

namespace spindrift::stresscases {

using nlohmann::json;

namespace {

constexpr double kRho = 1000, kG = 9.81;

/// A closed tank 0.6 x 0.4 x 0.04 m at 1 cm (a 4-cell slab: 2D-like, 9,600 cells).
json tank(const std::string& name, int frames, double fps = 24)
{
    json scene = json::parse(R"({
      "domain": { "min": [0,0,0], "max": [0.6,0.4,0.04], "voxel_size": 0.01,
                  "boundary": { "y+": "wall" } },
      "output": { "channels": ["surface", "vel_mac"] } })");
    scene["name"] = name;
    scene["time"] = {{"fps", fps}, {"frames", frames}};
    return scene;
}

json box(const std::vector<double>& lo, const std::vector<double>& hi)
{
    return {{"type", "box"}, {"min", lo}, {"max", hi}};
}

double boxVolume(const std::vector<double>& lo, const std::vector<double>& hi)
{
    return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
}

/// rho g V y_c of a box of liquid over a floor at y = 0 (gravity @a g).
double boxPotential(const std::vector<double>& lo, const std::vector<double>& hi, double g = kG)
{
    return kRho * g * boxVolume(lo, hi) * 0.5 * (lo[1] + hi[1]);
}

/// A case whose liquid is the box [lo, hi] in @a scene: its volume and potential energy at
/// t = 0 come from the box.
StressCase boxCase(const std::string& name, const std::string& what, json scene,
                   const std::vector<double>& lo, const std::vector<double>& hi, double g = kG)
{
    StressCase c;
    c.name = name;
    c.description = what;
    c.scene = std::move(scene);
    c.scene["liquid"] = {{"initial", json::array({box(lo, hi)})}};
    c.initialVolume = boxVolume(lo, hi);
    c.initialPotential = boxPotential(lo, hi, g);
    return c;
}

/// The dam-break column of the tank: 0.2 m wide, 0.3 m tall.
const std::vector<double> kColumnLo{0, 0, 0}, kColumnHi{0.2, 0.3, 0.04};

StressCase damBreak(const std::string& name, const std::string& what, json time, double g = kG)
{
    StressCase c = boxCase(name, what, tank(name, 12), kColumnLo, kColumnHi, g);
    c.scene["time"].update(time);
    if (g != kG) c.scene["physics"] = {{"gravity", {0, -g, 0}}};
    return c;
}

/// An SPH-only block of particles (8 a cell) in the tank's middle, the case's spray keys added.
StressCase sphCase(const std::string& name, const std::string& what, const json& spray,
                   int particles)
{
    StressCase c;
    c.name = name;
    c.description = what;
    c.scene = tank(name, 12);
    c.scene["output"]["channels"] = {"surface", "vel_mac", "spray"};
    c.scene["spray"] = json{{"coupling", "sph_only"}, {"target_particles_per_cell", 8}};
    c.scene["spray"].update(spray);
    const double dx = 0.01;
    c.initialVolume = particles * dx * dx * dx / 8;
    return c;
}

std::vector<StressCase> buildCases()
{
    std::vector<StressCase> cases;

    // Large steps. max_cfl (10) caps what cfl 50 asks for, and substeps are raised past
    // max_substeps 1 to keep it (with a warning); without that a CFL-50 step lost 35 %.
    cases.push_back(damBreak("cfl10", "dam break, time.cfl 10, max_substeps 1",
                             {{"cfl", 10}, {"max_substeps", 1}}));
    cases.push_back(damBreak("cfl50", "dam break, time.cfl 50, max_substeps 1",
                             {{"cfl", 50}, {"max_substeps", 1}}));
    cases.back().quick = cases[0].quick = true;
    cases[0].quickFrames = cases[1].quickFrames = 8;

    // 100 g at 1 cm with max_substeps 40 (it used to lose all its liquid by frame 9).
    cases.push_back(damBreak("gravity_100g", "dam break at 100 g, 1 cm cells, max_substeps 40",
                             {{"max_substeps", 40}, {"frames", 8}}, 100 * kG));
    // Volume control's time constant is in seconds (0.05 s), ten times slower against a flow
    // at 100 g: the impact's loss is returned over frames, not within one.
    cases.back().volumeLo = -0.15;
    cases.back().endLo = -0.05;
    cases.back().quickFrames = 8;
    cases.back().quick = true;

    {   // Zero gravity (no sqrt(g dx) in the step): a drifting sphere. Nothing may add energy.
        StressCase c;
        c.name = "gravity_0";
        c.description = "zero gravity: a sphere drifting at 0.25 m/s";
        c.scene = tank("gravity_0", 12);
        c.scene["domain"]["max"] = {0.32, 0.3, 0.3};
        c.scene["physics"] = {{"gravity", {0, 0, 0}}};
        const double r = 0.0637;
        c.scene["liquid"] = {{"initial", {{{"type", "sphere"}, {"center", {0.1, 0.15, 0.15}},
                                            {"radius", r}, {"velocity", {0.25, 0, 0}}}}}};
        c.initialVolume = 4.0 / 3.0 * M_PI * r * r * r;
        c.initialKinetic = 0.5 * kRho * c.initialVolume * 0.25 * 0.25;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }

    {   // A closed box entirely full: the pressure system is singular (no Dirichlet cell).
        json scene = tank("full_box", 12);
        scene["domain"]["max"] = {0.2, 0.2, 0.2};
        scene["domain"]["voxel_size"] = 0.02;
        const std::vector<double> lo{0, 0, 0}, hi{0.2, 0.2, 0.2};
        StressCase c = boxCase("full_box", "closed box full of liquid (singular pressure system)",
                               scene, lo, hi);
        c.volumeLo = -0.01;
        c.volumeHi = 0.01;
        c.quick = true;
        c.quickFrames = 4;
        cases.push_back(c);

        // ... and with a single air cell in a top corner (one Dirichlet cell).
        StressCase d = c;
        d.name = "one_air_cell";
        d.description = "closed box full but for one air cell in a corner";
        d.scene["name"] = d.name;
        d.scene["liquid"]["initial"] = {box({0, 0, 0}, {0.2, 0.18, 0.2}),
                                        box({0, 0.18, 0}, {0.2, 0.2, 0.18}),
                                        box({0, 0.18, 0.18}, {0.18, 0.2, 0.2})};
        d.initialVolume = boxVolume(lo, hi) - 0.02 * 0.02 * 0.02;
        d.volumeLo = -0.02;
        d.volumeHi = 0.02;
        cases.push_back(d);
    }

    {   // A wall of liquid one voxel thick, at an odd fraction of a cell, collapses into a
        // narrow tank (5 cells wide: it ends as a pool 6 cells deep, which the grid can hold).
        json scene = tank("sheet_one_voxel", 12);
        scene["domain"]["max"] = {0.05, 0.4, 0.04};
        StressCase c = boxCase("sheet_one_voxel",
                               "a standing sheet one voxel thick collapses in a 5 cm tank", scene,
                               {0.0237, 0, 0}, {0.0337, 0.3, 0.04});
        // Under two cells thick the sheet is below the level set's resolution: sampled, it
        // holds 63 % (the surface is shifted to hold it all, with a warning); the markers then
        // swell it by a fifth to a third in frame 1 (+22 % at CFL 2, +35 % at CFL 1) and it
        // loses half as it falls. A user who allows no gain past 5 % sets max_error so: the run
        // stops cleanly at frame 1.
        c.scene["liquid"]["volume_control"] = {{"max_error", 0.05}};
        c.volumeLo = -0.25;
        c.volumeHi = 0.05;
        c.endLo = -0.05;
        c.quick = true;
        c.quickFrames = 8;
        cases.push_back(c);
    }

    {   // A single liquid voxel: below what a level set can hold (a drop under two cells
        // across): it may vanish, but never crash, blow up or gain volume.
        StressCase c = boxCase("single_voxel", "a single liquid voxel", tank("single_voxel", 12),
                               {0.3, 0.2, 0.01}, {0.31, 0.21, 0.02});
        c.volumeLo = -1.0;
        c.volumeHi = 0.05;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }

    {   // A 10 cm drop falling in the middle of a 100 m box (1000 times its size: 1e12 cells
        // in the box). Cost must follow the drop; nothing may reach the far walls.
        StressCase c;
        c.name = "huge_domain";
        c.description = "a 10 cm drop falls in a 100 m domain (1e12 cells in the box)";
        c.scene = tank(c.name, 12);
        c.scene["domain"]["max"] = {100, 100, 100};
        const double r = 0.05;
        c.scene["liquid"] = {{"initial", {{{"type", "sphere"}, {"center", {50.0037, 50, 50}},
                                            {"radius", r}}}}};
        c.initialVolume = 4.0 / 3.0 * M_PI * r * r * r;
        c.initialPotential = kRho * kG * c.initialVolume * 50;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }

    {   // A collider overlapping the initial liquid: the liquid inside it is not liquid.
        StressCase c = damBreak("collider_overlap", "a box collider overlaps the initial column",
                                json::object());
        c.scene["colliders"] = {box({0.1, 0, 0}, {0.3, 0.1, 0.04})};
        c.initialVolume -= 0.1 * 0.1 * 0.04;
        c.initialPotential -= kRho * kG * 0.1 * 0.1 * 0.04 * 0.05;
        c.scene["output"]["channels"].push_back("collider");
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);

        // A collider filling the whole domain: no liquid can exist.
        StressCase d = damBreak("collider_fills_domain", "a collider fills the whole domain",
                                json::object());
        d.scene["colliders"] = {box({-0.1, -0.1, -0.1}, {0.7, 0.5, 0.14})};
        d.initialVolume = 0;
        d.initialPotential = 0;
        d.mayRefuse = true;
        d.quick = true;
        d.quickFrames = 4;
        cases.push_back(d);
    }

    {   // A paddle through a pool at 50 m/s for 1 cm of travel... 0.5 m in 10 ms.
        const std::vector<double> lo{0, 0, 0}, hi{0.6, 0.12, 0.04};
        StressCase c = boxCase("collider_50ms", "a box collider crosses a pool at 50 m/s",
                               tank("collider_50ms", 8, 100), lo, hi);
        c.scene["colliders"] = {{{"type", "box"}, {"min", {0.02, 0.02, -0.01}},
                                 {"max", {0.06, 0.2, 0.05}},
                                 {"motion", {{"translate", {{0, 0, 0, 0}, {0.01, 0.5, 0, 0}}}}}}};
        c.scene["output"]["channels"].push_back("collider");
        // The paddle displaces liquid (the volume the collider covers changes): bounds +-10 %.
        c.initialVolume -= 0.04 * 0.1 * 0.04;
        c.volumeLo = -0.10;
        c.volumeHi = 0.10;
        // A bat gives at most twice its speed: 1/2 rho V (2 v)^2 over the liquid it can touch.
        c.extraEnergy = 0.5 * kRho * boxVolume(lo, hi) * 100.0 * 100.0;
        // Liquid thrown at 160 m/s into a 4-cell slab leaves films under a cell on the walls:
        // -16 % then +17 %. A user who needs 10 % sets max_error so: the run stops cleanly.
        c.scene["liquid"]["volume_control"] = {{"max_error", 0.10}};
        c.quick = false;
        c.quickFrames = 3;
        cases.push_back(c);
    }

    {   // A source jets at 100 m/s into a plate half a cell thick.
        StressCase c;
        c.name = "jet_100ms";
        c.description = "a source jets at 100 m/s into a collider half a cell thick";
        c.scene = tank(c.name, 6, 100);
        c.scene["liquid"] = {{"initial", json::array()},
                             {"sources", {{{"type", "box"}, {"min", {0.02, 0.13, 0}},
                                           {"max", {0.06, 0.17, 0.04}}, {"velocity", {100, 0, 0}},
                                           {"start", 0}, {"end", 0.03}}}}};
        c.scene["colliders"] = {box({0.5, 0.0, -0.01}, {0.505, 0.4, 0.05})};
        c.scene["output"]["channels"].push_back("collider");
        // A shot like this is run with spray: the splash the level set cannot hold becomes
        // two-way SPH particles, counted in the volume (dx^3 / n_t each).
        c.scene["spray"] = {{"coupling", "two_way"}};
        c.scene["output"]["channels"].push_back("spray");
        c.volumeFromTarget = true;
        c.volumeLo = -0.15;
        c.volumeHi = 0.10;
        c.sourceEnergyPerVolume = kRho * (0.5 * 100.0 * 100.0 + kG * 0.17);
        // The splash at the plate thins below a cell faster than the spray takes it (-10 %
        // in frame 1, -18 % in frame 2, -32 % in frame 3): stopped at the bound.
        c.scene["liquid"]["volume_control"] = {{"max_error", 0.15}};
        cases.push_back(c);
    }

    // SPH: density targeting far from the current density, with a stiff dtau.
    for (const auto& [name, factor] : {std::pair<const char*, double>{"sph_target_100x", 100},
                                       {"sph_target_0.01x", 0.01}}) {
        const int particles = 20 * 10 * 4 * 8;
        StressCase c = sphCase(
            name, std::string("SPH density targeting at ") + (factor > 1 ? "100x" : "0.01x") +
                      " the density, dtau 1e-3 s",
            {{"target_density", factor},
             {"dtau", 1e-3},
             {"initial", {{{"type", "box"}, {"min", {0.2, 0.0, 0}}, {"max", {0.4, 0.1, 0.04}},
                           {"particles_per_cell", 8}}}}},
            particles);
        c.initialPotential = kRho * kG * c.initialVolume * 0.05;
        // Targeting is work done on the particles: a divergence ln(n_t / n) / dtau over the
        // block's half-width L gives speeds up to |ln f| L / dtau.
        const double v = std::abs(std::log(factor)) * 0.1 / 1e-3;
        c.extraEnergy = 0.5 * kRho * c.initialVolume * v * v;
        // The volume counts particles (dx^3 / n_t each): targeting moves them, never makes or
        // deletes them.
        c.volumeLo = -0.01;
        c.volumeHi = 0.01;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }
    {   // Every SPH particle at one point (zero distances, a kernel sum of n W(0)).
        json points = json::array();
        for (int i = 0; i < 400; ++i) points.push_back({0.3137, 0.2, 0.02});
        StressCase c = sphCase("sph_same_point", "400 SPH particles at the same point",
                               {{"initial", {{{"type", "points"}, {"positions", points}}}}}, 400);
        c.initialPotential = kRho * kG * c.initialVolume * 0.2;
        c.volumeLo = -0.01;
        c.volumeHi = 0.01;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }
    {   // SPH particles seeded inside a collider: they leave it or are dropped, never explode.
        const int particles = 10 * 10 * 4 * 8;
        StressCase c = sphCase(
            "sph_in_collider", "SPH particles initialised inside a collider",
            {{"initial", {{{"type", "box"}, {"min", {0.25, 0.05, 0}}, {"max", {0.35, 0.15, 0.04}},
                           {"particles_per_cell", 8}}}}},
            particles);
        c.scene["colliders"] = {box({0.2, 0.0, -0.01}, {0.4, 0.2, 0.05})};
        c.initialPotential = kRho * kG * c.initialVolume * 0.1;
        c.volumeLo = -1.0;  // particles in a collider may be dropped
        c.volumeHi = 0.01;
        c.quick = true;
        c.quickFrames = 6;
        cases.push_back(c);
    }
    return cases;
}

} // namespace

const std::vector<StressCase>& allStressCases()
{
    static const std::vector<StressCase> cases = buildCases();
    return cases;
}

} // namespace spindrift::stresscases
