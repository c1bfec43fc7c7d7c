// SPDX-License-Identifier: Apache-2.0
/// @file Motion.cpp
/// @brief SPH particles' motion and boundaries (method.md 3.13), their seeding and sources, the
/// target density factor, and the settings resolved from the scene.
#include "sph/Sph.h"

#include "sph/Hash.h"

#include <spindrift/Shapes.h>

#include <openvdb/tools/Interpolation.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>

namespace spindrift::sph {

using namespace openvdb;

namespace {


float sphRadius(const SimState& s, const Scene& scene)
{
    return float(std::cbrt(3.0 / (4.0 * M_PI) * particleVolume(s, scene)));
}

BBoxd worldBounds(const SphShapeSpec& spec, const FloatGrid* ls)
{
    const ShapeSpec& sh = spec.shape;
    switch (spec.type) {
    case SphShapeSpec::Type::Box:
        return BBoxd(Vec3d(sh.min[0], sh.min[1], sh.min[2]), Vec3d(sh.max[0], sh.max[1], sh.max[2]));
    case SphShapeSpec::Type::Sphere: {
        const Vec3d c(sh.center[0], sh.center[1], sh.center[2]);
        return BBoxd(c - Vec3d(sh.radius), c + Vec3d(sh.radius));
    }
    default: {
        const CoordBBox b = ls->evalActiveVoxelBoundingBox();
        return BBoxd(ls->indexToWorld(b.min()), ls->indexToWorld(b.max()));
    }
    }
}

} // namespace

double particleVolume(const SimState& s, const Scene& scene)
{
    const double dx = s.voxelSize();
    return dx * dx * dx / scene.spray.targetParticlesPerCell;
}

Settings Settings::fromScene(const Scene& scene)
{
    const SpraySpec& sp = scene.spray;
    Settings st;
    st.nTarget = sp.targetParticlesPerCell;
    st.nBallistic = sp.ballisticFraction * sp.targetParticlesPerCell;
    st.dtau = sp.dtau;
    st.radius = sp.kernelRadius;
    st.densityTargeting = sp.densityTargeting;
    st.expansionOnly = sp.expansionOnly;
    st.variableDensity = sp.variableDensity;
    st.flipRatio = sp.flipRatio;
    st.expansion = sp.divergenceExpansion;
    st.picSpread = sp.picVarianceSpeed;
    st.gravity = Vec3f(float(scene.physics.gravity[0]), float(scene.physics.gravity[1]),
                       float(scene.physics.gravity[2]));
    st.target = std::make_shared<TargetDensity>(sp.targetDensity);
    for (int i = 0; i < 6; ++i) st.wall[i] = scene.domain.boundary[i] == BoundaryType::Wall;
    for (int a = 0; a < 3; ++a)
        st.cells[a] = int(std::lround((scene.domain.max[a] - scene.domain.min[a]) /
                                      scene.domain.voxelSize));
    return st;
}

// ---------------------------------------------------------------------------------------------
// Target density factor

TargetDensity::TargetDensity(const TargetDensitySpec& spec) : mSpec(spec)
{
    if (spec.type != TargetDensitySpec::Type::Grid) return;
    openvdb::initialize();
    const std::string key = spec.jsonPath + ".file";
    std::error_code ec;
    if (!std::filesystem::is_regular_file(spec.file, ec))
        throw InputError(key + ": no such file " + spec.file);
    io::File file(spec.file);
    try {
        file.open(false);
    } catch (const std::exception& e) {
        throw InputError(key + ": cannot read VDB file " + spec.file + " (" + e.what() + ")");
    }
    if (!file.hasGrid(spec.grid))
        throw InputError(spec.jsonPath + ".grid: no grid named \"" + spec.grid + "\" in " +
                         spec.file);
    GridBase::Ptr g = file.readGrid(spec.grid);
    mGrid = gridConstPtrCast<FloatGrid>(g);
    if (!mGrid)
        throw InputError(spec.jsonPath + ".grid: \"" + spec.grid + "\" in " + spec.file +
                         " is a " + g->valueType() + " grid; a float grid of factors is needed");
}

TargetDensity::~TargetDensity() = default;

double TargetDensity::factorAt(double time) const
{
    if (mSpec.type == TargetDensitySpec::Type::Constant) return mSpec.value;
    if (mSpec.type != TargetDensitySpec::Type::Keyframes) return 1.0;
    const auto& k = mSpec.keys;
    if (time <= k.front()[0]) return k.front()[1];
    if (time >= k.back()[0]) return k.back()[1];
    size_t i = 1;
    while (k[i][0] < time) ++i;
    const double t = (time - k[i - 1][0]) / (k[i][0] - k[i - 1][0]);
    return k[i - 1][1] + t * (k[i][1] - k[i - 1][1]);
}

std::function<double(const Vec3d&)> TargetDensity::sampler(double time) const
{
    if (!mGrid) {
        const double f = factorAt(time);
        return [f](const Vec3d&) { return f; };
    }
    auto acc = std::make_shared<FloatGrid::ConstUnsafeAccessor>(mGrid->tree());
    const math::Transform* xf = &mGrid->transform();
    return [acc, xf](const Vec3d& world) {
        const double f = tools::BoxSampler::sample(*acc, xf->worldToIndex(world));
        return std::max(f, 1e-3); // a factor of 0 would ask for an infinite expansion
    };
}

// ---------------------------------------------------------------------------------------------
// Boundaries and motion

int64_t peekId(const SimState& s) { return std::max(s.particles.nextId, s.spray.nextId); }

int64_t takeId(SimState& s)
{
    const int64_t id = peekId(s);
    s.particles.nextId = s.spray.nextId = id + 1;
    return id;
}

void addSpray(SimState& s, const Vec3f& x, const Vec3f& v, float radius)
{
    const int64_t id = takeId(s);
    s.spray.add(x, v, radius, ParticleKind::Spray);
    s.spray.id.back() = id;
    s.spray.nextId = id + 1; // add() counted its own id
}

bool applyBoundaries(SimState& s, const Scene& scene, size_t i)
{
    ParticleSet& p = s.spray;
    const double dx = s.voxelSize();
    // A per-particle collision distance in [0.1, 1] dx keeps particles from stacking in one
    // plane against a wall (method.md 3.13).
    const float d = float(dx * (0.1 + 0.9 * unit(mix(uint64_t(p.id[i])))));
    Vec3f& x = p.position[i];
    Vec3f& v = p.velocity[i];
    const DomainSpec& dom = scene.domain;
    for (int a = 0; a < 3; ++a) {
        const float lo = float(dom.min[a]), hi = float(dom.max[a]);
        if (dom.boundary[2 * a] == BoundaryType::Wall) {
            if (x[a] < lo + d) x[a] = lo + d;
            if (x[a] <= lo + d && v[a] < 0) v[a] = 0;
        } else if (x[a] < lo) {
            return false;
        }
        if (dom.boundary[2 * a + 1] == BoundaryType::Wall) {
            if (x[a] > hi - d) x[a] = hi - d;
            if (x[a] >= hi - d && v[a] > 0) v[a] = 0;
        } else if (x[a] > hi) {
            return false;
        }
    }
    if (s.collider) {
        FloatGrid::ConstUnsafeAccessor acc(s.collider->tree());
        const Vec3d xi = s.xform->worldToIndex(Vec3d(x));
        const float phi = tools::BoxSampler::sample(acc, xi);
        if (phi < d) {
            Vec3f n;
            for (int a = 0; a < 3; ++a) {
                Vec3d e(0.0);
                e[a] = 0.5;
                n[a] = tools::BoxSampler::sample(acc, xi + e) - tools::BoxSampler::sample(acc, xi - e);
            }
            const float len = n.length();
            if (len < 1e-6f) return false; // deep inside the solid: no way out
            n /= len;
            x += (d - phi) * n;
            const float vn = v.dot(n);
            if (vn < 0) v -= vn * n;
        }
    }
    return true;
}

namespace {

void emitSources(SimState& s, const Scene& scene, double dt)
{
    const auto& sources = scene.spray.sources;
    if (sources.empty()) return;
    s.sourceCarry.resize(sources.size(), 0.0);
    const float r = sphRadius(s, scene);
    for (size_t j = 0; j < sources.size(); ++j) {
        const SphShapeSpec& src = sources[j];
        const double t0 = std::max(s.time, src.start), t1 = std::min(s.time + dt, src.end);
        if (t1 <= t0) continue;
        const double owed = s.sourceCarry[j] + src.rate * (t1 - t0);
        const auto count = size_t(std::floor(owed));
        s.sourceCarry[j] = owed - double(count);
        std::mt19937_64 rng(mix(uint64_t(peekId(s)) * 31 + j));
        std::uniform_real_distribution<double> u01(0.0, 1.0);
        const BBoxd box = worldBounds(src, nullptr);
        const Vec3d c = box.getCenter();
        const Vec3f vel(float(src.velocity[0]), float(src.velocity[1]), float(src.velocity[2]));
        for (size_t k = 0; k < count;) {
            const Vec3d x(box.min().x() + u01(rng) * box.extents().x(),
                          box.min().y() + u01(rng) * box.extents().y(),
                          box.min().z() + u01(rng) * box.extents().z());
            if (src.type == SphShapeSpec::Type::Sphere && (x - c).length() > src.shape.radius)
                continue;
            addSpray(s, Vec3f(x), vel, r);
            ++k;
        }
    }
}

} // namespace

void move(SimState& s, const Scene& scene, const Settings& st, Workspace& ws, double dt)
{
    emitSources(s, scene, dt);
    ParticleSet& p = s.spray;
    const float h = float(dt);
    std::vector<uint8_t> keep(p.size(), 1);
    tbb::parallel_for(size_t(0), p.size(), [&](size_t i) {
        p.position[i] += h * p.velocity[i];
        if (!applyBoundaries(s, scene, i)) keep[i] = 0;
    });
    if (std::find(keep.begin(), keep.end(), 0) != keep.end()) p.compact(keep);
    p.sortByLeaf(*s.xform);
    ws.startVelocity = p.velocity;
    tbb::parallel_for(size_t(0), p.size(), [&](size_t i) { p.velocity[i] += h * st.gravity; });
}

void seedInitial(SimState& s, const Scene& scene)
{
    const double dx = s.voxelSize();
    const float r = sphRadius(s, scene);
    const BBoxd domain(Vec3d(scene.domain.min[0], scene.domain.min[1], scene.domain.min[2]),
                       Vec3d(scene.domain.max[0], scene.domain.max[1], scene.domain.max[2]));
    uint64_t shapeSeed = 0;
    for (const SphShapeSpec& spec : scene.spray.initial) {
        ++shapeSeed;
        const Vec3f vel(float(spec.velocity[0]), float(spec.velocity[1]), float(spec.velocity[2]));
        if (spec.type == SphShapeSpec::Type::Points) {
            for (const Vec3& x : spec.positions) {
                const Vec3d w(x[0], x[1], x[2]);
                if (!domain.isInside(w))
                    throw InputError(spec.jsonPath + ".positions: a point lies outside the domain");
                addSpray(s, Vec3f(w), vel, r);
            }
            continue;
        }
        // Boxes and spheres are tested exactly (a trilinear level set would shave a small
        // sphere's radius by its curvature); a VDB shape by its level set resampled here.
        FloatGrid::Ptr ls;
        if (spec.type == SphShapeSpec::Type::Vdb) ls = shapeToLevelSet(spec.shape, *s.xform, 2.0f);
        std::optional<FloatGrid::ConstAccessor> acc;
        if (ls) acc.emplace(ls->getConstAccessor());
        const ShapeSpec& sh = spec.shape;
        auto inside = [&](const Vec3d& xi, const Vec3d& w) {
            switch (spec.type) {
            case SphShapeSpec::Type::Box:
                return w.x() >= sh.min[0] && w.y() >= sh.min[1] && w.z() >= sh.min[2] &&
                       w.x() < sh.max[0] && w.y() < sh.max[1] && w.z() < sh.max[2];
            case SphShapeSpec::Type::Sphere:
                return (w - Vec3d(sh.center[0], sh.center[1], sh.center[2])).length() < sh.radius;
            default: return tools::BoxSampler::sample(*acc, xi) < 0;
            }
        };
        BBoxd b = worldBounds(spec, ls.get());
        b.min() = maxComponent(b.min(), domain.min());
        b.max() = minComponent(b.max(), domain.max());
        if (b.empty()) continue;
        const Coord lo = s.xform->worldToIndexCellCentered(b.min());
        const Coord hi = s.xform->worldToIndexCellCentered(b.max());
        // Jittered strata: m^3 strata per cell, n of them used (all when n is a cube), each point
        // within the middle fifth of its stratum: evenly spread (W within ~1 % of n inside, so
        // density targeting starts near equilibrium) without the aliasing of an exact lattice.
        const int n = spec.particlesPerCell;
        const int m = int(std::ceil(std::cbrt(double(n)) - 1e-9));
        for (int i = lo.x(); i <= hi.x(); ++i)
            for (int j = lo.y(); j <= hi.y(); ++j)
                for (int k = lo.z(); k <= hi.z(); ++k) {
                    const Coord c(i, j, k);
                    uint64_t h = mix(mix(mix(uint64_t(i) * 2654435761u ^ shapeSeed) + uint64_t(j)) +
                                     uint64_t(k));
                    std::vector<int> strata(size_t(m * m * m));
                    for (size_t q = 0; q < strata.size(); ++q) strata[q] = int(q);
                    for (size_t q = strata.size(); q > 1; --q) {
                        h = mix(h);
                        std::swap(strata[q - 1], strata[size_t(h % q)]);
                    }
                    for (int q = 0; q < n; ++q) {
                        const int t = strata[size_t(q)];
                        Vec3d o(t % m, (t / m) % m, t / (m * m));
                        for (int a = 0; a < 3; ++a) {
                            h = mix(h);
                            o[a] = (o[a] + 0.4 + 0.2 * unit(h)) / m - 0.5;
                        }
                        const Vec3d xi = c.asVec3d() + o;
                        const Vec3d w = s.xform->indexToWorld(xi);
                        if (!domain.isInside(w)) continue;
                        if (!inside(xi, w)) continue;
                        addSpray(s, Vec3f(w), vel, r);
                    }
                }
    }
    s.spray.sortByLeaf(*s.xform);
    (void)dx;
}

} // namespace spindrift::sph
