// SPDX-License-Identifier: Apache-2.0
/// Spectral seas (core/Spectrum.h): the patch holds its spectrum's significant height and its
/// variance band by band, every component travels at the finite-depth phase speed, the velocity
/// interpolated between its synthesis heights is linear theory's, and an `ocean` with a
/// `spectrum` wave fills its domain with the sea's volume.
#include "core/Ocean.h"
#include "core/Spectrum.h"

#include "PhysicsUtil.h"

#include <spindrift/Simulation.h>

#include <unsupported/Eigen/FFT>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <complex>
#include <vector>

using namespace spindrift;

namespace {

constexpr double kG = 9.81;

SpectrumSpec pm(double wind)
{
    SpectrumSpec s;
    s.model = SpectrumSpec::Model::PiersonMoskowitz;
    s.windSpeed = wind;
    s.resolution = 256;
    s.spreading = 10;
    return s;
}

/// The forward DFT of a side x side real grid, scaled by 1 / side^2 (Fourier coefficients).
std::vector<std::complex<double>> forward(const std::vector<double>& grid, int side)
{
    Eigen::FFT<double> fft;
    std::vector<std::complex<double>> data(grid.begin(), grid.end()), in(side), out(side);
    for (int pass = 0; pass < 2; ++pass)
        for (int i = 0; i < side; ++i) {
            for (int j = 0; j < side; ++j) in[j] = pass ? data[size_t(j) * side + i] : data[size_t(i) * side + j];
            fft.fwd(out, in);
            for (int j = 0; j < side; ++j)
                (pass ? data[size_t(j) * side + i] : data[size_t(i) * side + j]) = out[j];
        }
    for (auto& c : data) c /= double(side) * side;
    return data;
}

/// Signed wavenumber index of DFT bin i on a side-point grid.
int signedBin(int i, int side) { return i < side / 2 ? i : i - side; }

} // namespace

TEST(SpectralSea, PiersonMoskowitzPatchHasTheAnalyticSignificantHeight)
{
    // m0 = alpha g^2 / (5 omega_p^4) in closed form; omega_p = 0.855 g / U: Hs = 0.2200 U^2 / g.
    for (double wind : {5.0, 12.0}) {
        const SpectralSea sea(pm(wind), 1000.0, kG);
        const double wp = 0.855 * kG / wind;
        const double exact = 4 * std::sqrt(0.0081 * kG * kG / (5 * std::pow(wp, 4)));
        EXPECT_NEAR(sea.modelSignificantHeight() / exact, 1.0, 1e-4) << "wind " << wind;
        // The patch (10 peak wavelengths, 256 components a side) holds the band from 1/12.8 of
        // the peak wavelength to 10 of them: the spectrum's tails beyond hold about 1 %.
        EXPECT_NEAR(sea.significantHeight() / exact, 1.0, 0.05) << "wind " << wind;
        std::printf("pierson_moskowitz U %.0f m/s: patch Hs %.4f m, analytic %.4f m\n", wind,
                    sea.significantHeight(), exact);
    }
}

TEST(SpectralSea, JonswapPatchHoldsItsSpectrumsHeightAndTheGivenOne)
{
    SpectrumSpec s;
    s.model = SpectrumSpec::Model::Jonswap;
    s.windSpeed = 15;
    s.fetch = 40e3;
    s.resolution = 256;
    const SpectralSea sea(s, 500.0, kG);
    EXPECT_NEAR(sea.significantHeight() / sea.modelSignificantHeight(), 1.0, 0.05);
    std::printf("jonswap U 15 m/s, fetch 40 km: patch Hs %.4f m, spectrum's %.4f m\n",
                sea.significantHeight(), sea.modelSignificantHeight());
    // The fetch-limited sea of Hasselmann et al.: omega_p = 22 (g^2 / (U F))^(1/3).
    EXPECT_NEAR(sea.peakOmega(), 22 * std::cbrt(kG * kG / (15 * 40e3)), 1e-12);
    s.significantHeight = 1.7;
    const SpectralSea scaled(s, 500.0, kG);
    EXPECT_NEAR(scaled.significantHeight(), 1.7, 1e-9);
    EXPECT_NEAR(scaled.modelSignificantHeight() / 1.7, 1.0, 0.05);
}

TEST(SpectralSea, SurfaceVarianceFollowsTheModelBandByBand)
{
    // The surface the FFT synthesised, transformed back: its variance in bands of omega around
    // the peak against the integral of the model's S(omega) over each band.
    SpectrumSpec s;
    s.model = SpectrumSpec::Model::Jonswap;
    s.windSpeed = 10;
    s.fetch = 20e3;
    s.resolution = 512;
    s.seed = 7;
    // 20 peak wavelengths: the band below the peak (0.64-1 k_p) is 7 cells of k wide; on the
    // default 10 the patch holds 0.90 of its variance there (the rest as here).
    s.patchSize = 20 * SpectralSea(s, 300, kG).peakWavelength();
    const double h = 300;
    const SpectralSea sea(s, h, kG);
    int side = 0;
    const auto eta = sea.elevationGrid(0.0, side);
    const auto c = forward(eta, side);
    const double dk = 2 * M_PI / sea.patchSize(), wp = sea.peakOmega();
    const std::vector<double> edges{0.8, 1.0, 1.25, 1.6, 2.0};
    std::vector<double> measured(edges.size() - 1, 0.0), model(edges.size() - 1, 0.0);
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j) {
            const double k = dk * std::hypot(signedBin(i, side), signedBin(j, side));
            if (k == 0) continue;
            const double w = std::sqrt(kG * k * std::tanh(k * h)) / wp;
            for (size_t b = 0; b + 1 < edges.size(); ++b)
                if (w >= edges[b] && w < edges[b + 1]) measured[b] += std::norm(c[size_t(i) * side + j]);
        }
    for (size_t b = 0; b + 1 < edges.size(); ++b) {
        const int n = 4000;
        for (int i = 0; i < n; ++i) {
            const double w = wp * (edges[b] + (edges[b + 1] - edges[b]) * (i + 0.5) / n);
            model[b] += sea.density(w) * wp * (edges[b + 1] - edges[b]) / n;
        }
        std::printf("band %.2f-%.2f omega_p: surface variance / model %.4f\n", edges[b],
                    edges[b + 1], measured[b] / model[b]);
        EXPECT_NEAR(measured[b] / model[b], 1.0, 0.10)
            << "band " << edges[b] << "-" << edges[b + 1] << " omega_p";
    }
}

TEST(SpectralSea, ComponentsTravelAtTheFiniteDepthPhaseSpeed)
{
    // In water a twentieth of the deep-water peak wavelength deep the strong components have
    // k h about 1 and travel 15-20 % slower than in deep water: measured from the phase
    // each strong component of the synthesised surface advances in a twentieth of a period.
    SpectrumSpec s = pm(8.0);
    s.resolution = 128;
    s.spreading = 30;
    const double lp = SpectralSea(s, 1000.0, kG).peakWavelength();
    const double h = lp / 20;
    const SpectralSea sea(s, h, kG);
    const double dt = 2 * M_PI / sea.peakOmega() / 20;
    int side = 0;
    const auto now = sea.elevationGrid(0.0, side), later = sea.elevationGrid(dt, side);
    const auto a = forward(now, side), b = forward(later, side);
    const double dk = 2 * M_PI / sea.patchSize();
    double strongest = 0;
    for (const auto& v : a) strongest = std::max(strongest, std::abs(v));
    int checked = 0;
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j) {
            const size_t n = size_t(i) * side + j;
            if (std::abs(a[n]) < 0.3 * strongest) continue;
            const double k = dk * std::hypot(signedBin(i, side), signedBin(j, side));
            // omega dt; the bin at -k holds the same wave's conjugate, turning the other way.
            const double advance = std::abs(std::arg(b[n] / a[n]));
            const double speed = advance / dt / k, linear = std::sqrt(kG * std::tanh(k * h) / k);
            EXPECT_NEAR(speed / linear, 1.0, 0.01) << "k " << k;
            EXPECT_LT(speed / std::sqrt(kG / k), 0.95) << "deep-water speed at k h " << k * h;
            ++checked;
        }
    EXPECT_GE(checked, 4);
}

TEST(SpectralSea, VelocityBetweenItsSynthesisHeightsIsLinearTheorys)
{
    // Against the sum over the components of linear theory's velocity at finite depth.
    SpectrumSpec s = pm(6.0);
    s.resolution = 64;
    const double h = 4.0;
    const SpectralSea sea(s, h, kG);
    double worst = 0, largest = 0;
    for (double y : {0.0, -0.13, -0.5, -1.7, -3.9})
        for (double x : {0.3, 7.1, 19.4})
            for (double z : {1.1, 11.6}) {
                Vec3 exact{0, 0, 0};
                for (const auto& c : sea.components()) {
                    const double theta = c.kx * x + c.kz * z - c.omega * 0.4 + c.phase;
                    const double sh = std::sinh(c.k * h);
                    const double hor = c.amplitude * c.omega * std::cosh(c.k * (y + h)) / sh * std::cos(theta);
                    exact[0] += hor * c.kx / c.k;
                    exact[2] += hor * c.kz / c.k;
                    exact[1] += c.amplitude * c.omega * std::sinh(c.k * (y + h)) / sh * std::sin(theta);
                }
                const Vec3 u = sea.velocity(x, y, z, 0.4);
                for (int a = 0; a < 3; ++a) {
                    worst = std::max(worst, std::abs(u[a] - exact[a]));
                    largest = std::max(largest, std::abs(exact[a]));
                }
            }
    std::printf("velocity: worst difference %.2e m/s of %.3f m/s\n", worst, largest);
    EXPECT_LT(worst, 0.03 * largest) << "largest " << largest << " m/s";
}

TEST(SpectralSea, SameSeedSameSeaOtherSeedOtherSea)
{
    const SpectralSea a(pm(7.0), 50.0, kG), b(pm(7.0), 50.0, kG);
    SpectrumSpec other = pm(7.0);
    other.seed = 2;
    const SpectralSea c(other, 50.0, kG);
    EXPECT_EQ(a.elevation(3.3, 4.4, 1.5), b.elevation(3.3, 4.4, 1.5));
    EXPECT_NE(a.elevation(3.3, 4.4, 1.5), c.elevation(3.3, 4.4, 1.5));
    EXPECT_NEAR(a.significantHeight(), c.significantHeight(), 1e-12); // the same amplitudes
}

TEST(SpectralOcean, FillsItsDomainWithTheStillLevelsVolume)
{
    // A patch as wide as the domain has no mean elevation (no k = 0 component): the initial
    // liquid is the still level's volume, to the level set's sampling.
    const Scene scene = parseScene(R"({ "name": "sea",
        "domain": { "min": [0,0,0], "max": [4,1.6,4], "voxel_size": 0.05,
                    "boundary": { "y+": "open" } },
        "time": { "fps": 24, "frames": 2 },
        "liquid": { "initial": [ { "type": "ocean", "level": 0.8, "waves": [
            { "type": "spectrum", "model": "jonswap", "wind_speed": 6, "fetch": 2000,
              "patch_size": 4, "resolution": 32, "significant_height": 0.12, "seed": 3 } ] } ] },
        "spray": { "coupling": "off" } })",
                                   "/");
    Simulation sim(scene);
    const double start = liquidVolume(sim.state()) / (4 * 0.8 * 4);
    EXPECT_NEAR(start, 1.0, 0.005);
    FrameStats s;
    for (int f = 0; f < 2; ++f) s = sim.advanceFrame();
    EXPECT_NEAR(s.liquidVolume / (4 * 0.8 * 4), 1.0, 0.01);
    std::printf("spectral ocean: volume %+.3f %% at the start, %+.3f %% after 2 frames, "
                "max |u| %.3f m/s\n",
                100 * (start - 1), 100 * (s.liquidVolume / (4 * 0.8 * 4) - 1),
                test::maxFaceSpeed(sim.state()));
    EXPECT_LT(test::maxFaceSpeed(sim.state()), 2.0); // linear waves of Hs 0.12 m: under 1 m/s
}

TEST(SpectralOcean, BadSpectrumKeysAreNamed)
{
    const auto scene = [](const std::string& wave) {
        return R"({ "domain": { "max": [4,1.6,4], "voxel_size": 0.1 },
            "liquid": { "initial": [ { "type": "ocean", "level": 0.8, "waves": [ )" +
               wave + R"( ] } ] } })";
    };
    const auto message = [&](const std::string& wave) {
        try {
            parseScene(scene(wave), "/");
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("accepted");
    };
    EXPECT_NE(message(R"({ "type": "spectrum", "model": "tma", "fetch": 1000 })").find("model"),
              std::string::npos);
    EXPECT_NE(message(R"({ "type": "spectrum", "model": "jonswap" })").find("fetch"),
              std::string::npos);
    EXPECT_NE(message(R"({ "type": "spectrum", "model": "phillips", "resolution": 33 })")
                  .find("resolution"),
              std::string::npos);
    EXPECT_NE(message(R"({ "type": "spectrum", "model": "phillips", "chop": 1.5 })").find("chop"),
              std::string::npos);
    EXPECT_EQ(message(R"({ "type": "spectrum", "model": "phillips", "wind_speed": 4 })"),
              "accepted");
}
