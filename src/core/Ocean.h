// SPDX-License-Identifier: Apache-2.0
/// @file Ocean.h
/// @brief The analytic sea of an `ocean` shape: still level plus waves, their surface elevation
/// and the velocity under it. Free of OpenVDB (cheap to include, testable on its own).
#pragma once

#include <spindrift/Scene.h>

#include <memory>
#include <vector>

namespace spindrift {

class SpectralSea;

/// The first ocean of liquid.initial (the one the boundary layers and the far field follow).
/// Throws std::logic_error if there is none (the parser requires one where it is used).
const OceanSpec& firstOcean(const LiquidSpec& liquid);

class OceanField {
public:
    explicit OceanField(const OceanSpec& spec);

    double depth() const { return mDepth; }   ///< still-water depth h = level - floor (m)
    /// Surface elevation above the still level at horizontal position (x, z), time t.
    double elevation(double x, double z, double t = 0) const;
    /// d(eta)/dx, d(eta)/dz.
    std::array<double, 2> slope(double x, double z, double t = 0) const;
    /// Both at once, {eta, d eta / dx, d eta / dz} (a spectrum's chop inverted once).
    std::array<double, 3> surface(double x, double z, double t = 0) const;
    /// Velocity of the waves at world @a p (m/s); evaluated above the surface too (extrapolation
    /// band), from the same formulas.
    Vec3 velocity(const Vec3& p, double t = 0) const;
    /// Component @a axis of velocity() (a spectrum reads a third of its grids).
    double velocity(const Vec3& p, double t, int axis) const;
    /// A vertical line (x, z) at time t with each spectrum's chop inverted once: velocities down
    /// it cost a spectrum two grid reads each instead of fourteen.
    struct Column {
        double x = 0, z = 0, t = 0;
        std::vector<std::array<double, 2>> source; ///< per wave; spectra only
    };
    Column column(double x, double z, double t) const;
    /// velocity({x, y, z}, t, axis) on @a column.
    double velocity(const Column& column, double y, int axis) const;
    /// Signed distance to the sea surface (negative below), to first order in the slope:
    /// (y - level - eta) / sqrt(1 + |grad eta|^2).
    double surfaceDistance(const Vec3& p, double t = 0) const;
    /// An upper bound of eta over all (x, z).
    double maxElevation() const;
    /// A lower bound of eta over all (x, z): the deepest trough the waves can add up to.
    double minElevation() const;
    /// Crest speed of wave @a i: sqrt(g (h + H)) for a solitary wave, the linear phase speed
    /// omega / k otherwise (a spectrum's: at its peak).
    double celerity(std::size_t i) const;
    /// Wave @a i's random sea; null unless it is a spectrum.
    const SpectralSea* spectrum(std::size_t i) const { return mWaves.at(i).sea.get(); }

private:
    struct Wave {
        WaveSpec spec;
        double dirX, dirZ;  ///< unit horizontal direction
        double k;           ///< solitary: K; periodic: wavenumber 2 pi / L
        double c;           ///< crest speed
        double omega;       ///< periodic: angular frequency
        std::shared_ptr<const SpectralSea> sea; ///< spectrum
    };
    double along(const Wave& w, double x, double z) const { return w.dirX * x + w.dirZ * z; }
    /// An analytic (not spectral) wave's velocity at @a p.
    Vec3 waveVelocity(const Wave& w, const Vec3& p, double t) const;
    OceanSpec mSpec;
    double mDepth;
    std::vector<Wave> mWaves;
};

} // namespace spindrift
