#!/usr/bin/env bash
# A sweep as a Slurm job array: each array task runs its slice of the sweep's cases (the slice
# comes from SLURM_ARRAY_TASK_ID / _MIN / _MAX / _COUNT / _STEP) into its own results file of
# the shared output folder, using the task's cores. Submit from the repository, then merge:
#
#   sbatch --array=0-3 scripts/slurm/sweep.sbatch model-spec/sweeps/seeds.toml out/sweeps/seeds
#   stewart sweep merge out/sweeps/seeds      # once every task has ended: merged.jsonl
#   stewart sweep report out/sweeps/seeds     # sweep.md and its plots
#
# When a task dies, submit the same array again: tasks whose results file is complete end at
# once, the others run only the cases their file lacks. STEWART names the binary (default:
# `stewart` on PATH, else target/release/stewart).
#SBATCH --job-name=stewart-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail

if [ "$#" -ne 2 ]; then
    echo "usage: sbatch --array=0-N scripts/slurm/sweep.sbatch SWEEP_FILE OUTPUT_DIR" >&2
    exit 2
fi
stewart="${STEWART:-$(command -v stewart || echo target/release/stewart)}"
exec "$stewart" sweep "$1" --out "$2" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
