#!/usr/bin/env bash
# One shard of a respmap sweep per Slurm array task.
#
#   N=16   # shards; every task of the array computes the chunks c with c mod N = its index
#   sbatch --array=0-$((N-1))%8 scripts/slurm/sweep.sbatch sweeps/big.toml $N [OUT]
#
# %8 runs at most 8 tasks at once. A task that fails or is preempted can simply be
# resubmitted (`sbatch --array=5 ...`): finished chunks are skipped, so no work is done twice.
# Environment: RESPMAP (the binary, default `respmap` on PATH), CHUNK_POINTS (points per
# chunk, default 65536; must be the same for every task and for `respmap status/merge`).
#SBATCH --job-name=respmap
#SBATCH --cpus-per-task=2
#SBATCH --output=respmap-%A_%a.log
set -euo pipefail
spec="${1:?usage: sweep.sbatch SPEC N [OUT]}"
n="${2:?usage: sweep.sbatch SPEC N [OUT] (N = number of shards)}"
out="${3:-results}"
respmap="${RESPMAP:-respmap}"
if [ -n "${SLURM_ARRAY_TASK_COUNT:-}" ] && [ "${SLURM_ARRAY_TASK_MAX:-0}" -ge "$n" ]; then
  echo "sweep.sbatch: the array reaches task ${SLURM_ARRAY_TASK_MAX} but N is $n; submit --array=0-$((n-1))" >&2
  exit 2
fi
threads=()
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then threads=(--threads "$SLURM_CPUS_PER_TASK"); fi
exec "$respmap" run "$spec" --out "$out" --shard-from-env --shard-count "$n" \
  --chunk-points "${CHUNK_POINTS:-65536}" "${threads[@]}"
