// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace spindrift {
/// Semantic version of the solver, written into every cache file.
const char* version();
} // namespace spindrift
