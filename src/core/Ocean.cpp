// SPDX-License-Identifier: Apache-2.0
#include "core/Ocean.h"

#include "core/Spectrum.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace spindrift {

namespace {

/// tanh(kh) is 1 to double precision beyond kh = 20; capping kh there keeps cosh/sinh finite
/// in deep water without changing any value.
constexpr double kDeep = 20.0;

double sech2(double x) { const double c = std::cosh(std::min(std::abs(x), 350.0)); return 1.0 / (c * c); }

} // namespace

const OceanSpec& firstOcean(const LiquidSpec& liquid)
{
    for (const ShapeSpec& s : liquid.initial)
        if (s.type == ShapeSpec::Type::Ocean) return s.ocean;
    throw std::logic_error("no ocean in liquid.initial (the parser requires one)");
}

OceanField::OceanField(const OceanSpec& spec) : mSpec(spec), mDepth(spec.level - spec.floor)
{
    const double g = spec.gravity, h = mDepth;
    for (const WaveSpec& ws : spec.waves) {
        Wave w{ws, 1, 0, 0, 0, 0, nullptr};
        const double n = std::hypot(ws.direction[0], ws.direction[2]);
        if (n > 0) { w.dirX = ws.direction[0] / n; w.dirZ = ws.direction[2] / n; }
        if (ws.type == WaveSpec::Type::Spectrum) {
            w.sea = std::make_shared<const SpectralSea>(ws.spectrum, h, g);
            w.omega = w.sea->peakOmega();
            w.k = 2.0 * M_PI / w.sea->peakWavelength();
            w.c = w.omega / w.k;
        } else if (ws.type == WaveSpec::Type::Solitary) {
            w.k = std::sqrt(3.0 * ws.height / (4.0 * h * h * h));
            w.c = std::sqrt(g * (h + ws.height));
        } else {
            w.k = 2.0 * M_PI / ws.wavelength;
            w.omega = std::sqrt(g * w.k * std::tanh(std::min(w.k * h, kDeep)));
            w.c = w.omega / w.k;
        }
        mWaves.push_back(w);
    }
}

double OceanField::celerity(std::size_t i) const { return mWaves.at(i).c; }

std::array<double, 3> OceanField::surface(double x, double z, double t) const
{
    std::array<double, 3> r{0, 0, 0}; // eta, d eta / dx, d eta / dz
    for (const Wave& w : mWaves) {
        if (w.sea) {
            const auto d = w.sea->surface(x, z, t);
            for (int i = 0; i < 3; ++i) r[i] += d[i];
            continue;
        }
        const double s = along(w, x, z);
        double eta = 0, dEta = 0; // along the wave's direction
        if (w.spec.type == WaveSpec::Type::Solitary) {
            const double arg = w.k * (s - w.spec.x0 - w.c * t);
            eta = w.spec.height * sech2(arg);
            dEta = -2.0 * w.k * eta * std::tanh(arg);
        } else {
            const double a = 0.5 * w.spec.height, theta = w.k * s - w.omega * t + w.spec.phase;
            eta = a * std::cos(theta);
            dEta = -a * w.k * std::sin(theta);
            if (w.spec.type == WaveSpec::Type::Stokes) {
                const double kh = std::min(w.k * mDepth, kDeep), sh = std::sinh(kh);
                const double b = w.k * a * a / 4.0 * std::cosh(kh) * (2.0 + std::cosh(2 * kh)) /
                                 (sh * sh * sh);
                eta += b * std::cos(2 * theta);
                dEta -= b * 2 * w.k * std::sin(2 * theta);
            }
        }
        r[0] += eta;
        r[1] += dEta * w.dirX;
        r[2] += dEta * w.dirZ;
    }
    return r;
}

double OceanField::elevation(double x, double z, double t) const { return surface(x, z, t)[0]; }

std::array<double, 2> OceanField::slope(double x, double z, double t) const
{
    const auto r = surface(x, z, t);
    return {r[1], r[2]};
}

OceanField::Column OceanField::column(double x, double z, double t) const
{
    Column c;
    c.x = x;
    c.z = z;
    c.t = t;
    c.source.resize(mWaves.size());
    for (size_t i = 0; i < mWaves.size(); ++i)
        if (mWaves[i].sea) c.source[i] = mWaves[i].sea->source(x, z, t);
    return c;
}

double OceanField::velocity(const Column& c, double y, int axis) const
{
    double u = 0;
    for (size_t i = 0; i < mWaves.size(); ++i) {
        const Wave& w = mWaves[i];
        u += w.sea ? w.sea->velocityFrom(c.source[i], y - mSpec.level, c.t, axis)
                   : waveVelocity(w, {c.x, y, c.z}, c.t)[axis];
    }
    return u;
}

double OceanField::velocity(const Vec3& p, double t, int axis) const
{
    double u = 0;
    for (const Wave& w : mWaves) {
        if (w.sea) {
            u += w.sea->velocity(p[0], p[1] - mSpec.level, p[2], t, axis);
            continue;
        }
        u += waveVelocity(w, p, t)[axis];
    }
    return u;
}

Vec3 OceanField::velocity(const Vec3& p, double t) const
{
    Vec3 u{0, 0, 0};
    for (const Wave& w : mWaves) {
        const Vec3 v = w.sea ? w.sea->velocity(p[0], p[1] - mSpec.level, p[2], t) : waveVelocity(w, p, t);
        for (int a = 0; a < 3; ++a) u[a] += v[a];
    }
    return u;
}

Vec3 OceanField::waveVelocity(const Wave& w, const Vec3& p, double t) const
{
    const double h = mDepth;
    const double s = along(w, p[0], p[2]);
    double horizontal = 0, vertical = 0;
    if (w.spec.type == WaveSpec::Type::Solitary) {
        // Long-wave (depth-uniform) velocity: the mass flux u (h + eta) = c eta of a wave of
        // permanent form, w from continuity, linear from 0 at the floor to the kinematic
        // surface value.
        const double arg = w.k * (s - w.spec.x0 - w.c * t);
        const double eta = w.spec.height * sech2(arg);
        const double dEta = -2.0 * w.k * eta * std::tanh(arg);
        const double height = std::max(0.0, p[1] - mSpec.floor);
        horizontal = w.c * eta / (h + eta);
        vertical = -height * w.c * h * dEta / ((h + eta) * (h + eta));
    } else {
        // Airy (and second-order Stokes) velocity with Z the height above the floor; in deep
        // water the floor is taken at kh = 20 (same values, finite hyperbolics).
        const double a = 0.5 * w.spec.height, theta = w.k * s - w.omega * t + w.spec.phase;
        const double kh = std::min(w.k * h, kDeep);
        const double zr = std::max(0.0, kh + w.k * (p[1] - mSpec.level)); // k Z
        const double sh = std::sinh(kh);
        horizontal = a * w.omega * std::cosh(zr) / sh * std::cos(theta);
        vertical = a * w.omega * std::sinh(zr) / sh * std::sin(theta);
        if (w.spec.type == WaveSpec::Type::Stokes) {
            const double s4 = sh * sh * sh * sh;
            horizontal += 0.75 * a * a * w.omega * w.k * std::cosh(2 * zr) / s4 * std::cos(2 * theta);
            vertical += 0.75 * a * a * w.omega * w.k * std::sinh(2 * zr) / s4 * std::sin(2 * theta);
        }
    }
    return {horizontal * w.dirX, vertical, horizontal * w.dirZ};
}

double OceanField::surfaceDistance(const Vec3& p, double t) const
{
    const auto r = surface(p[0], p[2], t);
    return (p[1] - mSpec.level - r[0]) / std::sqrt(1 + r[1] * r[1] + r[2] * r[2]);
}

double OceanField::minElevation() const
{
    double m = 0;
    for (const Wave& w : mWaves)
        if (w.sea) m -= w.sea->bound();
        else if (w.spec.type != WaveSpec::Type::Solitary) m -= 0.5 * w.spec.height; // Stokes: -a + b
    return m;
}

double OceanField::maxElevation() const
{
    double m = 0;
    for (const Wave& w : mWaves) {
        if (w.sea) { m += w.sea->bound(); continue; }
        if (w.spec.type == WaveSpec::Type::Solitary) { m += w.spec.height; continue; }
        const double a = 0.5 * w.spec.height;
        m += a;
        if (w.spec.type == WaveSpec::Type::Stokes) {
            const double kh = std::min(w.k * mDepth, kDeep), sh = std::sinh(kh);
            m += w.k * a * a / 4.0 * std::cosh(kh) * (2.0 + std::cosh(2 * kh)) / (sh * sh * sh);
        }
    }
    return m;
}

} // namespace spindrift
