#!/bin/bash
# The labelled sensitivity runs of REPORT.md section 4, on the pilot scenes, at the Froude
# window's two ends (Fr 1e-4 for 0.4 turns, Fr 1e-2 for 1.5 turns), one field changed each.
# Resumable like run_sweeps.sh (rerun the same command); tables go to validation/paper/pilot/.
# Interrupted at a session's end: `drumgen sweep carry RUNS/pilot/sens-NAME --to
# validation/paper/pilot/sens-NAME` keeps its state; the next run restores it from there.
#
#   validation/paper/run_sensitivity.sh [NAME ...]      (runs in $DRUMGEN_PAPER_RUNS/pilot)
#
# NAMES (default: all): spheres-sd20 clumps-wall1.5r clumps-wall2r spheres-mu0.1
#                       spheres-mugrains0.1 spheres-ysi
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RUNS="${DRUMGEN_PAPER_RUNS:-$HOME/drumgen-paper-runs}/pilot"
PYTHON="${PYTHON:-python3}"
DRUMGEN="${DRUMGEN:-drumgen}"
ENDS="froude+revolutions=1e-4:0.4,1e-2:1.5"
declare -A MODEL=( [spheres-sd20]=spheres [clumps-wall1.5r]=clumps [clumps-wall2r]=clumps
                   [spheres-mu0.1]=spheres [spheres-mugrains0.1]=spheres
                   [spheres-ysi]=spheres )
declare -A VARY=(
  # 20 % radius spread instead of 10 %
  [spheres-sd20]="grains.radius_sd=0.0002"
  # wall spheres 1.5 r and 2 r (touching) apart instead of 1 r
  [clumps-wall1.5r]="drum.wall_sphere_spacing=0.001125"
  [clumps-wall2r]="drum.wall_sphere_spacing=0.0015"
  # Coulomb friction a fifth of the preset's, grains and wall
  [spheres-mu0.1]="contact.mu+drum.wall_contact.mu=0.1:0.1"
  # the grains' Coulomb friction only (the wall keeps mu = 0.5): separates grain from wall
  [spheres-mugrains0.1]="contact.mu=0.1"
  # the paper's Y = 1e4 read literally in SI (N/m^1.5), grains and wall
  [spheres-ysi]="contact.youngs+drum.wall_contact.youngs=1e4:1e4"
)
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(spheres-sd20 clumps-wall1.5r clumps-wall2r spheres-mu0.1
                                  spheres-mugrains0.1 spheres-ysi)
mkdir -p "$RUNS"
[ -d "$RUNS/scenes" ] || "$PYTHON" "$HERE/make_scenes.py" "$RUNS/scenes"
for name in "${names[@]}"; do
  [ -n "${VARY[$name]:-}" ] || { echo "run_sensitivity.sh: '$name' (allowed: ${!VARY[*]})" >&2; exit 2; }
  out="$RUNS/sens-$name"
  # a run carried from an earlier session (drumgen sweep carry, after an interruption)
  if [ ! -f "$out/sweep.json" ] && [ -d "$HERE/pilot/sens-$name/scenes" ]; then
    cp -r "$HERE/pilot/sens-$name" "$out"
  fi
  rc=0
  if [ -f "$out/sweep.json" ]; then
    "$DRUMGEN" sweep --resume "$out" --jobs 1 || rc=$?
  else
    "$DRUMGEN" sweep "$RUNS/scenes/${MODEL[$name]}-pilot.toml" --vary "${VARY[$name]}" \
      --vary "$ENDS" --engine lammps --ranks 1 --jobs 1 --out "$out" || rc=$?
  fi
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then exit "$rc"; fi
  "$DRUMGEN" sweep collect --out "$out"
  "$PYTHON" "$HERE/commit_tables.py" "$out" "$HERE/pilot/sens-$name"
  "$PYTHON" "$HERE/wall_slip.py" "$out" "$HERE/pilot/sens-$name"
  "$PYTHON" "$HERE/sawtooth.py" "$HERE/pilot/sens-$name"
done
