// SPDX-License-Identifier: Apache-2.0
/// @file Render.h
/// @brief `spindrift render CACHE_DIR`: one PNG per cached frame and a contact sheet of the run.
///
/// The `surface` level set is ray traced with OpenVDB's LevelSetRayIntersector through a
/// tools::PerspectiveCamera and shaded matte (Lambert, a light from the camera's upper side),
/// over a grey-blue gradient and a grey floor at the run's lowest liquid height (where liquid in
/// a tank rests). The points grids `spray`, `foam` and `bubbles` of the frame, and `spray` of
/// `<name>_spray.<FFFF>.vdb` when `spindrift spray` wrote one, are splatted over it as discs
/// (pscale projected, at least a pixel), depth tested against the surface and the floor.
///
/// OpenVDB headers stay out of this file: main.cpp includes it.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace spindrift {

/// A pinhole camera in world space, y up. fovDegrees is the horizontal field of view (as
/// OpenVDB's PerspectiveCamera takes it); the vertical one follows from the image's aspect.
struct RenderCamera {
    bool given = false;  ///< false: frame the liquid automatically
    std::array<double, 3> eye{{0, 0, 0}}, target{{0, 0, 0}};
    double fovDegrees = 40;
};

/// Parse the `--camera` value "ex,ey,ez,tx,ty,tz[,fov]". Throws InputError naming `--camera` for
/// a wrong count, a non-number, eye == target or a field of view outside (0, 170) degrees.
RenderCamera parseCamera(const std::string& text);

/// Parse the `--frames` value "A-B" (or "A", one frame) into @a first <= @a last, both >= 1.
/// Throws InputError naming `--frames`.
void parseFrameRange(const std::string& text, int& first, int& last);

struct RenderOptions {
    std::string cacheDir;  ///< holds `<name>.<FFFF>.vdb`
    std::string outDir;    ///< default: CACHE_DIR/render
    int first = 0, last = 0;  ///< frames to render; 0 = from the first / to the last cached
    RenderCamera camera;      ///< !given: one automatic camera for the whole run
    int width = 960, height = 540;
    /// Called after each PNG: (index among the rendered frames from 1, their count, file).
    std::function<void(int frame, int total, const std::string& png)> onFrame;
    const std::atomic<bool>* interrupt = nullptr;
};

struct RenderResult {
    std::string outDir;
    std::string name;          ///< the cache's `<name>`
    int frames = 0;            ///< PNGs written, `<name>.<FFFF>.png`
    std::string contactSheet;  ///< `OUT/contact_sheet.png`
};

/// Render the frames of a cache. `<name>` is found from the files (`*_spray.*` and the
/// checkpoint excluded; with several caches in one folder, the one with most frames). Throws
/// InputError for a missing folder, no frames (in the range), a frame without a float level set
/// `surface` or bad sizes; Interrupted when asked to stop (finished PNGs stay).
RenderResult runRender(const RenderOptions& options);

/// Contact sheet layout: thumbnails kThumbWidth wide (height in the frames' aspect, rounded),
/// in rows of up to kSheetColumns, kSheetGap pixels between them and around the edge.
constexpr int kThumbWidth = 240;
constexpr int kSheetColumns = 6;
constexpr int kSheetGap = 4;

/// An 8-bit sRGB image, rows top to bottom, 3 bytes per pixel.
struct Image {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;
    Image() = default;
    Image(int w, int h) : width(w), height(h), rgb(size_t(w) * size_t(h) * 3, 0) {}
    uint8_t* at(int x, int y) { return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3]; }
    const uint8_t* at(int x, int y) const
    {
        return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3];
    }
};

/// One frame file as an image. !camera.given frames this frame's liquid alone; the floor is at
/// its lowest liquid height. Throws InputError naming the file if it has no level set `surface`.
Image renderFrameImage(const std::string& frameVdb, const RenderCamera& camera, int width,
                       int height);

/// renderFrameImage written to @a png: the per-frame preview of `spindrift run`.
void renderFramePreview(const std::string& frameVdb, const std::string& png,
                        const RenderCamera& camera, int width, int height);

/// A contact sheet of the PNGs @a pngs (in order; at most kSheetFrames of them, evenly spaced
/// from first to last) written to @a sheet: what `spindrift run` makes of its previews.
constexpr int kSheetFrames = 24;
void writeContactSheet(const std::vector<std::string>& pngs, const std::string& sheet);

} // namespace spindrift
