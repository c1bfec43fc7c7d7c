// SPDX-License-Identifier: Apache-2.0
/// Ocean shots: the ocean's initial surface and velocity against the wave formulas, a solitary
/// wave's crest speed and height over ten depths of travel, and liquid.active_depth (a still sea
/// stays still, cost follows the surface's area and not the depth).
#include "PhysicsUtil.h"
#include "TestUtil.h"

#include "core/Ocean.h"

#include <spindrift/Simulation.h>

#include <gtest/gtest.h>

#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

using namespace spindrift;
using namespace spindrift::test;

namespace {

constexpr double kG = 9.81;

/// A 4-cell-thick flume: x in [0, length], y in [0, height], z in [0, 4 dx], y+ open.
std::string flume(double length, double height, double dx, const std::string& liquid,
                  const std::string& extra = "")
{
    return R"({ "name": "flume",
      "domain": { "min": [0,0,0], "max": [)" + std::to_string(length) + "," +
           std::to_string(height) + "," + std::to_string(4 * dx) + R"(], "voxel_size": )" +
           std::to_string(dx) + R"( },
      "time": { "fps": 30, "frames": 30 },
      "liquid": )" + liquid + extra + "}";
}

/// Crest of a solitary wave along the row k = 0: the centroid of the wave's part above half its
/// height (a single highest column jumps with sub-millimetre ripples on the broad crest), and
/// the height there, interpolated.
std::pair<double, double> crest(const SimState& s, double level)
{
    const double dx = s.voxelSize();
    std::vector<double> eta(s.cells.x());
    double top = 0;
    for (int i = 0; i < s.cells.x(); ++i) top = std::max(top, eta[i] = surfaceHeight(s, i, 0) - level);
    double sum = 0, moment = 0;
    for (int i = 0; i < s.cells.x(); ++i)
        if (eta[i] > 0.5 * top) {
            sum += eta[i] - 0.5 * top;
            moment += (eta[i] - 0.5 * top) * (i + 0.5) * dx;
        }
    const double x = moment / sum, f = x / dx - 0.5;
    const int i = int(std::floor(f));
    return {x, (1 - (f - i)) * eta[i] + (f - i) * eta[i + 1] + level};
}

double solitaryEta(double H, double h, double x)
{
    const double K = std::sqrt(3 * H / (4 * h * h * h));
    const double c = std::cosh(K * x);
    return H / (c * c);
}

/// Least-squares slope of @a x against @a t over samples @a from to the end.
double slope(const std::vector<double>& t, const std::vector<double>& x, size_t from)
{
    double st = 0, sx = 0, stt = 0, stx = 0;
    const double n = double(t.size() - from);
    for (size_t i = from; i < t.size(); ++i) {
        st += t[i]; sx += x[i]; stt += t[i] * t[i]; stx += t[i] * x[i];
    }
    return (n * stx - st * sx) / (n * stt - st * st);
}

} // namespace

TEST(Ocean, InitialSurfaceMatchesTheSolitaryFormulaWithinATenthOfACell)
{
    // Level and crest at odd fractions of a cell (not on centres or faces).
    const double dx = 0.01, h = 0.1037, H = 0.0207, x0 = 0.8133;
    const Scene scene = parseScene(
        flume(2.0, 0.2, dx,
              R"({ "initial": [ { "type": "ocean", "level": 0.1037, "waves": [
                  { "type": "solitary", "height": 0.0207, "x0": 0.8133 } ] } ] })"),
        "/");
    const SimState s = makeInitialState(scene);
    double worst = 0;
    for (int i = 0; i < s.cells.x(); ++i) {
        const double x = (i + 0.5) * dx;
        worst = std::max(worst, std::abs(surfaceHeight(s, i, 0) - h - solitaryEta(H, h, x - x0)));
    }
    std::printf("solitary initial surface: max error %.4f cells\n", worst / dx);
    EXPECT_LT(worst, 0.1 * dx);

    // The published Boussinesq profile (h = 1 m) scaled to this depth agrees with the formula the
    // ocean uses: x and eta scale with h at fixed H / h.
    const auto rows = readCsv("solitary_wave_boussinesq_profiles.csv");
    int compared = 0;
    for (const auto& r : rows) {
        if (std::abs(r[0] - 0.2) > 1e-9) continue;
        const double Hs = 0.2 * h, xs = r[3] * h, eta = r[4] * h;
        EXPECT_NEAR(solitaryEta(Hs, h, xs), eta, 1e-4 * h) << "x = " << xs;
        ++compared;
    }
    EXPECT_GT(compared, 20);

    // Under the crest the horizontal velocity is the long-wave u = c eta / (h + eta).
    const double c = std::sqrt(kG * (h + H));
    auto vel = s.velocity->getConstAccessor();
    const int ic = int(std::lround(x0 / dx));  // face ic at x = ic dx
    const double eta = solitaryEta(H, h, ic * dx - x0);
    EXPECT_NEAR(vel.getValue(openvdb::Coord(ic, 3, 0))[0], c * eta / (h + eta), 1e-4);
}

TEST(Ocean, StokesWaveHasItsSecondOrderCrestAndTrough)
{
    // Deep-ish water: second-order Stokes lifts crests and flattens troughs by b = k a^2 / 4 *
    // cosh(kh) (2 + cosh 2kh) / sinh^3(kh) (Dean & Dalrymple 1991); crest to trough stays H.
    const double dx = 0.01, h = 0.3013, H = 0.06, L = 0.8;
    const Scene scene = parseScene(
        flume(1.6, 0.5, dx,
              R"({ "initial": [ { "type": "ocean", "level": 0.3013, "waves": [
                  { "type": "stokes", "height": 0.06, "wavelength": 0.8 } ] } ] })"),
        "/");
    const SimState s = makeInitialState(scene);
    const double k = 2 * M_PI / L, a = H / 2, kh = k * h;
    const double b = k * a * a / 4 * std::cosh(kh) * (2 + std::cosh(2 * kh)) / std::pow(std::sinh(kh), 3);
    double top = -1, bottom = 1;
    for (int i = 0; i < s.cells.x(); ++i) {
        const double eta = surfaceHeight(s, i, 0) - h;
        // Samples at cell centres miss the exact crest by at most dx/2: eta ~ cos(k dx / 2).
        top = std::max(top, eta);
        bottom = std::min(bottom, eta);
    }
    const double sample = a * (1 - std::cos(k * dx / 2));  // largest miss of a crest by sampling
    EXPECT_NEAR(top, a + b, 0.1 * dx + sample);
    EXPECT_NEAR(bottom, -a + b, 0.1 * dx + sample);
    EXPECT_GT(top + bottom, 1.5 * b - 0.1 * dx);  // not symmetric: the second order is there
}

TEST(Ocean, SolitaryWaveKeepsItsSpeedAndHeightOverTenDepths)
{
    // H / h = 0.2 over a flat bottom, 10 cells per depth; 10 depths of travel (about 0.9 s).
    // Measured: crest speed -3.2 % at 10 cells per depth, -1.3 % at 20 (numerical dispersion).
    const double dx = 0.01, h = 0.1, H = 0.02, x0 = 0.8;
    Scene scene = parseScene(
        flume(2.8, 0.16, dx,
              R"({ "initial": [ { "type": "ocean", "level": 0.1, "waves": [
                  { "type": "solitary", "height": 0.02, "x0": 0.8 } ] } ] })"),
        "/");
    Simulation sim(scene);
    const double c = std::sqrt(kG * (h + H));
    std::vector<double> t, x;
    double height = 0;
    while (sim.state().time < 10 * h / c) {
        sim.advanceFrame();
        const auto [cx, ch] = crest(sim.state(), h);
        t.push_back(sim.state().time);
        x.push_back(cx);
        height = ch - h;
    }
    // Least-squares crest speed over the second half of the travel.
    const double speed = slope(t, x, t.size() / 2);
    const double travelled = x.back() - x0;
    std::printf("solitary wave: crest speed %.4f m/s (sqrt(g(h+H)) = %.4f), travelled %.3f m, "
                "height %.4f m (H = %.4f)\n", speed, c, travelled, height, H);
    EXPECT_GT(travelled, 9 * h);
    EXPECT_NEAR(speed, c, 0.05 * c);
    EXPECT_NEAR(height, H, 0.1 * H);

    // Its profile still follows the Boussinesq shape around the crest (published table, scaled
    // to h, shifted to the measured crest): within a fifth of H wherever the table is above H/10.
    const auto rows = readCsv("solitary_wave_boussinesq_profiles.csv");
    double worst = 0;
    for (const auto& r : rows) {
        if (std::abs(r[0] - 0.2) > 1e-9 || r[4] < 0.02) continue;
        const double xs = x.back() + r[3] * h;
        const int i = int(std::floor(xs / dx - 0.5));
        const double f = xs / dx - 0.5 - i;
        const double eta = (1 - f) * surfaceHeight(sim.state(), i, 0) +
                           f * surfaceHeight(sim.state(), i + 1, 0) - h;
        worst = std::max(worst, std::abs(eta - r[4] * h));
    }
    std::printf("solitary wave: profile max deviation %.4f m (%.0f %% of H)\n", worst, 100 * worst / H);
    EXPECT_LT(worst, 0.2 * H);
}

namespace {

std::string stillSea(double width, double level, double activeDepth)
{
    return R"({ "name": "sea",
      "domain": { "min": [0,0,0], "max": [)" + std::to_string(width) + R"(,2.2,0.2], "voxel_size": 0.025 },
      "time": { "fps": 24, "frames": 24 },
      "liquid": { "initial": [ { "type": "ocean", "level": )" + std::to_string(level) +
           R"( } ], "active_depth": )" + std::to_string(activeDepth) + " } }";
}

} // namespace

namespace {

struct CrestTrack {
    double speed = 0, height = 0, travelled = 0;
};

/// The issue's solitary wave (H / h = 0.2, h = 0.3 m, 2 cm cells: 15 per depth) over 20 depths:
/// the least-squares crest speed over the whole travel and the mean crest height over its second
/// half, with the particle level set and volume control each on or off.
CrestTrack solitaryOverTwentyDepths(bool markers, bool volumeControl)
{
    const double dx = 0.02, h = 0.3, H = 0.06, x0 = 1.2;
    Scene scene = parseScene(
        flume(8.4, 0.5, dx,
              R"({ "initial": [ { "type": "ocean", "level": 0.3, "waves": [
                  { "type": "solitary", "height": 0.06, "x0": 1.2 } ] } ] })"),
        "/");
    scene.pls.enabled = markers;
    scene.liquid.volumeControl.enabled = volumeControl;
    Simulation sim(scene);
    const double c = std::sqrt(kG * (h + H));
    std::vector<double> t, x, height;
    while (sim.state().time < 20 * h / c) {
        sim.advanceFrame();
        const auto [cx, ch] = crest(sim.state(), h);
        t.push_back(sim.state().time);
        x.push_back(cx);
        height.push_back(ch - h);
    }
    CrestTrack track;
    track.speed = slope(t, x, 0);
    track.travelled = x.back() - x0;
    for (size_t i = t.size() / 2; i < t.size(); ++i) track.height += height[i];
    track.height /= double(t.size() - t.size() / 2);
    return track;
}

} // namespace

TEST(Ocean, SolitaryWaveSpeedDoesNotDependOnVolumeControl)
{
    // Over 20 depths (6 m, 3.2 s). Measured: the plain level set runs at -1.2 % of
    // sqrt(g(h+H)) and keeps the height (0.0612 m); with the markers -3.5 % and 0.0563 m, with
    // volume control on too -3.4 % and 0.0572 m. Volume control's divergence does not bend the
    // crest (within 0.1 %); the markers slow it by 2.3 %: their positive (air-side) corrections
    // erode the crest (without them the markers' run keeps -1.2 % and 0.0616 m).
    const CrestTrack plain = solitaryOverTwentyDepths(false, false);
    const CrestTrack markers = solitaryOverTwentyDepths(true, false);
    const CrestTrack defaults = solitaryOverTwentyDepths(true, true);
    const double c = std::sqrt(kG * (0.3 + 0.06));
    for (const auto& [name, k] : {std::pair<const char*, const CrestTrack&>{"plain", plain},
                                  {"markers", markers}, {"defaults", defaults}})
        std::printf("solitary wave over 20 depths, %s: speed %.4f m/s (%+.2f %% of "
                    "sqrt(g(h+H))), height %.4f m, travelled %.2f m\n",
                    name, k.speed, 100 * (k.speed / c - 1), k.height, k.travelled);
    EXPECT_GT(plain.travelled, 19 * 0.3);
    EXPECT_NEAR(plain.speed, c, 0.02 * c);
    EXPECT_NEAR(plain.height, 0.06, 0.05 * 0.06);
    EXPECT_NEAR(defaults.speed, markers.speed, 0.01 * markers.speed);
    EXPECT_NEAR(defaults.height, markers.height, 0.03 * markers.height);
    EXPECT_NEAR(markers.speed, plain.speed, 0.03 * plain.speed);
}

TEST(ActiveDepth, StillSeaStaysStillAndKeepsItsLevel)
{
    // Level on an odd fraction of a cell; only 0.1 m (4 cells) under the surface is simulated.
    const double level = 0.5137, dx = 0.025;
    const Scene scene = parseScene(stillSea(0.4, level, 0.1), "/");
    Simulation sim(scene);
    for (int f = 0; f < 24; ++f) sim.advanceFrame();
    const SimState& s = sim.state();
    ASSERT_GT(s.reservoirTop, 0);
    double worstLevel = 0, fastest = 0;
    for (int i = 0; i < s.cells.x(); i += 3)
        worstLevel = std::max(worstLevel, std::abs(surfaceHeight(s, i, 3) - level));
    auto phi = s.surface->getConstAccessor();
    for (auto it = s.velocity->cbeginValueOn(); it; ++it)
        if (s.inDomain(it.getCoord()) && phi.getValue(it.getCoord()) < 0)
            for (int a = 0; a < 3; ++a) fastest = std::max(fastest, double(std::abs((*it)[a])));
    std::printf("still sea with active_depth: max |u| %.2e m/s, level error %.4f cells\n", fastest,
                worstLevel / dx);
    EXPECT_LT(fastest, 1e-3);
    EXPECT_LT(worstLevel, 0.1 * dx);
    // The band's pressure is hydrostatic from the surface down (its floor holds the rest).
    auto p = s.pressure->getConstAccessor();
    const int j = int(std::floor((level - 0.06) / dx - 0.5));  // a cell in the band's lower part
    const double depth = level - (j + 0.5) * dx;
    EXPECT_NEAR(p.getValue(openvdb::Coord(5, j, 3)), 1000 * kG * depth, 0.03 * 1000 * kG * depth);
    EXPECT_EQ(p.getValue(openvdb::Coord(5, 2, 3)), 0.0f);  // the reservoir is not solved
}

TEST(ActiveDepth, CostFollowsTheSurfaceAreaNotTheDepth)
{
    auto cost = [](double width, double level, double activeDepth) {
        Simulation sim(parseScene(stillSea(width, level, activeDepth), "/"));
        const FrameStats st = sim.advanceFrame();
        return std::tuple<double, double, double>(double(st.pressureUnknowns),
                                                  double(st.velocityVoxels), double(st.liquidVoxels));
    };
    const auto shallow = cost(0.4, 0.5, 0.1), deep = cost(0.4, 2.0, 0.1), wide = cost(0.8, 0.5, 0.1);
    const auto deepFull = cost(0.4, 2.0, 0.0), shallowFull = cost(0.4, 0.5, 0.0);
    std::printf("active depth 0.1 m: unknowns %.0f (0.5 m deep), %.0f (2 m deep), %.0f (twice "
                "the area); whole depth %.0f and %.0f\n",
                std::get<0>(shallow), std::get<0>(deep), std::get<0>(wide),
                std::get<0>(shallowFull), std::get<0>(deepFull));
    // Pressure unknowns, velocity faces and level-set voxels: the same at both depths.
    EXPECT_NEAR(std::get<0>(deep), std::get<0>(shallow), 0.1 * std::get<0>(shallow));
    EXPECT_NEAR(std::get<1>(deep), std::get<1>(shallow), 0.1 * std::get<1>(shallow));
    EXPECT_NEAR(std::get<2>(deep), std::get<2>(shallow), 0.1 * std::get<2>(shallow));
    EXPECT_NEAR(std::get<0>(wide), 2 * std::get<0>(shallow), 0.1 * 2 * std::get<0>(shallow));
    // Without the option the cost follows the depth (a 4x deeper sea, about 4x the unknowns).
    EXPECT_GT(std::get<0>(deepFull), 3.5 * std::get<0>(shallowFull));
}

TEST(OceanScene, BadOceansAreRefusedNamingTheField)
{
    const auto error = sceneErrorOf;
    const std::string base = R"({ "domain": { "min": [0,0,0], "max": [2,1,0.2], "voxel_size": 0.05 },
        "liquid": { "initial": [ )";
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 0.5, "waves": [
        { "type": "solitary", "height": 0.45 } ] } ] } })").find("liquid.initial[0].waves[0].height"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 1.5 } ] } })").find("liquid.initial[0].level"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 0.5, "waves": [
        { "type": "linear", "height": 0.05, "wavelength": 1, "direction": [0, 1, 0] } ] } ] } })")
                  .find("waves[0].direction"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 0.5, "waves": [
        { "type": "stokes", "height": 0.05 } ] } ] } })").find("wavelength"),
              std::string::npos);
    EXPECT_NE(error(R"({ "colliders": [ { "type": "ocean", "level": 0.5 } ] })").find("colliders[0]"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 0.5 } ], "active_depth": -1 } })")
                  .find("liquid.active_depth"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "box", "min": [0,0,0], "max": [1,0.5,0.2] } ],
        "active_depth": 0.2 } })").find("liquid.active_depth: needs an ocean"),
              std::string::npos);
    EXPECT_NE(error(base + R"({ "type": "ocean", "level": 0.5, "waves": [
        { "type": "linear", "height": 0.2, "wavelength": 2 } ] } ], "active_depth": 0.15 } })")
                  .find("liquid.active_depth: must exceed the deepest trough"),
              std::string::npos);
    EXPECT_EQ(error(base + R"({ "type": "ocean", "level": 0.5, "waves": [
        { "type": "solitary", "height": 0.1, "x0": 1, "direction": [-1, 0, 0] } ] } ],
        "active_depth": 0.2 } })"), "accepted");
}
