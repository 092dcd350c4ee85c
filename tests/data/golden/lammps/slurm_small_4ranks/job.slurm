#!/bin/bash
# drumgen: Slurm batch job for scene small: the LAMMPS deck of this folder on
# 4 MPI ranks (scene sha256 42029b993cdadc998d3e3bcd44cd7c188640b7650a98c48f5833680451410359; deck made for LAMMPS 22 Jul 2025 - Update 4).
# Submit from this folder:   sbatch job.slurm
# Set LMP to the LAMMPS executable of the cluster if it is not called lmp; the deck balances the
# load itself (fix balance), so any number of ranks works.
#SBATCH --job-name=drumgen-small
#SBATCH --ntasks=4
#SBATCH --time=00:10:00
#SBATCH --output=slurm-%j.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
if [ ! -f in.drum ]; then
    echo "job.slurm: no in.drum in $PWD: submit from the deck folder" >&2
    exit 2
fi
LMP="${LMP:-lmp}"
srun --ntasks="${SLURM_NTASKS:-4}" "$LMP" -in in.drum -log log.lammps -nocite
# drumgen's decks print DRUMGEN_RUN_COMPLETE as their last line: without it the run is incomplete.
if ! grep -qx DRUMGEN_RUN_COMPLETE log.lammps; then
    echo "job.slurm: incomplete run (no completion marker in log.lammps)" >&2
    exit 1
fi
