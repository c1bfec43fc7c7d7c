// Load a scene, step it, and check that the liquid kept its volume (a closed tank holds it).
#include <spindrift/Scene.h>
#include <spindrift/SimState.h>
#include <spindrift/Simulation.h>

#include <cmath>
#include <cstdio>

int main(int argc, char** argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: step_scene SCENE.json FRAMES\n");
        return 2;
    }
    try {
        spindrift::Simulation sim(spindrift::loadScene(argv[1]));
        const double v0 = spindrift::liquidVolume(sim.state());
        const int frames = std::atoi(argv[2]);
        for (int f = 0; f < frames; ++f) sim.advanceFrame();
        const double v = spindrift::liquidVolume(sim.state());
        std::printf("stepped %d frames to t = %.4f s: volume %.6f m^3 (%+.3f %% of %.6f)\n", frames,
                    sim.state().time, v, 100 * (v - v0) / v0, v0);
        return std::abs(v - v0) <= 0.01 * v0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "step_scene: %s\n", e.what());
        return 1;
    }
}
