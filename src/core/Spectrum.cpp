// SPDX-License-Identifier: Apache-2.0
/// @file Spectrum.cpp
/// @brief Spectral seas (Tessendorf 2001, "Simulating Ocean Water"): linear components on the
/// patch's wavenumber grid, amplitudes from the directional spectrum, phases from the seed.
///
/// Each component of wavevector k on the grid (spacing dk = 2 pi / patch) carries the variance
/// of its cell of the spectrum, a = sqrt(2 S_k(k) dk^2), with S_k(k) = S(omega) D(theta)
/// (d omega / dk) / k the wavenumber form of S(omega) D(theta). Its phase is uniform from the
/// seed; its amplitude is the spectrum's, not Rayleigh-drawn, so the patch's significant height
/// is the spectrum's over the patch's band, not a random draw about it. At time t the sea is the
/// real part of the inverse FFT of a e^{i (phase - omega t)}: on a grid twice as fine as the
/// patch's components (four points to the shortest wave, for the bicubic samples between them):
/// the surface, its slope and the chop, and, when asked for, the velocity at a ladder of heights
/// (cosh k (y + h) / sinh kh per component), interpolated linearly between them.
///
/// The FFT is Eigen's (unsupported/Eigen/FFT, KissFFT inside): Eigen is already a dependency,
/// and a 256^2 patch transforms in milliseconds, a cost the solver's step dwarfs.
#include "core/Spectrum.h"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>

namespace spindrift {

namespace {

using Complex = std::complex<double>;

/// The wavenumber of angular frequency omega at depth h: omega^2 = g k tanh(k h), by Newton.
double wavenumberOf(double omega, double g, double h)
{
    double k = omega * omega / g; // deep water
    for (int i = 0; i < 60; ++i) {
        const double t = std::tanh(k * h);
        const double f = g * k * t - omega * omega;
        const double df = g * t + g * k * h * (1 - t * t);
        const double next = k - f / df;
        if (std::abs(next - k) < 1e-14 * k) return next;
        k = next;
    }
    return k;
}

/// cosh(k (y + h)) / sinh(k h) and sinh(k (y + h)) / sinh(k h), finite in deep water.
std::array<double, 2> profile(double k, double y, double h)
{
    const double z = std::max(0.0, y + h); // height above the floor
    const double e = std::exp(k * (z - h)), far = std::exp(-2 * k * z), deep = std::exp(-2 * k * h);
    return {e * (1 + far) / (1 - deep), e * (1 - far) / (1 - deep)};
}

/// Periodic Catmull-Rom weights for fraction t.
std::array<double, 4> cubicWeights(double t)
{
    const double t2 = t * t, t3 = t2 * t;
    return {0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2), 0.5 * (-3 * t3 + 4 * t2 + t),
            0.5 * (t3 - t2)};
}

/// In place: the unscaled 2D inverse DFT of side x side values (x major).
void inverse2d(std::vector<Complex>& data, int side)
{
    Eigen::FFT<double> fft;
    fft.SetFlag(Eigen::FFT<double>::Unscaled);
    std::vector<Complex> in(side), out(side);
    for (int i = 0; i < side; ++i) { // along z, each x
        std::copy_n(&data[size_t(i) * side], side, in.begin());
        fft.inv(out, in);
        std::copy(out.begin(), out.end(), &data[size_t(i) * side]);
    }
    for (int j = 0; j < side; ++j) { // along x, each z
        for (int i = 0; i < side; ++i) in[i] = data[size_t(i) * side + j];
        fft.inv(out, in);
        for (int i = 0; i < side; ++i) data[size_t(i) * side + j] = out[i];
    }
}

constexpr double kAlphaPM = 0.0081; // Phillips' constant

} // namespace

/// The grids at one time: surface fields on the fine grid, velocity at each level.
struct SpectralSea::Frame {
    double t;
    int side;                             ///< the fine grid's points per side
    std::vector<double> eta, dEtaX, dEtaZ, shiftX, shiftZ;
    bool hasVelocity;
    std::vector<std::array<std::vector<double>, 3>> velocity; ///< per level: u, v, w
};

SpectralSea::SpectralSea(const SpectrumSpec& spec, double depth, double gravity)
    : mSpec(spec), mDepth(depth), mGravity(gravity), mN(spec.resolution)
{
    const double g = gravity, h = depth, U = spec.windSpeed;
    using Model = SpectrumSpec::Model;
    // The peak and the level of the spectrum.
    if (spec.model == Model::Phillips) {
        // k^-3 exp(-1 / (k L)^2) (per unit k, all directions) peaks at k L = sqrt(2/3).
        const double L = U * U / g;
        const double kp = std::sqrt(2.0 / 3.0) / L;
        mPeakWavelength = 2 * M_PI / kp;
        mPeakOmega = std::sqrt(g * kp * std::tanh(kp * h));
    } else {
        if (spec.peakPeriod > 0) mPeakOmega = 2 * M_PI / spec.peakPeriod;
        else if (spec.model == Model::Jonswap) mPeakOmega = 22.0 * std::cbrt(g * g / (U * spec.fetch));
        else mPeakOmega = 0.855 * g / U;
        mPeakWavelength = 2 * M_PI / wavenumberOf(mPeakOmega, g, h);
    }
    mAlpha = spec.model == Model::Jonswap && spec.fetch > 0
                 ? 0.076 * std::pow(U * U / (spec.fetch * g), 0.22)
                 : kAlphaPM;
    mPatch = spec.patchSize > 0 ? spec.patchSize : 10 * mPeakWavelength;

    const double windAngle = std::atan2(spec.windDirection[2], spec.windDirection[0]);
    const double s = spec.spreading;
    const double spread = std::exp(std::lgamma(s + 1) - std::lgamma(s + 0.5)) / (2 * std::sqrt(M_PI));
    const double dk = 2 * M_PI / mPatch;
    std::mt19937_64 rng(spec.seed);
    const auto uniform = [&rng] { return double(rng() >> 11) * 0x1.0p-53; }; // portable
    const int half = mN / 2;
    for (int n = -half + 1; n < half; ++n)
        for (int m = -half + 1; m < half; ++m) {
            const double phase = 2 * M_PI * uniform(); // drawn for every cell: a filter keeps the rest
            if (n == 0 && m == 0) continue;
            const double kx = n * dk, kz = m * dk, k = std::hypot(kx, kz);
            const double wavelength = 2 * M_PI / k;
            if (wavelength < spec.minWavelength) continue;
            if (spec.maxWavelength > 0 && wavelength > spec.maxWavelength) continue;
            const double t = std::tanh(std::min(k * h, 20.0));
            const double omega = std::sqrt(g * k * t);
            const double theta = std::remainder(std::atan2(kz, kx) - windAngle, 2 * M_PI);
            double sk; // S_k(kx, kz), m^4
            if (spec.model == Model::Phillips) {
                const double L = U * U / g, c = std::cos(theta);
                sk = c > 0 ? 0.5 * kAlphaPM * std::exp(-1 / (k * L * k * L)) / std::pow(k, 4) *
                                 (2 / M_PI) * c * c
                           : 0.0;
            } else {
                const double kh = std::min(k * h, 20.0);
                const double group = (g * t + g * k * h * (1 - t * t) * (kh < 20.0)) / (2 * omega);
                sk = density(omega) * spread * std::pow(std::cos(0.5 * theta), 2 * s) * group / k;
            }
            const double a = std::sqrt(2 * sk * dk * dk);
            if (a > 0) mComponents.push_back({kx, kz, k, omega, a, phase});
        }
    if (spec.significantHeight > 0 && !mComponents.empty()) {
        mScale = spec.significantHeight / significantHeight();
        for (Component& c : mComponents) c.amplitude *= mScale;
    }
    double sum = 0;
    for (const Component& c : mComponents) sum += c.amplitude;
    mBound = std::min(sum, 2 * significantHeight());

    // Velocity heights: the still level, then down to the floor in steps that start at a
    // sixteenth of the shortest wavelength and grow by half each. Above the still level (crests
    // and the air band) the velocity is the still level's: linear theory's own continuation,
    // cosh k (y + h), grew a 0.25 m component e^6-fold 0.24 m up, and a sea of Hs 0.12 m
    // started with 3 m/s in its air band.
    double kMax = 0;
    for (const Component& c : mComponents) kMax = std::max(kMax, c.k);
    mLevels = {0.0};
    if (kMax > 0) {
        double step = 2 * M_PI / kMax / 16, y = 0;
        while (y - step > -h) {
            y -= step;
            mLevels.push_back(y);
            step *= 1.5;
        }
    }
    mLevels.push_back(-h);
}

double SpectralSea::significantHeight() const
{
    double m0 = 0;
    for (const Component& c : mComponents) m0 += 0.5 * c.amplitude * c.amplitude;
    return 4 * std::sqrt(m0);
}

double SpectralSea::density(double omega) const
{
    const double g = mGravity, wp = mPeakOmega;
    if (!(omega > 0)) return 0;
    const double scale2 = mScale * mScale;
    if (mSpec.model == SpectrumSpec::Model::Phillips) {
        // S(omega) = S(k) k (dk / d omega), S(k) = (alpha / 2) k^-3 exp(-1 / (k L)^2).
        const double k = wavenumberOf(omega, g, mDepth), L = mSpec.windSpeed * mSpec.windSpeed / g;
        const double t = std::tanh(k * mDepth);
        const double group = (g * t + g * k * mDepth * (1 - t * t)) / (2 * omega);
        return scale2 * 0.5 * kAlphaPM * std::exp(-1 / (k * L * k * L)) / (k * k * k) / group;
    }
    const double r = wp / omega;
    double s = mAlpha * g * g / std::pow(omega, 5) * std::exp(-1.25 * r * r * r * r);
    if (mSpec.model == SpectrumSpec::Model::Jonswap) {
        const double sigma = omega <= wp ? 0.07 : 0.09;
        const double d = (omega - wp) / (sigma * wp);
        s *= std::pow(mSpec.gamma, std::exp(-0.5 * d * d));
    }
    return scale2 * s;
}

double SpectralSea::modelSignificantHeight() const
{
    // Trapezoids in log omega from 0.2 to 20 omega_p: the tails beyond hold under 1e-6 of m0.
    const int n = 20000;
    const double lo = std::log(0.2 * mPeakOmega), hi = std::log(20 * mPeakOmega);
    double m0 = 0;
    for (int i = 0; i <= n; ++i) {
        const double w = std::exp(lo + (hi - lo) * i / n);
        m0 += (i == 0 || i == n ? 0.5 : 1.0) * density(w) * w * (hi - lo) / n;
    }
    return 4 * std::sqrt(m0);
}

std::shared_ptr<const SpectralSea::Frame> SpectralSea::frame(double t, bool withVelocity) const
{
    std::lock_guard<std::mutex> guard(mLock);
    if (mLast && mLast->t == t && (mLast->hasVelocity || !withVelocity)) return mLast;
    auto f = std::make_shared<Frame>();
    f->t = t;
    f->side = 2 * mN;
    f->hasVelocity = withVelocity;
    const double dk = 2 * M_PI / mPatch;
    // One grid of coefficients c (k) a e^{i (phase - omega t)} per field, then its inverse DFT.
    const auto synthesise = [&](int side, auto&& factor) {
        std::vector<Complex> data(size_t(side) * side, Complex(0));
        for (const Component& c : mComponents) {
            const int n = int(std::lround(c.kx / dk)), m = int(std::lround(c.kz / dk));
            const Complex value =
                c.amplitude * std::polar(1.0, c.phase - c.omega * t) * factor(c);
            data[size_t((n + side) % side) * side + size_t((m + side) % side)] += value;
        }
        inverse2d(data, side);
        std::vector<double> real(data.size());
        for (size_t i = 0; i < data.size(); ++i) real[i] = data[i].real();
        return real;
    };
    const Complex I(0, 1);
    const int fine = f->side;
    f->eta = synthesise(fine, [](const Component&) { return Complex(1); });
    f->dEtaX = synthesise(fine, [&](const Component& c) { return I * c.kx; });
    f->dEtaZ = synthesise(fine, [&](const Component& c) { return I * c.kz; });
    if (mSpec.chop > 0) {
        // Gerstner's displacement, x = x0 - (k / |k|) a sin(theta): points gather at crests.
        const double chop = mSpec.chop;
        f->shiftX = synthesise(fine, [&](const Component& c) { return I * chop * c.kx / c.k; });
        f->shiftZ = synthesise(fine, [&](const Component& c) { return I * chop * c.kz / c.k; });
    }
    if (withVelocity)
        for (double y : mLevels) {
            std::array<std::vector<double>, 3> u;
            u[0] = synthesise(fine, [&](const Component& c) {
                return Complex(c.omega * c.kx / c.k * profile(c.k, y, mDepth)[0]);
            });
            u[1] = synthesise(fine, [&](const Component& c) {
                return -I * c.omega * profile(c.k, y, mDepth)[1];
            });
            u[2] = synthesise(fine, [&](const Component& c) {
                return Complex(c.omega * c.kz / c.k * profile(c.k, y, mDepth)[0]);
            });
            f->velocity.push_back(std::move(u));
        }
    mLast = f;
    return f;
}

namespace {

/// Periodic bicubic interpolation of a side x side grid over a patch of size L at (x, z).
double sampleGrid(const std::vector<double>& grid, int side, double L, double x, double z)
{
    const double u = x / L * side, v = z / L * side;
    const double iu = std::floor(u), iv = std::floor(v);
    const auto wu = cubicWeights(u - iu), wv = cubicWeights(v - iv);
    const auto wrap = [side](long i) { return size_t(((i % side) + side) % side); };
    double sum = 0;
    for (int a = 0; a < 4; ++a) {
        const size_t row = wrap(long(iu) - 1 + a) * side;
        double line = 0;
        for (int b = 0; b < 4; ++b) line += wv[b] * grid[row + wrap(long(iv) - 1 + b)];
        sum += wu[a] * line;
    }
    return sum;
}

} // namespace

std::array<double, 2> SpectralSea::unchopped(double x, double z, const Frame& f) const
{
    // The surface point that chop carries to (x, z): x0 = x - D(x0), by fixed-point iteration
    // (a contraction for chop below 1 where the surface does not fold).
    if (f.shiftX.empty()) return {x, z};
    double x0 = x, z0 = z;
    for (int i = 0; i < 6; ++i) {
        x0 = x - sampleGrid(f.shiftX, f.side, mPatch, x0, z0);
        z0 = z - sampleGrid(f.shiftZ, f.side, mPatch, x0, z0);
    }
    return {x0, z0};
}

double SpectralSea::elevation(double x, double z, double t) const
{
    const auto f = frame(t);
    const auto p = unchopped(x, z, *f);
    return sampleGrid(f->eta, f->side, mPatch, p[0], p[1]);
}

std::array<double, 3> SpectralSea::surface(double x, double z, double t) const
{
    const auto f = frame(t);
    const auto p = unchopped(x, z, *f);
    return {sampleGrid(f->eta, f->side, mPatch, p[0], p[1]),
            sampleGrid(f->dEtaX, f->side, mPatch, p[0], p[1]),
            sampleGrid(f->dEtaZ, f->side, mPatch, p[0], p[1])};
}

std::array<double, 2> SpectralSea::slope(double x, double z, double t) const
{
    const auto f = frame(t);
    const auto p = unchopped(x, z, *f);
    return {sampleGrid(f->dEtaX, f->side, mPatch, p[0], p[1]),
            sampleGrid(f->dEtaZ, f->side, mPatch, p[0], p[1])};
}

Vec3 SpectralSea::velocity(double x, double y, double z, double t) const
{
    return velocityAt(x, y, z, t, {0, 1, 2});
}

double SpectralSea::velocity(double x, double y, double z, double t, int axis) const
{
    return velocityAt(x, y, z, t, {axis})[axis];
}

Vec3 SpectralSea::velocityAt(double x, double y, double z, double t,
                             std::initializer_list<int> axes) const
{
    const auto p = source(x, z, t);
    Vec3 u{0, 0, 0};
    for (int a : axes) u[a] = velocityFrom(p, y, t, a);
    return u;
}

std::array<double, 2> SpectralSea::source(double x, double z, double t) const
{
    return unchopped(x, z, *frame(t));
}

double SpectralSea::velocityFrom(const std::array<double, 2>& p, double y, double t, int axis) const
{
    const auto f = frame(t, true);
    // Between the two levels around y (linear), clamped to the still level and the floor.
    size_t hi = 0;
    while (hi + 1 < mLevels.size() && mLevels[hi + 1] >= y) ++hi;
    const size_t lo = std::min(hi + 1, mLevels.size() - 1);
    double w = 0;
    if (lo != hi && y < mLevels[hi]) w = (mLevels[hi] - y) / (mLevels[hi] - mLevels[lo]);
    w = std::clamp(w, 0.0, 1.0);
    return (1 - w) * sampleGrid(f->velocity[hi][axis], f->side, mPatch, p[0], p[1]) +
           w * sampleGrid(f->velocity[lo][axis], f->side, mPatch, p[0], p[1]);
}

std::vector<double> SpectralSea::elevationGrid(double t, int& side) const
{
    const auto f = frame(t);
    side = f->side;
    return f->eta;
}

} // namespace spindrift
