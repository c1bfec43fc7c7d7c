// SPDX-License-Identifier: Apache-2.0
#include "io/Png.h"

#include <spindrift/Scene.h>

#include <png.h>

#include <filesystem>
#include <stdexcept>

namespace spindrift {

namespace fs = std::filesystem;

void writePng(const std::string& path, const Image& image)
{
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
        throw std::runtime_error("cannot write " + path + ": empty or inconsistent image");
    const fs::path target(path);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    png.width = png_uint_32(image.width);
    png.height = png_uint_32(image.height);
    png.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&png, tmp.c_str(), 0, image.rgb.data(), 0, nullptr)) {
        const std::string why = png.message;
        png_image_free(&png);
        std::error_code ec;
        fs::remove(tmp, ec);
        throw std::runtime_error("cannot write " + path + ": " + why);
    }
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw std::runtime_error("cannot write " + path + ": " + ec.message());
}

Image readPng(const std::string& path)
{
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&png, path.c_str()))
        throw InputError(path + ": cannot read PNG (" + png.message + ")");
    png.format = PNG_FORMAT_RGB;
    Image image(int(png.width), int(png.height));
    // An opaque background for files with alpha: composite over black, as a viewer on black.
    const png_color black{0, 0, 0};
    if (!png_image_finish_read(&png, &black, image.rgb.data(), 0, nullptr)) {
        const std::string why = png.message;
        png_image_free(&png);
        throw InputError(path + ": cannot read PNG (" + why + ")");
    }
    return image;
}

} // namespace spindrift
