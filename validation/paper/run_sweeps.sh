#!/bin/bash
# The paper reproduction's sweeps (validation/paper/REPORT.md), resumable: run it again to
# continue after an interruption; finished points are never rerun.
#
#   validation/paper/run_sweeps.sh [full|pilot] [RUNS_DIR]
#
# For each model (MODELS, default "spheres clumps") it writes the scenes from the presets
# (make_scenes.py: "full" = the presets unchanged; "pilot" = 1/6 of the grains in a drum
# 1/sqrt(6) the radius), runs `drumgen sweep` over the Froude window below with LAMMPS
# (RANKS ranks per point, JOBS points at a time), collects it (`drumgen sweep collect`) and
# copies the small tables and plots into validation/paper/<mode>/<model>/ (commit_tables.py)
# with the wall-slip diagnostic (wall_slip.py, from the dumps) and the stick-slip rates
# (sawtooth.py, from the copied tables);
# finally compare_models.py writes the spheres-against-clumps figures and claims.json.
# The runs (dumps: GBs for the full run) stay in RUNS_DIR (default $DRUMGEN_PAPER_RUNS or
# ~/drumgen-paper-runs).
#
# Omega: the sweep sets |Omega| by the Froude number Fr = Omega^2 R_drum / g (keeping the
# presets' clockwise sense) and the run length by a number of drum revolutions per point.
set -euo pipefail
MODE="${1:-full}"
RUNS="${2:-${DRUMGEN_PAPER_RUNS:-$HOME/drumgen-paper-runs}}/$MODE"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PYTHON="${PYTHON:-python3}"
DRUMGEN="${DRUMGEN:-drumgen}"
RANKS="${RANKS:-2}"
JOBS="${JOBS:-1}"
MODELS="${MODELS:-spheres clumps}"

# shellcheck source=window.sh
source "$HERE/window.sh"
window "$MODE" || { echo "run_sweeps.sh: see above" >&2; exit 2; }
SUFFIX=""; [ "$MODE" = pilot ] && SUFFIX="-pilot"

mkdir -p "$RUNS"
"$PYTHON" "$HERE/make_scenes.py" "$RUNS/scenes"
for model in $MODELS; do
    out="$RUNS/$model"
    rc=0
    if [ -f "$out/sweep.json" ]; then
        "$DRUMGEN" sweep --resume "$out" --jobs "$JOBS" || rc=$?
    else
        "$DRUMGEN" sweep "$RUNS/scenes/$model$SUFFIX.toml" --vary "froude+revolutions=$ZIP" \
            --engine lammps --ranks "$RANKS" --jobs "$JOBS" --out "$out" || rc=$?
    fi
    # 1: some point did not complete (collected as such); anything else (2 bad input,
    # 130 interrupted) stops here.
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 1 ]; then
        exit "$rc"
    fi
    "$DRUMGEN" sweep collect --out "$out"
    "$PYTHON" "$HERE/commit_tables.py" "$out" "$HERE/$MODE/$model"
    "$PYTHON" "$HERE/wall_slip.py" "$out" "$HERE/$MODE/$model"
    "$PYTHON" "$HERE/sawtooth.py" "$HERE/$MODE/$model"
done
"$PYTHON" "$HERE/compare_models.py" "$HERE/$MODE"
if [ "$MODE" = pilot ]; then
    "$PYTHON" "$HERE/estimate_cost.py" "$HERE/pilot"
fi
