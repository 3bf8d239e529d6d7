#!/usr/bin/env bash
# Synthetic training data for calica-s (see MODEL_CARD.md): several scenes,
# seeds and camera rigs (KITTI pinhole f 721.5 xi 0 at 1242x375 and USM
# lenses up to xi 1.0), written by `calica sim` into data-train/ (gitignored).
# Usage: assets/models/make-train-data.sh CALICA_BINARY [FRAMES]
# OUT=DIR writes into DIR instead of data-train/ (data-train-wide/ with WIDE=1).
#
# WIDE=1 renders every rig wider than its nominal lens, f - WIDE_F_PX (175)
# and xi + WIDE_XI (0.60), into data-train-wide/; a config with
# `train.believed_lens_offset: {f_px: 175, xi: -0.60}` then believes the
# nominal lens, and no label within the ranges (f +-100 px, xi +-0.48, the rig
# turn of 2 deg, `labels.believed_jitter` of f +-50 px and xi +-0.12)
# re-samples from outside the rendered image (calica/net/config.h).
set -euo pipefail
calica=${1:?path to the calica binary}
frames=${2:-40}
root=$(cd "$(dirname "$0")/../.." && pwd)
wide=${WIDE:-0}
out=$root/data-train
[ "$wide" = 1 ] && out=$root/data-train-wide
out=${OUT:-$out}
mkdir -p "$out/scenes"
# rig name, f, xi (cx, cy stay at the scene's values; KITTI uses its own)
rigs=("kitti 721.5377 0.0" "usm025 900.0 0.25" "usm048 1067.9 0.48" "usm075 1262.0 0.75" "usm100 1443.0 1.0")
# scene, seed, rig index; validation groups are chosen by calica train (20 % of sequences)
jobs=("city 11 0" "city 12 2" "city 13 4" "residential 21 0" "residential 22 1" "residential 23 3"
      "highway 31 2" "highway 32 0" "city 14 3" "residential 24 4" "tunnel-wall 41 1" "highway 33 4"
      "city 15 0" "city 16 1" "city 17 2" "city 18 0" "city 19 3" "city 20 1"
      "residential 25 0" "residential 26 2" "residential 27 0" "residential 28 1" "residential 29 2" "residential 30 3"
      "highway 34 0" "highway 35 1" "tunnel-wall 42 0" "tunnel-wall 43 2")
# Many short sequences (10 frames, seeds 100..159): more distinct scenes, so
# the net cannot learn what each scene's undistorted image looks like and has
# to compare image and depth; rigs with xi spread over [0, 1] and a centre
# magnification f / (1 + xi) within +-8 % of KITTI's 721.5 px.
# EXTRA_SHORT=N adds N more of them (i = 60 .. 59 + N) with seeds 240 + i, so
# that no seed meets the held-out set (91-96) or the validator's (211-216).
if [ "${SHORT_SEQUENCES:-1}" = 1 ]; then
  scenes=(city residential city residential highway tunnel-wall)
  for i in $(seq 0 $((59 + ${EXTRA_SHORT:-0}))); do
    xi=$(awk -v i="$i" 'BEGIN { printf "%.2f", (i * 37 % 11) / 10.0 }')
    f=$(awk -v i="$i" -v xi="$xi" 'BEGIN { printf "%.1f", 721.5377 * (1 + xi) * (0.92 + 0.16 * ((i * 0.618034) % 1)) }')
    rigs+=("r$i $f $xi")
    seed=$((100 + i)); [ "$i" -ge 60 ] && seed=$((240 + i))
    jobs+=("${scenes[$((i % 6))]} $seed $((${#rigs[@]} - 1)) 10")
  done
fi
for job in "${jobs[@]}"; do
  read -r scene seed ri nframes <<<"$job"
  nframes=${nframes:-$frames}
  read -r rig f xi <<<"${rigs[$ri]}"
  if [ "$wide" = 1 ]; then
    f=$(awk -v f="$f" -v d="${WIDE_F_PX:-175}" 'BEGIN { printf "%.4f", f - d }')
    xi=$(awk -v xi="$xi" -v d="${WIDE_XI:-0.60}" 'BEGIN { printf "%.2f", xi + d }')
  fi
  name=${scene}-s${seed}-${rig}
  [ -f "$out/$name/calibration_truth.csv" ] && continue
  yaml=$out/scenes/$name.yaml
  sed -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    f:\).*/\1 $f/" \
      -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    xi:\).*/\1 $xi/" \
      "$root/assets/scenes/$scene.yaml" > "$yaml"
  if [ "$rig" = kitti ]; then
    sed -i -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cx:\).*/\1 609.5593/" \
           -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cy:\).*/\1 172.854/" "$yaml"
  fi
  "$calica" sim --scene "$yaml" --frames "$nframes" --seed "$seed" --drift random-walk --out "$out/$name" --quiet
done
