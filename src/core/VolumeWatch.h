// SPDX-License-Identifier: Apache-2.0
/// @file VolumeWatch.h
/// @brief A word when the liquid is off its target: by how much, where, and what helps.
#pragma once

#include <spindrift/Scene.h>
#include <spindrift/SimState.h>

#include <string>

namespace spindrift {

/// What the liquid's shape says about where volume goes: its free surface and its faces
/// against colliders, counted as cell faces between a liquid cell and an air or a solid one.
struct LiquidContact {
    double freeArea = 0;     ///< m^2 of faces against air (domain walls not counted)
    double colliderArea = 0; ///< m^2 of faces against colliders
};
LiquidContact liquidContact(const SimState& s);

/// The warning for a frame whose liquid is off its target (two-way spray's exchanges with it
/// booked) by more than liquid.volume_control.warn_error: one line saying by how much, where
/// when the shape tells (spread thinner than the cells resolve, held against colliders) and what
/// helps. Empty when the liquid is within it.
std::string volumeWarning(const Scene& scene, const SimState& s, int frame, double liquidVolume);

} // namespace spindrift
