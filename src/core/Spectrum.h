// SPDX-License-Identifier: Apache-2.0
/// @file Spectrum.h
/// @brief A random sea from a wave spectrum: linear components on a tileable patch, their
/// surface, slope, horizontal displacement (chop) and the velocity under them, synthesised by
/// inverse FFT at any time. Free of OpenVDB, like Ocean.h.
#pragma once

#include <spindrift/Scene.h>

#include <array>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <vector>

namespace spindrift {

class SpectralSea {
public:
    /// @a depth: still-water depth h (finite-depth dispersion, omega^2 = g k tanh(k h)).
    SpectralSea(const SpectrumSpec& spec, double depth, double gravity);

    /// One linear wave: eta = amplitude cos(kx x + kz z - omega t + phase).
    struct Component {
        double kx, kz, k, omega, amplitude, phase;
    };
    const std::vector<Component>& components() const { return mComponents; }
    double patchSize() const { return mPatch; }
    int resolution() const { return mN; }
    /// 4 sqrt(m0) of the components (sum of amplitude^2 / 2).
    double significantHeight() const;
    /// The model's omnidirectional spectrum S(omega) (m^2 s), scaled as the components are, and
    /// its 4 sqrt(integral), over all frequencies: what the patch approximates.
    double density(double omega) const;
    double modelSignificantHeight() const;
    double peakOmega() const { return mPeakOmega; }
    double peakWavelength() const { return mPeakWavelength; }
    /// |eta| stays below this: 2 Hs (eight standard deviations of a Gaussian sea), or the sum of
    /// the amplitudes where that is smaller.
    double bound() const { return mBound; }

    /// Surface elevation above the still level at horizontal (x, z), time t (chop included:
    /// the surface point displaced to (x, z)).
    double elevation(double x, double z, double t) const;
    std::array<double, 2> slope(double x, double z, double t) const;
    /// elevation and slope together, {eta, d eta / dx, d eta / dz}: chop's inversion once.
    std::array<double, 3> surface(double x, double z, double t) const;
    /// Velocity at (x, y, z), y measured from the still level (negative below it), linear
    /// theory, finite depth; above the still level (crests, the extrapolation band) the still
    /// level's.
    Vec3 velocity(double x, double y, double z, double t) const;
    /// Component @a axis of velocity(): a third of the grid reads.
    double velocity(double x, double y, double z, double t, int axis) const;
    /// The surface point chop carries to (x, z) at time t ((x, z) itself without chop): the
    /// inversion velocity() starts with, for velocityFrom() down a column.
    std::array<double, 2> source(double x, double z, double t) const;
    /// Component @a axis of the velocity at @a y (from the still level) under source() @a p0.
    double velocityFrom(const std::array<double, 2>& p0, double y, double t, int axis) const;
    /// Elevation on the patch's synthesis grid at time t (side x side values, x major), without
    /// chop: the field the FFT made, for measuring its spectrum.
    std::vector<double> elevationGrid(double t, int& side) const;

private:
    struct Frame;
    /// The grids at time t, the last one kept (the velocity's only when asked for).
    std::shared_ptr<const Frame> frame(double t, bool withVelocity = false) const;
    std::array<double, 2> unchopped(double x, double z, const Frame& f) const;
    /// The velocity's components @a axes (the others 0), chop inverted once.
    Vec3 velocityAt(double x, double y, double z, double t, std::initializer_list<int> axes) const;

    SpectrumSpec mSpec;
    double mDepth, mGravity;
    double mPatch = 0, mPeakOmega = 0, mPeakWavelength = 0, mAlpha = 0, mScale = 1, mBound = 0;
    int mN = 0;
    std::vector<Component> mComponents;
    std::vector<double> mLevels; ///< the velocity's synthesis heights, from the still level down
    mutable std::mutex mLock;
    mutable std::shared_ptr<const Frame> mLast;
};

} // namespace spindrift
