#!/usr/bin/env bash
# The loop and real-sensor fine-tune of calica-s (issue 20; MODEL_CARD.md, "For
# the loop and for real sensors"):
#   1. training data: make-train-data.sh CALICA 20 into DATA unless DATA
#      exists (88 sequences, 1160 frames, as the ablation uses);
#   2. train: assets/models/calica-s-loop.yaml with every sequence of DATA and
#      KITTI's object/training frames (weight KITTI_WEIGHT; the evaluation-only
#      frames of SPLITS.md are never loaded) as sources, from INIT's weights;
#   3. --fit-sigma SIGMA_LABELS: the predicted sigmas calibrated on validation
#      labels;
#   4. eval-heldout.sh on the held-out sequences and the KITTI evaluation frames.
# Usage: assets/models/finetune-loop.sh CALICA_BINARY OUT_DIR
# Environment: DATA (data-ablation/), EVAL (data-eval/), KITTI
# (../shared/data/kitti), INIT (assets/models/calica-s.safetensors),
# KITTI_WEIGHT (15), SIGMA_LABELS (512), STEPS (the config's 3000; fewer for a
# smoke run), CONFIG (assets/models/calica-s-loop.yaml; calica-s-realism.yaml
# is ft12's). An interrupted run resumes from its
# checkpoint when the script is run again.
set -euo pipefail
bin=$(realpath "${1:?calica binary}")
out=$(mkdir -p "${2:?output folder}" && realpath "$2")
root=$(cd "$(dirname "$0")/../.." && pwd)
data=${DATA:-$root/data-ablation}
eval_data=${EVAL:-$root/data-eval}
kitti=$(realpath "${KITTI:-$root/../shared/data/kitti}")
init=$(realpath "${INIT:-$root/assets/models/calica-s.safetensors}")
weight=${KITTI_WEIGHT:-15}
steps=()
[ -n "${STEPS:-}" ] && steps=(--max-steps "$STEPS")
log() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$out/finetune.log"; }

[ -d "$data" ] || OUT=$data "$root/assets/models/make-train-data.sh" "$bin" 20 > "$out/data.log" 2>&1
{
  sed -e '/^  sources:/d' "${CONFIG:-$root/assets/models/calica-s-loop.yaml}"
  echo "  sources:    # every sequence of $data, then KITTI's training frames"
  for s in "$data"/*/calibration_truth.csv; do echo "    - $(dirname "$s")"; done
  echo "    - {path: $kitti/object/training, weight: $weight}"
} > "$out/train.yaml"
log "training into $out (KITTI weight $weight, from $init)"
t0=$SECONDS
"$bin" train --config "$out/train.yaml" --init "$init" --out "$out/trained.safetensors" --run-dir "$out/run" --resume "${steps[@]}" \
  > "$out/train.log" 2>&1
log "trained in $((SECONDS - t0)) s"
"$bin" train --config "$out/train.yaml" --init "$out/trained.safetensors" --fit-sigma "${SIGMA_LABELS:-512}" \
  --out "$out/calica-s.safetensors" > "$out/fit-sigma.log" 2>&1
log "$(grep -h 'coverage\|sigma_scale' "$out/fit-sigma.log")"
[ -d "$eval_data" ] || "$root/assets/models/make-eval-data.sh" "$bin" > "$out/eval-data.log" 2>&1
"$root/assets/models/eval-heldout.sh" "$bin" "$out/calica-s.safetensors" "$out/eval" "$eval_data" "$kitti" | tee "$out/eval.md"
