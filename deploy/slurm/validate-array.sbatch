#!/usr/bin/env bash
# Sharded `calica validate` as a Slurm job array: task K of N runs the suite's
# scenarios i with i mod N = K into OUT/shard-K (its own report.json, gated on
# its scenarios, and the parts --merge needs). Then merge once all have ended:
#   jid=$(sbatch --parsable deploy/slurm/validate-array.sbatch)
#   sbatch --dependency=afterany:$jid deploy/slurm/validate-merge.sbatch
# (afterany: a shard whose gate failed exits 1, and its report still merges.)
#SBATCH --job-name=calica-validate
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=01:00:00
#SBATCH --output=calica-validate-%A_%a.log
set -euo pipefail
: "${CALICA:=calica}"
: "${SUITE:=/shared/calica/assets/suites/default.yaml}"
: "${MODEL:=/shared/calica/assets/models/calica-s.safetensors}"
: "${OUT:=/shared/calica/report}"
: "${SLURM_ARRAY_TASK_ID:?run under sbatch (or set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT)}"
: "${SLURM_ARRAY_TASK_COUNT:?}"
# Exit 1 (this shard's gate failed) is a result, not a job failure: the merge judges.
"$CALICA" validate --suite "$SUITE" --model "$MODEL" --threads "${SLURM_CPUS_PER_TASK:-2}" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" || [ $? -eq 1 ]
