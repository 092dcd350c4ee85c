#!/bin/sh
# Re-record every file in tests/data/dumps from the decks in this folder.
# Run from tests/data/dumps:  sh decks/record.sh
# Needs the project's LAMMPS (pip, 22 Jul 2025 update 4) and Debian's LIGGGHTS 3.8.0.
set -eu
LMP=${LMP:-../../../.venv/bin/lmp}
"$LMP" -in decks/lammps_discs.in -log none > /dev/null
"$LMP" -in decks/lammps_delete_insert.in -log none > /dev/null
stdbuf -oL liggghts -in decks/liggghts_discs.in -log none > /dev/null
rm -f log.liggghts
# A killed run: the sorted dump cut 150 bytes before its end, in the middle of an atom line
# of the last frame (step 500).
size=$(wc -c < lammps_sorted_17g.dump)
head -c $((size - 150)) lammps_sorted_17g.dump > lammps_truncated.dump
