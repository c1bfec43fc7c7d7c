#!/usr/bin/env bash
# README command 1: install what is missing, build, and run a scene (default: the dam break).
# Arguments go to `spindrift run`, e.g. tools/run.sh scenes/dam_break.json --frames 12
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/tools/setup.sh"
exec "${SPINDRIFT_BUILD_DIR:-$root/build}/spindrift" run "$@"
