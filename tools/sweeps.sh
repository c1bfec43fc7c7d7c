#!/usr/bin/env bash
# The sweeps behind the README's "Error against run time" plots: each writes
# out/sweep/<name>/sweep.{csv,json,png}; the plots and tables are copied to tests/sweeps/.
# About 25 minutes on 2 cores. Usage: tools/sweeps.sh [NAME ...] (default: all).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${SPINDRIFT_BIN:-$root/build/spindrift}
declare -A sweeps=(
  [zalesak]="zalesak --resolutions 32,64,128 --param method=pls,ls"
  [deformation]="deformation --resolutions 32,64 --param method=pls,ls"
  [zalesak_markers]="zalesak --resolutions 32,64 --param particle_level_set.particles_per_cell=8,16,32"
  [hydrostatic]="hydrostatic --resolutions 16,32,64"
  [standing_wave]="standing_wave --resolutions 20,40"
  [dam_break_cfl]="dam_break --resolutions 10,20 --param time.cfl=0.5,1,2,4"
  [dam_break_cfl30]="dam_break --resolutions 10,20,40 --param time.cfl=1,2,3,4 --set time.fps=30 --set time.frames=8"
  [dam_break_trace]="dam_break --resolutions 10,20,40 --param solver.trace_step_cells=1,1.5,2,3 --set time.fps=30 --set time.frames=8"
  [dam_break_friction]="dam_break --resolutions 10,20 --param physics.wall_friction=0,0.1,1"
  [splash_volume]="splash_volume --resolutions 10,15 --param spray.coupling=off,two_way"
  [splash_volume_cfl]="splash_volume --resolutions 10,15 --param time.cfl=1,2,3"
  [splash_volume_air]="splash_volume --resolutions 10,15 --param solver.air_projection=false,true"
  [splash_volume_air_two_way]="splash_volume --resolutions 10,15 --param solver.air_projection=false,true --set spray.coupling=two_way"
  [sheet_volume]="sheet_volume --resolutions 20,40 --param spray.coupling=off,two_way"
  [sph_targeting]="sph_targeting --resolutions 16,32"
)
order=(zalesak deformation zalesak_markers hydrostatic standing_wave dam_break_cfl
       dam_break_cfl30 dam_break_trace dam_break_friction splash_volume splash_volume_cfl
       splash_volume_air splash_volume_air_two_way sheet_volume
       sph_targeting)
(($#)) && order=("$@")
mkdir -p "$root/tests/sweeps"
for name in "${order[@]}"; do
  # shellcheck disable=SC2086
  "$bin" sweep ${sweeps[$name]} --out "out/sweep/$name"
  cp "out/sweep/$name/sweep.png" "$root/tests/sweeps/$name.png"
  cp "out/sweep/$name/sweep.csv" "$root/tests/sweeps/$name.csv"
done
