// SPDX-License-Identifier: Apache-2.0
/// liquid.boundary_layer: relaxation zones toward the analytic sea. A regular wave tank (a layer
/// generating at x-, one absorbing at x+; 1.5 and 1 wavelengths wide, and a wall at x+) against
/// linear theory's incident wave, with the
/// reflection measured by fitting incident and reflected waves to the working zone; a still sea
/// with layers on every side over an active depth; and the scene key's errors.
#include "TestUtil.h"

#include "core/Measures.h"

#include <spindrift/Simulation.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

using namespace spindrift;
using namespace spindrift::test;

namespace {

constexpr double kG = 9.81;

/// kh = 1 at h = 0.3 m, steepness H / L = 1/50 (2 cm cells, 4 cells across), walls on every side
/// but the open top: layers @a layer wavelengths wide at the ends of a working zone two
/// wavelengths long.
struct Tank {
    explicit Tank(double layerWavelengths) : layer(layerWavelengths) {}
    double layer;
    double h = 0.3, k = 1 / 0.3, L = 2 * M_PI * 0.3, H = 2 * M_PI * 0.3 / 50, dx = 0.02;
    double omega() const { return std::sqrt(kG * k * std::tanh(k * h)); }
    int cells() const { return int(std::lround((2 * layer + 2) * L / dx)); }
    /// "open" sides behind the layers at x- and x+ instead of walls.
    bool open = false;
    std::string scene(const std::string& sides) const
    {
        const std::string ends = open ? R"(, "x-": "open", "x+": "open")" : "";
        return R"({ "name": "tank",
          "domain": { "min": [0,0,0], "max": [)" + std::to_string(cells() * dx) + "," +
               std::to_string(23 * dx) + "," + std::to_string(4 * dx) + R"(], "voxel_size": )" +
               std::to_string(dx) + R"(,
            "boundary": { "y+": "open")" + ends + R"( } },
          "time": { "fps": 24, "frames": 192 },
          "liquid": { "initial": [ { "type": "ocean", "level": )" + std::to_string(h) +
               R"(, "waves": [ { "type": "linear", "height": )" + std::to_string(H) +
               R"(, "wavelength": )" + std::to_string(L) + R"( } ] } ],
            "boundary_layer": { "width": )" + std::to_string(layer * L) + R"(, "sides": [)" + sides +
               R"(] } } })";
    }
};

struct WaveFit {
    double incident, reflection, meanLevel;
    double lateLevel; ///< the working zone's mean level over the run's last three periods
};

/// Run @a tank's scene and fit the surface in the working zone (between the layers) over three wave
/// periods from 4.2 s, each column's complex amplitude a(x) (its mean removed), to
/// A_I e^{-ikx} + A_R e^{ikx} by least squares: the incident height 2|A_I|, the reflection
/// coefficient |A_R| / |A_I| (a multi-gauge form of Mansard and Funke's method) and the mean level;
/// then on to frame @a frames and the mean level over its last three periods.
WaveFit runAndFit(const Tank& tank, const std::string& sides, int frames = 191)
{
    Simulation sim(parseScene(tank.scene(sides), "/"));
    const int first = 101, last = 191; // 91 frames: three periods of 1.262 s at 24 fps
    const int i0 = int(tank.layer * tank.L / tank.dx), i1 = int((tank.layer + 2) * tank.L / tank.dx);
    std::vector<std::vector<double>> eta;
    double late = 0;
    int lateFrames = 0;
    for (int f = 1; f <= std::max(last, frames); ++f) {
        sim.advanceFrame();
        if (f > frames - 91) {
            for (int i = i0; i < i1; ++i) late += surfaceHeight(sim.state(), i, 2) / (i1 - i0);
            ++lateFrames;
        }
        if (f < first || f > last) continue;
        std::vector<double> row;
        for (int i = i0; i < i1; ++i) row.push_back(surfaceHeight(sim.state(), i, 2));
        eta.push_back(row);
    }
    using C = std::complex<double>;
    const double w = tank.omega();
    const size_t n = eta.size();
    C s11 = 0, s12 = 0, s22 = 0, b1 = 0, b2 = 0;
    double level = 0;
    for (int i = i0; i < i1; ++i) {
        double mean = 0;
        for (const auto& row : eta) mean += row[i - i0] / n;
        level += mean / (i1 - i0);
        C a = 0;
        for (size_t j = 0; j < n; ++j)
            a += (eta[j][i - i0] - mean) * std::exp(C(0, -w * (first + int(j)) / 24.0));
        a *= 2.0 / double(n);
        const double x = (i + 0.5) * tank.dx;
        const C e1 = std::exp(C(0, -tank.k * x)), e2 = std::exp(C(0, tank.k * x));
        s11 += std::norm(e1);
        s22 += std::norm(e2);
        s12 += std::conj(e1) * e2;
        b1 += std::conj(e1) * a;
        b2 += std::conj(e2) * a;
    }
    const C det = s11 * s22 - std::norm(s12);
    const C incident = (s22 * b1 - s12 * b2) / det;
    const C reflected = (s11 * b2 - std::conj(s12) * b1) / det;
    return {2 * std::abs(incident), std::abs(reflected) / std::abs(incident), level,
            late / lateFrames};
}

} // namespace

TEST(BoundaryLayer, RegularWaveEntersAndLeavesWithUnderTwoPercentReflection)
{
    // The issue's tank: layers one wavelength wide, run for 20 periods (606 frames).
    const Tank narrow(1.0), wide(1.5);
    const WaveFit one = runAndFit(narrow, R"("x-", "x+")", 606);
    const WaveFit layers = runAndFit(wide, R"("x-", "x+")");
    const WaveFit wall = runAndFit(narrow, R"("x-")");
    std::printf("regular wave, kh 1, H/L 1/50, 2 cm: layers one wavelength wide at x- and x+: "
                "incident H %.4f m (target %.4f), reflection %.4f, mean level %+.3f %% of h, "
                "over periods 17.7-20 %+.3f %%; layers 1.5 wavelengths wide: reflection %.4f; a "
                "wall at x+: reflection %.3f\n",
                one.incident, narrow.H, one.reflection, 100 * (one.meanLevel - narrow.h) / narrow.h,
                100 * (one.lateLevel - narrow.h) / narrow.h, layers.reflection, wall.reflection);
    // Linear theory's height, within 5 %; the level held to 0.5 % of the depth for 20 periods; a
    // numerical wave tank's 2 % reflection.
    EXPECT_NEAR(one.incident, narrow.H, 0.05 * narrow.H);
    EXPECT_NEAR(one.meanLevel, narrow.h, 0.005 * narrow.h);
    EXPECT_NEAR(one.lateLevel, narrow.h, 0.005 * narrow.h);
    EXPECT_LT(one.reflection, 0.02);
    EXPECT_LT(layers.reflection, 0.02);
    // Without the absorbing layer the wall sends back most of the wave.
    EXPECT_GT(wall.reflection, 0.5);
}

TEST(BoundaryLayer, OpenSidesBehindTheLayersPassTheSeaWithUnderTwoPercentReflection)
{
    // The same tank with its ends open onto the sea: the faces there move with it, so the
    // water the waves carry crosses them (a wall holds it back), over 10 periods.
    Tank tank(1.0);
    tank.open = true;
    const WaveFit fit = runAndFit(tank, R"("x-", "x+")", 303);
    std::printf("regular wave, open ends behind layers one wavelength wide: incident H %.4f m "
                "(target %.4f), reflection %.4f, mean level %+.3f %% of h, over periods 7.7-10 "
                "%+.3f %%\n",
                fit.incident, tank.H, fit.reflection, 100 * (fit.meanLevel - tank.h) / tank.h,
                100 * (fit.lateLevel - tank.h) / tank.h);
    EXPECT_NEAR(fit.incident, tank.H, 0.05 * tank.H);
    EXPECT_LT(fit.reflection, 0.02);
    EXPECT_NEAR(fit.meanLevel, tank.h, 0.005 * tank.h);
    EXPECT_NEAR(fit.lateLevel, tank.h, 0.005 * tank.h);
}

namespace {

std::string stillSeaWithLayers(double level, double activeDepth, bool openSides = false)
{
    const std::string sides =
        openSides ? R"(, "x-": "open", "x+": "open", "z-": "open", "z+": "open")" : "";
    return R"({ "name": "sea",
      "domain": { "min": [0,0,0], "max": [0.8,1.2,0.6], "voxel_size": 0.025,
                  "boundary": { "y+": "open")" + sides + R"( } },
      "time": { "fps": 24, "frames": 24 },
      "liquid": { "initial": [ { "type": "ocean", "level": )" + std::to_string(level) +
           R"( } ], "active_depth": )" + std::to_string(activeDepth) + R"(,
        "boundary_layer": { "width": 0.2137, "sides": ["x-", "x+", "z-", "z+"] } } })";
}

} // namespace

class StillSea : public ::testing::TestWithParam<bool> {};

TEST_P(StillSea, WithLayersOnEverySideAndAnActiveDepthStaysStill)
{
    const double level = 0.8137, dx = 0.025; // an odd fraction of a cell
    const bool open = GetParam();
    Simulation sim(parseScene(stillSeaWithLayers(level, 0.15, open), "/"));
    const double volume0 = liquidVolume(sim.state());
    double fastest = 0, worstLevel = 0;
    for (int f = 0; f < 24; ++f) {
        sim.advanceFrame();
        const SimState& s = sim.state();
        auto phi = s.surface->getConstAccessor();
        for (auto it = s.velocity->cbeginValueOn(); it; ++it)
            if (s.inDomain(it.getCoord()) && phi.getValue(it.getCoord()) < 0)
                for (int a = 0; a < 3; ++a)
                    fastest = std::max(fastest, double(std::abs((*it)[a])));
    }
    const SimState& s = sim.state();
    ASSERT_GT(s.reservoirTop, 0);
    for (int i = 0; i < s.cells.x(); ++i)
        worstLevel = std::max(worstLevel, std::abs(surfaceHeight(s, i, 3) - level));
    const double volume = liquidVolume(s);
    std::printf("still sea, layers on four sides (%s behind them), active depth: max |u| %.2e "
                "m/s, level error %.4f cells, volume %+.2e %%\n", open ? "open" : "walls",
                fastest, worstLevel / dx, 100 * (volume - volume0) / volume0);
    EXPECT_LT(fastest, 1e-4);
    EXPECT_LT(worstLevel, 0.05 * dx);
    EXPECT_NEAR(volume, volume0, 1e-4 * volume0);
}

INSTANTIATE_TEST_SUITE_P(BoundaryLayer, StillSea, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "OpenSides" : "Walls"; });

TEST(BoundaryLayerScene, BadLayersAreRefusedNamingTheField)
{
    const auto error = sceneErrorOf;
    const std::string base = R"({ "domain": { "min": [0,0,0], "max": [2,1,0.4], "voxel_size": 0.05 },
        "liquid": { "initial": [ { "type": "ocean", "level": 0.5 } ], "boundary_layer": )";
    auto has = [&](const std::string& layer, const std::string& what) {
        const std::string e = error(base + layer + " } }");
        EXPECT_NE(e.find(what), std::string::npos) << e;
    };
    has(R"({ "sides": ["x-"] })", "liquid.boundary_layer.width");
    has(R"({ "width": -1, "sides": ["x-"] })", "liquid.boundary_layer.width");
    has(R"({ "width": 0.5 })", "liquid.boundary_layer.sides");
    has(R"({ "width": 0.5, "sides": [] })", "liquid.boundary_layer.sides");
    has(R"({ "width": 0.5, "sides": ["y+"] })", "liquid.boundary_layer.sides[0]");
    has(R"({ "width": 0.5, "sides": ["x-", "x-"] })", "liquid.boundary_layer.sides[1]");
    has(R"({ "width": 0.5, "sides": ["x-"], "time_constant": 0 })",
        "liquid.boundary_layer.time_constant");
    has(R"({ "width": 0.5, "sides": ["x-"], "speed": 1 })", "speed");
    // An open side behind a layer opens onto the sea, and the scene says so as written.
    const Scene open = parseScene(R"({ "domain": { "min": [0,0,0], "max": [2,1,0.4],
        "voxel_size": 0.05, "boundary": { "x+": "open" } },
        "liquid": { "initial": [ { "type": "ocean", "level": 0.5 } ],
        "boundary_layer": { "width": 0.5, "sides": ["x-", "x+"] } } })", "/");
    EXPECT_TRUE(open.domain.seaSide[1]);
    EXPECT_FALSE(open.domain.seaSide[0]);
    const auto echo = nlohmann::json::parse(sceneToJson(open))["domain"]["boundary"];
    EXPECT_EQ(echo["x+"], "open");
    EXPECT_EQ(echo["x-"], "wall");
    // Two layers across the 0.4 m of z leave no working zone.
    has(R"({ "width": 0.2, "sides": ["z-", "z+"] })", "liquid.boundary_layer.width");
    EXPECT_NE(error(R"({ "domain": { "min": [0,0,0], "max": [2,1,0.4], "voxel_size": 0.05 },
        "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [1,0.5,0.4] } ],
        "boundary_layer": { "width": 0.5, "sides": ["x-"] } } })")
                  .find("liquid.boundary_layer: needs an ocean"),
              std::string::npos);
    EXPECT_EQ(error(base + R"({ "width": 0.3, "sides": ["x-", "z+"], "time_constant": 0.05 } } })"),
              "accepted");
}

