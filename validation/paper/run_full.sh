#!/bin/bash
# The full-size sweeps of REPORT.md, a session at a time (they take about 25 h on 2 cores;
# a session lasts 3 h and keeps nothing but what is committed).
#
#   validation/paper/run_full.sh MODEL SECONDS      # MODEL: spheres or clumps
#
# 1. The sweep folder RUNS/full/MODEL (RUNS: $DRUMGEN_PAPER_RUNS, default ~/drumgen-paper-runs)
#    is restored from the carried state committed in validation/paper/full/MODEL/ if it does
#    not exist; with nothing committed yet the sweep is planned (scenes from the presets,
#    settled once, no run).
# 2. `drumgen sweep --resume` runs what is not complete, JOBS points at a time (default 2,
#    RANKS ranks each, default 1: set when planned), for at most SECONDS; then the running
#    points are interrupted (SIGINT: they leave restart files).
# 3. `drumgen sweep carry` records the unfinished points' new frames as segments and writes
#    the small resumable state, the tables and the figures to validation/paper/full/MODEL/;
#    wall_slip.py adds the wall-slip diagnostic of the points whose dumps are here,
#    sawtooth.py the stick-slip rates of the complete points (from the carried tables), and
#    compare_models.py the cross-model claims once both models have tables; full_progress.py
#    writes full/progress.json (steps done and left, measured rate, remaining hours).
# Commit validation/paper/full/ afterwards; the next session runs the same command.
set -euo pipefail
MODEL="${1:?usage: run_full.sh MODEL SECONDS}"
BUDGET="${2:?usage: run_full.sh MODEL SECONDS}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RUNS="${DRUMGEN_PAPER_RUNS:-$HOME/drumgen-paper-runs}/full"
PYTHON="${PYTHON:-python3}"
DRUMGEN="${DRUMGEN:-drumgen}"
JOBS="${JOBS:-2}"
RANKS="${RANKS:-1}"
case "$MODEL" in spheres|clumps) ;; *) echo "run_full.sh: MODEL '$MODEL' (allowed: spheres, clumps)" >&2; exit 2 ;; esac
DEST="$HERE/full/$MODEL"
work="$RUNS/$MODEL"
# shellcheck source=window.sh
source "$HERE/window.sh"
window full

mkdir -p "$RUNS"
if [ ! -f "$work/sweep.json" ]; then
    if [ -f "$DEST/sweep.json" ]; then
        echo "run_full.sh: restoring $work from $DEST"
        cp -r "$DEST" "$work"
    else
        "$PYTHON" "$HERE/make_scenes.py" "$RUNS/scenes"
        "$DRUMGEN" sweep "$RUNS/scenes/$MODEL.toml" --vary "froude+revolutions=$ZIP" \
            --engine lammps --ranks "$RANKS" --job slurm --out "$work"
    fi
fi
rc=0
timeout -s TERM -k 180 "$BUDGET" "$DRUMGEN" sweep --resume "$work" --jobs "$JOBS" || rc=$?
# 0 all complete, 1 some point incomplete, 124/130 the budget ended (points interrupted)
case "$rc" in 0|1|124|130) ;; *) exit "$rc" ;; esac
"$DRUMGEN" sweep carry "$work" --to "$DEST"
"$PYTHON" "$HERE/wall_slip.py" "$work" "$DEST"
"$PYTHON" "$HERE/sawtooth.py" "$DEST"
"$PYTHON" "$HERE/full_progress.py" "$HERE/full"
if [ -f "$HERE/full/spheres/sweep.csv" ] && [ -f "$HERE/full/clumps/sweep.csv" ]; then
    "$PYTHON" "$HERE/compare_models.py" "$HERE/full"
fi
