#!/usr/bin/env bash
# Merges the shards of validate-array.sbatch into OUT/merged/report.json and
# report.html (the numbers of one unsharded run) and applies the gate: the
# job's exit code is the release verdict (0 pass, 1 gate failed, 2 a shard
# missing or not of this run).
#SBATCH --job-name=calica-validate-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:10:00
#SBATCH --output=calica-validate-merge-%j.log
set -euo pipefail
: "${CALICA:=calica}"
: "${OUT:=/shared/calica/report}"
exec "$CALICA" validate --merge "$OUT"/shard-* --out "$OUT/merged"
