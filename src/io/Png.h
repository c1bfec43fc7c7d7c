// SPDX-License-Identifier: Apache-2.0
/// @file Png.h
/// @brief 8-bit RGB PNG files through libpng's simplified API.
#pragma once

#include <spindrift/Render.h>

#include <string>

namespace spindrift {

/// Write @a image to @a path through a hidden temporary in the same folder and a rename, so a
/// viewer watching the folder never opens a partial file. Throws std::runtime_error naming the
/// file on failure.
void writePng(const std::string& path, const Image& image);

/// Read a PNG as 8-bit RGB (any alpha dropped, grey expanded). Throws InputError naming the file.
Image readPng(const std::string& path);

} // namespace spindrift
