# The sweeps' Froude window and run lengths (REPORT.md section 1), sourced by run_sweeps.sh
# and run_full.sh:  window MODE  sets ZIP to the --vary froude+revolutions list of MODE.
# The Froude window: 6 values, logarithmically spaced from 1e-4 to 1e-2.
FROUDE=(1e-4 2.5e-4 6.3e-4 1.6e-3 4e-3 1e-2)
window() {
    local revs
    case "$1" in
        # full: at least one revolution at the lowest Omega, several at the highest.
        full)  revs=(1 1.5 2 3 3 4) ;;
        # pilot: what one session's budget allowed on a shared 2-core machine.
        pilot) revs=(0.4 0.5 0.6 0.8 1 1.5) ;;
        *) echo "mode '$1' (allowed: full, pilot)" >&2; return 2 ;;
    esac
    ZIP=""
    local k
    for k in "${!FROUDE[@]}"; do ZIP="${ZIP:+$ZIP,}${FROUDE[$k]}:${revs[$k]}"; done
}
