#!/usr/bin/env bash
# README command 1: install what is missing, build, and run a scene (default:
# scenes/dam_break_spray.json, a dam break striking a block with spray and foam).
# Arguments go to `spindrift run`, e.g. tools/run.sh scenes/dam_break.json --frames 12
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/tools/setup.sh"
exec "${SPINDRIFT_BUILD_DIR:-$root/build}/spindrift" run "$@"
