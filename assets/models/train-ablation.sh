#!/usr/bin/env bash
# The paper's ablation, reproduced (MODEL_CARD.md "Ablation"): every config of
# assets/models/ablation/ trained with the same data, budget and seed, then
#   table 1: the terminal validation losses (f, xi, R, t; metrics.csv's last
#            row) of Exp I-IV and the isolated nets;
#   table 2: end to end (Exp IV) against the isolated pair chained
#            (isolated-intrinsic, then isolated-extrinsic on its f and xi:
#            `calibrate --then-model`), single pass, on the held-out
#            sequences and the KITTI evaluation frames in both protocols
#            (paper: image re-sampled to an injected truth; loop: believed
#            theta off, image as recorded), with the checkerboard metric
#            eps_pred (`checkerboard --score`) beside rotation, translation,
#            f, xi, field and overlay RMS;
#   rerun:   one experiment trained again from scratch; its terminal losses
#            against the first run's.
# Usage: assets/models/train-ablation.sh CALICA_BINARY OUT_DIR
# Environment:
#   STEPS=2000   training steps per run (batch 16; the budget; MODEL_CARD.md
#                gives the time on a 2-core machine). Longer: STEPS=10000.
#   DATA=DIR     training data (default data-ablation/, written by
#                make-train-data.sh CALICA_BINARY 20 when missing: 1160 frames)
#   EVAL=DIR     held-out sequences (default data-eval/, written by
#                make-eval-data.sh when missing)
#   KITTI=DIR    KITTI samples (default ../shared/data/kitti)
#   PHASE=all    train | eval | all
#   RERUN=exp4-siamese   the experiment trained twice ("" = none)
# A run folder with a "done" file is not trained again; an interrupted run
# resumes from its checkpoint (calica train --resume), so the script can be
# re-run after a stop.
set -euo pipefail
bin=$(realpath "${1:?calica binary}")
out=$(mkdir -p "${2:?output folder}" && realpath "$2")
root=$(cd "$(dirname "$0")/../.." && pwd)
steps=${STEPS:-2000}
data=${DATA:-$root/data-ablation}
eval_data=${EVAL:-$root/data-eval}
kitti=${KITTI:-$root/../shared/data/kitti}
phase=${PHASE:-all}
rerun=${RERUN-exp4-siamese}
exps=(exp4-siamese isolated-intrinsic isolated-extrinsic exp1-rgb-frozen exp2-depth-frozen exp3-two-trunks)
log() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$out/ablation.log"; }

# One training run: the config with every sequence of $data as a source and
# the step budget.
train_one() {
  local name=$1 dir=$2
  mkdir -p "$dir"
  [ -f "$dir/done" ] && { log "$name: done before ($dir)"; return; }
  # The budget goes first in the train section, the sources last (train: is
  # the config's last section).
  {
    sed -e '/^  sources:/d' -e '/^  max_steps:/d' -e '/^train:/a\  max_steps: '"$steps" \
      "$root/assets/models/ablation/$name.yaml"
    echo "  sources:    # every sequence of $data"
    for s in "$data"/*/calibration_truth.csv; do echo "    - $(dirname "$s")"; done
  } > "$dir/train.yaml"
  log "$name: training $steps steps into $dir"
  local t0=$SECONDS
  "$bin" train --config "$dir/train.yaml" --out "$dir/$name.safetensors" --run-dir "$dir/run" --resume \
    >> "$dir/train.log" 2>&1
  echo "$((SECONDS - t0))" > "$dir/done"
  log "$name: trained in $((SECONDS - t0)) s"
}

if [ "$phase" = train ] || [ "$phase" = all ]; then
  OUT=$data "$root/assets/models/make-train-data.sh" "$bin" 20 > "$out/data.log" 2>&1
  log "data: $(ls -d "$data"/*/calibration_truth.csv | wc -l) sequences in $data"
  for e in "${exps[@]}"; do train_one "$e" "$out/$e"; done
  [ -n "$rerun" ] && train_one "$rerun" "$out/rerun-$rerun"
fi

if [ "$phase" = eval ] || [ "$phase" = all ]; then
  # The held-out sequences (kept where they exist) unless EVAL names others.
  [ -n "${EVAL:-}" ] || "$root/assets/models/make-eval-data.sh" "$bin" > "$out/eval-data.log" 2>&1
  "$root/assets/models/eval-ablation.sh" "$bin" "$out" "$eval_data" "$kitti"
fi
