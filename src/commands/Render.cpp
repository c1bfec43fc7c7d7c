// SPDX-License-Identifier: Apache-2.0
/// @file Render.cpp
/// @brief `spindrift render`: ray traced PNGs of a cache's frames and a contact sheet.
///
/// Rays come from a tools::PerspectiveCamera and hit the `surface` through
/// tools::LevelSetRayIntersector; we trace them ourselves, row-parallel, instead of calling
/// tools::rayTrace, because the points need the hit distance for their depth test and the
/// library's shaders return colour only.
#include <spindrift/Render.h>

#include <spindrift/Cache.h>
#include <spindrift/Scene.h>
#include <spindrift/Simulation.h>

#include "io/CacheFrames.h"
#include "io/Png.h"

#include <openvdb/io/File.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/RayIntersector.h>
#include <openvdb/tools/RayTracer.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>

namespace spindrift {

using namespace openvdb;
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------- flags

std::vector<std::string> splitCommas(const std::string& text)
{
    std::vector<std::string> parts(1);
    for (char c : text) {
        if (c == ',') parts.emplace_back();
        else parts.back() += c;
    }
    return parts;
}

bool parseDouble(const std::string& s, double& out)
{
    if (s.empty()) return false;
    char* end = nullptr;
    errno = 0;
    out = std::strtod(s.c_str(), &end);
    return errno == 0 && end && *end == '\0' && std::isfinite(out);
}

bool parseInt(const std::string& s, int& out)
{
    if (s.empty() || !(std::isdigit(static_cast<unsigned char>(s[0])))) return false;
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (errno != 0 || !end || *end != '\0' || v > std::numeric_limits<int>::max()) return false;
    out = int(v);
    return true;
}

std::string pngPath(const std::string& dir, const std::string& name, int frame)
{
    char num[16];
    std::snprintf(num, sizeof(num), "%04d", frame);
    return (fs::path(dir) / (name + "." + num + ".png")).string();
}

/// `DIR/<name>_spray.<FFFF>.vdb` for `DIR/<name>.<FFFF>.vdb`, or "" if the name is not a frame's.
std::string sprayCompanion(const std::string& frameVdb)
{
    const fs::path p(frameVdb);
    const std::string f = p.filename().string();
    if (f.size() < 10 || f.compare(f.size() - 4, 4, ".vdb") != 0) return "";
    const std::string stem = f.substr(0, f.size() - 4);
    const size_t dot = stem.rfind('.');
    if (dot == std::string::npos || dot == 0) return "";
    return (p.parent_path() / (stem.substr(0, dot) + "_spray" + stem.substr(dot) + ".vdb"))
        .string();
}

// ---------------------------------------------------------------- frame contents

enum class PointKind { Bubble, Foam, Spray, Mist };

struct Splat {
    Vec3d position;
    double radius;
    PointKind kind;
};

struct Frame {
    FloatGrid::Ptr surface;
    FloatGrid::Ptr collider;  ///< the `collider` channel when cached (drawn as grey stone)
    /// output.far_field: the sea around the window and the mask that picks it (both or none).
    FloatGrid::Ptr ocean, mask;
    Vec3d windowMin{0.0}; ///< the file's `window_min` (domain.follow moves it), else zero
    std::vector<Splat> points;
};

/// Append the points of grid @a name of @a file (if it is a points grid) as @a kind.
void readPoints(io::File& file, const std::string& name, PointKind kind, std::vector<Splat>& out)
{
    if (!file.hasGrid(name)) return;
    auto grid = gridPtrCast<points::PointDataGrid>(file.readGrid(name));
    if (!grid) return;
    const math::Transform& xform = grid->transform();
    const double defaultRadius = 0.25 * xform.voxelSize()[0];
    for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
        if (!leaf->hasAttribute("P")) continue;
        points::AttributeHandle<Vec3f> P(leaf->constAttributeArray("P"));
        std::unique_ptr<points::AttributeHandle<float>> pscale;
        if (leaf->hasAttribute("pscale"))
            pscale = std::make_unique<points::AttributeHandle<float>>(
                leaf->constAttributeArray("pscale"));
        for (auto it = leaf->beginIndexOn(); it; ++it) {
            // P is the offset from the voxel centre, in voxels.
            const Vec3d world = xform.indexToWorld(it.getCoord().asVec3d() + Vec3d(P.get(*it)));
            const double r = pscale ? double(pscale->get(*it)) : defaultRadius;
            if (!world.isFinite() || !std::isfinite(r)) continue;
            out.push_back({world, r, kind});
        }
    }
}

void openFrame(io::File& file, const std::string& path)
{
    try {
        file.open(false);
    } catch (const std::exception& e) {
        throw InputError("render: cannot read " + path + " (" + e.what() + ")");
    }
}

/// The frame's `surface`, and with @a withPoints its points and those of its spray companion.
Frame readFrameGrids(const std::string& path, bool withPoints)
{
    Frame f;
    io::File file(path);
    openFrame(file, path);
    if (!file.hasGrid("surface"))
        throw InputError("render: " + path + " has no \"surface\" grid (the cache needs the "
                         "surface channel)");
    f.surface = gridPtrCast<FloatGrid>(file.readGrid("surface"));
    if (auto m = file.getMetadata()->getMetadata<Vec3DMetadata>("window_min")) f.windowMin = m->value();
    if (!f.surface)
        throw InputError("render: " + path + ": \"surface\" is not a float grid");
    if (f.surface->getGridClass() != GRID_LEVEL_SET || !(f.surface->background() > 0.0f))
        throw InputError("render: " + path + ": \"surface\" is not a level set");
    if (!f.surface->hasUniformVoxels())
        throw InputError("render: " + path + ": \"surface\" has non-uniform voxels");
    if (file.hasGrid("collider")) {
        f.collider = gridPtrCast<FloatGrid>(file.readGrid("collider"));
        if (f.collider && (f.collider->getGridClass() != GRID_LEVEL_SET || f.collider->empty() ||
                           !f.collider->hasUniformVoxels()))
            f.collider.reset();
    }
    if (file.hasGrid("ocean") && file.hasGrid("window_mask")) {
        f.ocean = gridPtrCast<FloatGrid>(file.readGrid("ocean"));
        f.mask = gridPtrCast<FloatGrid>(file.readGrid("window_mask"));
        if (!f.ocean || !f.mask || f.ocean->getGridClass() != GRID_LEVEL_SET || f.ocean->empty() ||
            !f.ocean->hasUniformVoxels()) {
            f.ocean.reset();
            f.mask.reset();
        }
    }
    if (withPoints) {
        readPoints(file, "bubbles", PointKind::Bubble, f.points);
        readPoints(file, "foam", PointKind::Foam, f.points);
        readPoints(file, "spray", PointKind::Spray, f.points);
        readPoints(file, "mist", PointKind::Mist, f.points);
    }
    file.close();
    const std::string spray = withPoints ? sprayCompanion(path) : "";
    if (!spray.empty() && fs::is_regular_file(spray)) {
        io::File companion(spray);
        openFrame(companion, spray);
        readPoints(companion, "spray", PointKind::Spray, f.points);
        companion.close();
    }
    return f;
}

/// readFrameGrids, with any failure to read the file an InputError naming it.
Frame readFrame(const std::string& path, bool withPoints)
{
    if (!fs::is_regular_file(path)) throw InputError("render: " + path + " does not exist");
    try {
        return readFrameGrids(path, withPoints);
    } catch (const openvdb::Exception& e) {  // a damaged file or an unknown grid type
        throw InputError("render: cannot read " + path + " (" + e.what() + ")");
    }
}

/// World box of the liquid (phi < 0), each voxel and tile by its full extent; false if none.
bool liquidBounds(const FloatGrid& surface, BBoxd& out)
{
    CoordBBox box;
    for (auto it = surface.tree().cbeginValueAll(); it; ++it) {
        if (!(*it < 0.0f)) continue;
        CoordBBox b;
        it.getBoundingBox(b);
        box.expand(b);
    }
    if (box.empty()) return false;
    out = surface.transform().indexToWorld(
        BBoxd(box.min().asVec3d() - Vec3d(0.5), box.max().asVec3d() + Vec3d(0.5)));
    return true;
}

/// Union of @a a and @a b (an empty @a a takes @a b).
void expandBox(BBoxd& a, bool& aValid, const BBoxd& b)
{
    if (!aValid) { a = b; aValid = true; return; }
    a.expand(b);
}

// ---------------------------------------------------------------- camera

/// The pinhole of a camera: the basis BaseCamera::lookAt builds (math::aim of eye - target and
/// the up hint), so projecting a point here lands on the pixel whose ray passes through it.
struct View {
    Vec3d eye, target, up;          ///< up: the hint given to lookAt (world y unless vertical)
    Vec3d right, camUp, back;       ///< camera axes; it looks along -back
    double tanX = 0, tanY = 0;      ///< half-extents of the image plane at distance 1
    int width = 0, height = 0;

    View(const RenderCamera& c, int w, int h) : width(w), height(h)
    {
        eye = Vec3d(c.eye[0], c.eye[1], c.eye[2]);
        target = Vec3d(c.target[0], c.target[1], c.target[2]);
        back = (eye - target).unit();
        up = std::abs(back.y()) > 0.999 ? Vec3d(0, 0, -1) : Vec3d(0, 1, 0);
        const Mat4d m = math::aim<Mat4d>(eye - target, up);
        right = Vec3d(m[0][0], m[0][1], m[0][2]);
        camUp = Vec3d(m[1][0], m[1][1], m[1][2]);
        tanX = std::tan(0.5 * c.fovDegrees * math::pi<double>() / 180.0);
        tanY = tanX * double(h) / double(w);
    }

    /// Raster position (pixel x covers [x, x + 1)) and distance from the eye; false if behind.
    bool project(const Vec3d& p, double& x, double& y, double& distance) const
    {
        const Vec3d q = p - eye;
        const double depth = -q.dot(back);
        if (depth <= 1e-6) return false;
        x = (q.dot(right) / depth / tanX + 1.0) * 0.5 * width;
        y = (1.0 - q.dot(camUp) / depth / tanY) * 0.5 * height;
        distance = q.length();
        return true;
    }
};

/// An elevated three-quarter view of @a box: from +z and +y (and a little +x) toward its centre,
/// 25 degrees down, as close as lets every corner in with a 10 % margin on each side.
RenderCamera autoCamera(const BBoxd& box, int width, int height, double fovDegrees)
{
    const double az = 30.0 * math::pi<double>() / 180.0, el = 25.0 * math::pi<double>() / 180.0;
    const Vec3d dir(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
    const Vec3d centre = box.getCenter();
    RenderCamera probe;
    probe.fovDegrees = fovDegrees;
    for (int a = 0; a < 3; ++a) {
        probe.eye[a] = centre[a] + dir[a];
        probe.target[a] = centre[a];
    }
    const View v(probe, width, height);
    const double tx = 0.9 * v.tanX, ty = 0.9 * v.tanY;
    // A corner at offset o from the centre is in view when |o.right| <= tx (d - o.back), the
    // same for y: the distance d is the largest such bound over the corners.
    double d = 0;
    for (int k = 0; k < 8; ++k) {
        const Vec3d corner((k & 1) ? box.max().x() : box.min().x(),
                           (k & 2) ? box.max().y() : box.min().y(),
                           (k & 4) ? box.max().z() : box.min().z());
        const Vec3d o = corner - centre;
        d = std::max(d, std::max(std::abs(o.dot(v.right)) / tx, std::abs(o.dot(v.camUp)) / ty) +
                            o.dot(v.back));
    }
    d = std::max(d, 1e-3 + box.extents().length());
    RenderCamera c;
    c.given = true;
    c.fovDegrees = fovDegrees;
    for (int a = 0; a < 3; ++a) {
        c.eye[a] = centre[a] + d * dir[a];
        c.target[a] = centre[a];
    }
    return c;
}

// ---------------------------------------------------------------- shading

/// The floor: a checkerboard of power-of-ten metre tiles (a scale reference) at the lowest
/// liquid height, fading into the background with distance.
struct Floor {
    bool on = false;
    double y = 0, tile = 1, fadeStart = 0, fadeLength = 1;
};

Floor makeFloor(bool haveLiquid, const BBoxd& box, const View& view)
{
    Floor f;
    if (!haveLiquid || !(view.eye.y() > box.min().y())) return f;
    const double size = std::max(box.extents().length(), 1e-6);
    f.on = true;
    f.y = box.min().y();
    f.tile = std::pow(10.0, std::floor(std::log10(size / 4)));
    f.fadeStart = (view.eye - box.getCenter()).length() + size;
    f.fadeLength = 4 * size;
    return f;
}

using Rgb = Vec3d;

Rgb background(const View& view, int row)
{
    const double s = view.height > 1 ? double(row) / double(view.height - 1) : 0.0;
    const Rgb top(0.70, 0.75, 0.82), bottom(0.87, 0.89, 0.92);
    return top + (bottom - top) * s;
}

/// Matte water: Lambert from @a light over an ambient term, a faint highlight and a rim that
/// brightens grazing angles (the look of a reflective surface without reflections).
Rgb shadeLiquid(Vec3d n, const Vec3d& toEye, const Vec3d& light)
{
    if (n.dot(toEye) < 0) n = -n;  // hit from inside the liquid
    const Rgb water(0.10, 0.42, 0.85);
    const double diffuse = std::max(0.0, n.dot(light));
    const Vec3d half = (light + toEye).unit();
    const double spec = 0.25 * std::pow(std::max(0.0, n.dot(half)), 40.0);
    const double rim = 0.22 * std::pow(1.0 - std::min(1.0, std::abs(n.dot(toEye))), 3.0);
    return water * (0.40 + 0.60 * diffuse) + Rgb(spec + rim);
}

/// Colliders: warm grey stone, Lambert over ambient.
Rgb shadeSolid(Vec3d n, const Vec3d& toEye, const Vec3d& light)
{
    if (n.dot(toEye) < 0) n = -n;
    return Rgb(0.55, 0.50, 0.45) * (0.35 + 0.65 * std::max(0.0, n.dot(light)));
}

Rgb shadeFloor(const Floor& f, const Vec3d& hit, double t, const Rgb& bg, const Vec3d& light)
{
    const long cx = long(std::floor(hit.x() / f.tile)), cz = long(std::floor(hit.z() / f.tile));
    const double grey = ((cx + cz) & 1) ? 0.58 : 0.64;
    const Rgb c = Rgb(grey, grey, grey + 0.02) * (0.70 + 0.30 * std::max(0.0, light.y()));
    const double w = std::clamp((t - f.fadeStart) / f.fadeLength, 0.0, 1.0);
    return c + (bg - c) * w;
}

Rgb pointColour(PointKind k)
{
    switch (k) {
    case PointKind::Spray: return Rgb(0.98, 0.98, 0.98);
    case PointKind::Foam: return Rgb(0.86, 0.89, 0.86);  // off-white, greyer than spray
    case PointKind::Bubble: return Rgb(0.22, 0.27, 0.36);
    case PointKind::Mist: return Rgb(0.93, 0.95, 0.97);
    }
    return Rgb(1.0);
}

void putPixel(Image& image, int x, int y, const Rgb& c)
{
    uint8_t* p = image.at(x, y);
    for (int a = 0; a < 3; ++a)
        p[a] = uint8_t(std::lround(255.0 * std::clamp(c[a], 0.0, 1.0)));
}

/// Ray trace the surface and floor, then splat the points depth tested against them. With a far
/// field, the sea shows where `window_mask` is under one half and the simulated surface where it
/// is over: one sea, its seam inside the boundary layers, where the two agree.
Image renderView(const Frame& frame, const View& view, const Floor& floor)
{
    using Intersector = tools::LevelSetRayIntersector<FloatGrid>;
    const int W = view.width, H = view.height;
    tools::Film film(static_cast<size_t>(W), static_cast<size_t>(H));
    const double aperture = 41.2136;  // mm, OpenVDB's default frame width
    const double fov = 2.0 * std::atan(view.tanX) * 180.0 / math::pi<double>();
    const double focal = tools::PerspectiveCamera::fieldOfViewToFocalLength(fov, aperture);
    tools::PerspectiveCamera camera(film, Vec3R(0.0), view.eye, focal, aperture);
    camera.lookAt(view.target, view.up);
    assert((camera.getRay(size_t(W / 2), size_t(H / 2), W % 2 ? 0.5 : 0.0, H % 2 ? 0.5 : 0.0)
                .dir() + view.back).length() < 1e-6);

    std::unique_ptr<Intersector> master, solidMaster, seaMaster;
    if (frame.surface && !frame.surface->empty())
        master = std::make_unique<Intersector>(*frame.surface);
    if (frame.collider) solidMaster = std::make_unique<Intersector>(*frame.collider);
    if (frame.ocean) seaMaster = std::make_unique<Intersector>(*frame.ocean);
    const Vec3d light = (view.back + 0.9 * view.camUp + 0.3 * view.right).unit();

    Image image(W, H);
    std::vector<double> depth(size_t(W) * size_t(H), std::numeric_limits<double>::infinity());
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
        std::unique_ptr<Intersector> inter, solid, sea;
        if (master) inter = std::make_unique<Intersector>(*master);  // one accessor per task
        if (solidMaster) solid = std::make_unique<Intersector>(*solidMaster);
        if (seaMaster) sea = std::make_unique<Intersector>(*seaMaster);
        std::optional<FloatGrid::ConstAccessor> mask;
        if (frame.mask) mask.emplace(frame.mask->getConstAccessor());
        auto simulated = [&](const Vec3d& p) { // the window's share of the sea at p
            return !mask || tools::BoxSampler::sample(*mask, frame.mask->worldToIndex(p)) >= 0.5;
        };
        for (int j = rows.begin(); j < rows.end(); ++j) {
            const Rgb bg = background(view, j);
            for (int i = 0; i < W; ++i) {
                const math::Ray<double> ray = camera.getRay(size_t(i), size_t(j));
                const Vec3d dir = ray.dir();
                double t = std::numeric_limits<double>::infinity();
                Rgb c = bg;
                Vec3d hit, normal;
                if (inter && inter->intersectsWS(ray, hit, normal) && normal.isFinite() &&
                    simulated(hit)) {
                    t = (hit - view.eye).length();
                    c = shadeLiquid(normal, -dir, light);
                }
                if (sea && sea->intersectsWS(ray, hit, normal) && normal.isFinite() &&
                    !simulated(hit) && (hit - view.eye).length() < t) {
                    t = (hit - view.eye).length();
                    c = shadeLiquid(normal, -dir, light);
                }
                if (solid && solid->intersectsWS(ray, hit, normal) && normal.isFinite() &&
                    (hit - view.eye).length() < t) {
                    t = (hit - view.eye).length();
                    c = shadeSolid(normal, -dir, light);
                }
                if (floor.on && dir.y() < 0) {
                    const double tf = (floor.y - view.eye.y()) / dir.y();
                    if (tf > 0 && tf < t) {
                        t = tf;
                        c = shadeFloor(floor, view.eye + tf * dir, tf, bg, light);
                    }
                }
                depth[size_t(j) * size_t(W) + size_t(i)] = t;
                putPixel(image, i, j, c);
            }
        }
    });

    // Points: discs of the projected pscale (at least the pixel they fall in), kept where they
    // are in front of the surface; the bias lets foam riding on the surface show.
    const double bias = frame.surface ? 1.5 * frame.surface->voxelSize()[0] : 0.0;
    const double focalPixels = 0.5 * W / view.tanX;
    for (const Splat& s : frame.points) {
        double x, y, dist;
        if (!view.project(s.position, x, y, dist)) continue;
        const double r = std::clamp(s.radius * focalPixels / dist, 0.71, 8.0);
        if (x + r < 0 || y + r < 0 || x - r > W || y - r > H) continue;
        const Rgb c = pointColour(s.kind);
        const int x0 = std::max(0, int(std::floor(x - r))), x1 = std::min(W - 1, int(x + r));
        const int y0 = std::max(0, int(std::floor(y - r))), y1 = std::min(H - 1, int(y + r));
        for (int py = y0; py <= y1; ++py)
            for (int px = x0; px <= x1; ++px) {
                const double dx = px + 0.5 - x, dy = py + 0.5 - y;
                if (dx * dx + dy * dy > r * r) continue;
                double& z = depth[size_t(py) * size_t(W) + size_t(px)];
                if (dist > z + bias) continue;
                if (s.kind == PointKind::Mist) {
                    // Mist is a haze: a third of each droplet's colour over what is behind it,
                    // and it hides nothing (no depth written).
                    uint8_t* q = image.at(px, py);
                    const Rgb behind(q[0] / 255.0, q[1] / 255.0, q[2] / 255.0);
                    putPixel(image, px, py, behind + (c - behind) / 3.0);
                    continue;
                }
                z = std::min(z, dist);
                putPixel(image, px, py, c);
            }
    }
    return image;
}

// ---------------------------------------------------------------- contact sheet

/// Box-filtered downscale (nearest pixel when enlarging).
Image thumbnail(const Image& src, int w, int h)
{
    Image out(w, h);
    for (int y = 0; y < h; ++y) {
        const int sy0 = int(int64_t(y) * src.height / h);
        const int sy1 = std::max(sy0 + 1, int(int64_t(y + 1) * src.height / h));
        for (int x = 0; x < w; ++x) {
            const int sx0 = int(int64_t(x) * src.width / w);
            const int sx1 = std::max(sx0 + 1, int(int64_t(x + 1) * src.width / w));
            int sum[3] = {0, 0, 0}, n = 0;
            for (int sy = sy0; sy < sy1; ++sy)
                for (int sx = sx0; sx < sx1; ++sx, ++n)
                    for (int a = 0; a < 3; ++a) sum[a] += src.at(sx, sy)[a];
            for (int a = 0; a < 3; ++a) out.at(x, y)[a] = uint8_t((sum[a] + n / 2) / n);
        }
    }
    return out;
}

Image contactSheet(const std::vector<Image>& thumbs)
{
    const int n = int(thumbs.size());
    const int tw = thumbs.front().width, th = thumbs.front().height;
    const int cols = std::min(n, kSheetColumns), rows = (n + cols - 1) / cols;
    Image sheet(cols * tw + (cols + 1) * kSheetGap, rows * th + (rows + 1) * kSheetGap);
    std::fill(sheet.rgb.begin(), sheet.rgb.end(), uint8_t(40));
    for (int k = 0; k < n; ++k) {
        const int ox = kSheetGap + (k % cols) * (tw + kSheetGap);
        const int oy = kSheetGap + (k / cols) * (th + kSheetGap);
        for (int y = 0; y < th; ++y)
            std::copy_n(thumbs[size_t(k)].at(0, y), size_t(tw) * 3, sheet.at(ox, oy + y));
    }
    return sheet;
}

void checkSize(int width, int height)
{
    if (width < 16 || height < 16 || width > 16384 || height > 16384)
        throw InputError("render: image size " + std::to_string(width) + "x" +
                         std::to_string(height) + " is outside 16..16384 pixels");
}

} // namespace

// ---------------------------------------------------------------- public

RenderCamera parseCamera(const std::string& text)
{
    const std::vector<std::string> parts = splitCommas(text);
    auto bad = [&](const std::string& why) {
        return InputError("--camera: " + why + " in \"" + text +
                          "\" (the format is ex,ey,ez,tx,ty,tz[,fov])");
    };
    if (parts.size() != 6 && parts.size() != 7) throw bad("need 6 or 7 numbers");
    double v[7];
    for (size_t k = 0; k < parts.size(); ++k)
        if (!parseDouble(parts[k], v[k])) throw bad("\"" + parts[k] + "\" is not a finite number");
    RenderCamera c;
    c.given = true;
    for (int a = 0; a < 3; ++a) {
        c.eye[size_t(a)] = v[a];
        c.target[size_t(a)] = v[3 + a];
    }
    if (parts.size() == 7) c.fovDegrees = v[6];
    if (!(c.fovDegrees > 0 && c.fovDegrees < 170))
        throw bad("the field of view must be in (0, 170) degrees");
    if (c.eye == c.target) throw bad("the eye and the target must differ");
    return c;
}

void parseFrameRange(const std::string& text, int& first, int& last)
{
    const size_t dash = text.find('-');
    const std::string a = text.substr(0, dash);
    const std::string b = dash == std::string::npos ? a : text.substr(dash + 1);
    int f = 0, l = 0;
    if (!parseInt(a, f) || !parseInt(b, l) || f < 1 || l < f)
        throw InputError("--frames: expected A-B with 1 <= A <= B (or one frame A), got \"" +
                         text + "\"");
    first = f;
    last = l;
}

Image renderFrameImage(const std::string& frameVdb, const RenderCamera& camera, int width,
                       int height)
{
    openvdb::initialize();
    checkSize(width, height);
    const Frame frame = readFrame(frameVdb, true);
    BBoxd box;
    const bool haveLiquid = liquidBounds(*frame.surface, box);
    if (!haveLiquid) box = BBoxd(Vec3d(0.0), Vec3d(1.0));
    const View view(camera.given ? camera : autoCamera(box, width, height, camera.fovDegrees),
                    width, height);
    return renderView(frame, view, makeFloor(haveLiquid, box, view));
}

void renderFramePreview(const std::string& frameVdb, const std::string& png,
                        const RenderCamera& camera, int width, int height)
{
    const Image image = renderFrameImage(frameVdb, camera, width, height);
    std::error_code ec;
    const fs::path parent = fs::path(png).parent_path();
    if (!parent.empty()) fs::create_directories(parent, ec);
    writePng(png, image);
}

void writeContactSheet(const std::vector<std::string>& pngs, const std::string& sheet)
{
    if (pngs.empty()) return;
    const size_t n = std::min(pngs.size(), size_t(kSheetFrames));
    std::vector<Image> thumbs;
    for (size_t k = 0; k < n; ++k) {
        const size_t i = n == 1 ? 0 : k * (pngs.size() - 1) / (n - 1);
        const Image image = readPng(pngs[i]);
        const int h = std::max(1, int(std::lround(double(kThumbWidth) * image.height /
                                                   std::max(1, image.width))));
        thumbs.push_back(thumbnail(image, kThumbWidth, h));
    }
    writePng(sheet, contactSheet(thumbs));
}

RenderResult runRender(const RenderOptions& options)
{
    openvdb::initialize();
    checkSize(options.width, options.height);
    const CacheFrames cache =
        framesInRange("render", options.cacheDir, options.first, options.last);
    const std::vector<int>& frames = cache.frames;

    RenderResult result;
    result.name = cache.name;
    result.outDir = options.outDir.empty() ? (fs::path(options.cacheDir) / "render").string()
                                           : options.outDir;
    std::error_code ec;
    fs::create_directories(result.outDir, ec);
    if (ec) throw InputError("render: cannot create " + result.outDir + " (" + ec.message() + ")");

    // One camera and floor for the run, so the contact sheet reads as motion: the union of the
    // liquid over the rendered frames. This pass also checks every frame before any PNG. A
    // window that follows a target (domain.follow) takes the camera with it: each frame's liquid
    // and view are placed by its window's offset from the first rendered frame's.
    BBoxd box;
    bool haveLiquid = false;
    std::vector<Vec3d> offset;
    Vec3d firstWindow(0.0);
    for (int f : frames) {
        const Frame frame = readFrame(framePath(options.cacheDir, cache.name, f), false);
        offset.push_back(offset.empty() ? Vec3d(0.0) : frame.windowMin - firstWindow);
        if (offset.size() == 1) firstWindow = frame.windowMin;
        BBoxd b;
        if (liquidBounds(*frame.surface, b)) {
            b.translate(-offset.back());
            expandBox(box, haveLiquid, b);
        }
    }
    if (!haveLiquid) box = BBoxd(Vec3d(0.0), Vec3d(1.0));
    const int W = options.width, H = options.height;
    const RenderCamera camera =
        options.camera.given ? options.camera : autoCamera(box, W, H, options.camera.fovDegrees);
    auto viewAt = [&](const Vec3d& o) {
        RenderCamera c = camera;
        for (int a = 0; a < 3; ++a) {
            c.eye[a] += o[a];
            c.target[a] += o[a];
        }
        return View(c, W, H);
    };
    const Floor floor = makeFloor(haveLiquid, box, viewAt(Vec3d(0.0)));

    const int thumbH = std::max(1, int(std::lround(double(kThumbWidth) * H / W)));
    std::vector<Image> thumbs;
    const int total = int(frames.size());
    for (int k = 0; k < total; ++k) {
        if (options.interrupt && options.interrupt->load()) throw Interrupted();
        const Frame frame = readFrame(framePath(options.cacheDir, cache.name, frames[size_t(k)]),
                                      true);
        const Image image = renderView(frame, viewAt(offset[size_t(k)]), floor);
        const std::string png = pngPath(result.outDir, cache.name, frames[size_t(k)]);
        writePng(png, image);
        thumbs.push_back(thumbnail(image, kThumbWidth, thumbH));
        ++result.frames;
        if (options.onFrame) options.onFrame(k + 1, total, png);
    }
    result.contactSheet = (fs::path(result.outDir) / "contact_sheet.png").string();
    writePng(result.contactSheet, contactSheet(thumbs));
    return result;
}

} // namespace spindrift
