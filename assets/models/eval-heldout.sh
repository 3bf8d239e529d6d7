#!/usr/bin/env bash
# Single-pass evaluation of a model (the net alone) as in MODEL_CARD.md: the
# held-out sequences written by make-eval-data.sh and the KITTI evaluation
# frames of ../shared/data/kitti/SPLITS.md, each in three protocols:
#   image     --inject-seed 7: a deviation per frame within the full label
#             ranges, the image re-sampled to it (the paper's protocol)
#   believed  --inject-seed 7 --inject-into believed: image as recorded, the
#             believed theta off (the loop's case, a car's)
#   zero      no deviation (believed = truth)
# (kitti-image, kitti-believed, kitti-zero on the KITTI frames). Prints one
# table per protocol (summarise-net.py: errors with no correction beside, the
# image-space RMS, the rotation bias, the 2-sigma coverage) and keeps the
# results under OUT.
# Usage: assets/models/eval-heldout.sh CALICA_BIN MODEL OUT [DATA_EVAL_DIR] [KITTI_ROOT]
set -euo pipefail
bin=${1:?calica binary}; model=${2:?model .safetensors}; out=${3:?output folder}
data=${4:-data-eval}; kitti=${5:-../shared/data/kitti}
mkdir -p "$out/image" "$out/believed" "$out/zero"
for seq in "$data"/*/; do
  seq=${seq%/}
  [ -f "$seq/calib_usm.json" ] || continue
  name=$(basename "$seq")
  "$bin" calibrate --model "$model" --data "$seq" --inject-seed 7 --threads 1 --out "$out/image/$name.json" > /dev/null 2>&1
  "$bin" calibrate --model "$model" --data "$seq" --inject-seed 7 --inject-into believed --threads 1 \
    --out "$out/believed/$name.json" > /dev/null 2>&1
  "$bin" calibrate --model "$model" --data "$seq" --threads 1 --out "$out/zero/$name.json" > /dev/null 2>&1
done
if [ -d "$kitti/object/testing" ]; then
  # Seven frames are few: the deviating protocols draw one deviation per
  # frame for each of KITTI_SEEDS (default 7-11: 35 samples).
  for p in image believed zero; do
    mkdir -p "$out/kitti-$p"
    seeds=${KITTI_SEEDS:-7 8 9 10 11}
    [ $p = zero ] && seeds=0
    for s in $seeds; do
      extra=()
      [ $p = image ] && extra=(--inject-seed "$s")
      [ $p = believed ] && extra=(--inject-seed "$s" --inject-into believed)
      k() { "$bin" calibrate --model "$model" --threads 1 "${extra[@]}" "$@" > /dev/null 2>&1; }
      k --data "$kitti/object/testing" --out "$out/kitti-$p/object-testing-s$s.json"
      k --data "$kitti/object/training" --frames 0:1 --out "$out/kitti-$p/object-training-000000-s$s.json"
      k --data "$kitti/object/training" --frames 6:7 --out "$out/kitti-$p/object-training-000006-s$s.json"
      k --data "$kitti/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync" --out "$out/kitti-$p/raw-drive-UNKNOWN-s$s.json"
    done
  done
fi
python3 "$(dirname "$0")/summarise-net.py" "$out"
