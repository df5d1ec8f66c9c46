#!/bin/bash
# A cranectl sweep on a Slurm cluster, one shard per array task, then the merge
# (docs/tuning.md, "Shards on a cluster").
#
#   jobid=$(sbatch --parsable --array=0-7 scripts/slurm-sweep.sh)
#   sbatch --dependency=afterok:$jobid scripts/slurm-sweep.sh merge
#
# Each task runs shard (SLURM_ARRAY_TASK_ID + 1) of SLURM_ARRAY_TASK_COUNT into
# $OUT/shard-<i>, on the CPUs Slurm gave it; `merge` joins the shards into $OUT/whole,
# the result the unsharded sweep gives. Set SWEEP_ARGS to the sweep (the --vary, and
# any --config, --set, --samples, --seed, --duration), CRANECTL to the binary.
#SBATCH --job-name=crane-sweep
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
#SBATCH --output=crane-sweep-%A_%a.out
set -euo pipefail

CRANECTL=${CRANECTL:-cranectl}
OUT=${OUT:-sweeps/cluster}
SWEEP_ARGS=${SWEEP_ARGS:---vary plant.payload_mass_kg=0.84..1.56:9 --vary plant.friction.coulomb_n=0.5..4.4:8}

if [ "${1:-}" = merge ]; then
    # shellcheck disable=SC2086
    exec "$CRANECTL" sweep merge "$OUT"/shard-* --out "$OUT/whole" --plot "$OUT/whole/plots"
fi

: "${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-N scripts/slurm-sweep.sh}"
count=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
shard=$((SLURM_ARRAY_TASK_ID + 1))
# shellcheck disable=SC2086
exec "$CRANECTL" sweep $SWEEP_ARGS --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "$shard/$count" --out "$OUT/shard-$shard"
