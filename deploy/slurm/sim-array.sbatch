#!/usr/bin/env bash
# Sharded `calica sim` as a Slurm job array: task K of N renders frames
# [K F / N, (K + 1) F / N) of one sequence into the shared folder OUT; the
# union of the N tasks is byte for byte the unsharded sequence (shards write
# atomically and may run at once).
#   sbatch deploy/slurm/sim-array.sbatch            # edit the four paths below
#   sbatch --array=0-15 deploy/slurm/sim-array.sbatch   # more shards: N follows the array
#SBATCH --job-name=calica-sim
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=calica-sim-%A_%a.log
set -euo pipefail
: "${CALICA:=calica}"            # the calica binary (on PATH, or a path on the shared file system)
: "${SCENE:=city}"               # scene name or description YAML
: "${FRAMES:=400}"
: "${SEED:=7}"
: "${DRIFT:=thermal+shock}"
: "${OUT:=/shared/calica/seq/city7}"   # shared by every task
: "${SLURM_ARRAY_TASK_ID:?run under sbatch (or set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT)}"
: "${SLURM_ARRAY_TASK_COUNT:?}"
exec "$CALICA" sim --scene "$SCENE" --frames "$FRAMES" --seed "$SEED" --drift "$DRIFT" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --out "$OUT" --quiet
