// SPDX-License-Identifier: Apache-2.0
#include <spindrift/Version.h>

namespace spindrift {
const char* version() { return SPINDRIFT_VERSION; }
} // namespace spindrift
