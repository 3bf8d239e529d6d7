#!/usr/bin/env bash
# Held-out synthetic evaluation sequences for the shipped model (see
# MODEL_CARD.md): scenes and rigs as in make-train-data.sh, seeds 91..98
# never used in training, written into data-eval/ (gitignored).
# Usage: assets/models/make-eval-data.sh CALICA_BINARY [FRAMES]
set -euo pipefail
calica=${1:?path to the calica binary}
frames=${2:-20}
root=$(cd "$(dirname "$0")/../.." && pwd)
out=$root/data-eval
mkdir -p "$out/scenes"
# name scene seed f xi (cx, cy: the scene's values; the KITTI rig uses KITTI's)
jobs=("city-s91-kitti city 91 721.5377 0.0" "residential-s92-usm048 residential 92 1067.9 0.48"
      "city-s93-usm075 city 93 1262.0 0.75" "residential-s94-kitti residential 94 721.5377 0.0"
      "city-s95-usm025 city 95 900.0 0.25" "residential-s96-usm100 residential 96 1443.0 1.0")
for job in "${jobs[@]}"; do
  read -r name scene seed f xi <<<"$job"
  [ -f "$out/$name/calibration_truth.csv" ] && continue
  yaml=$out/scenes/$name.yaml
  sed -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    f:\).*/\1 $f/" \
      -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    xi:\).*/\1 $xi/" \
      "$root/assets/scenes/$scene.yaml" > "$yaml"
  if [ "$xi" = 0.0 ]; then
    sed -i -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cx:\).*/\1 609.5593/" \
           -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cy:\).*/\1 172.854/" "$yaml"
  fi
  "$calica" sim --scene "$yaml" --frames "$frames" --seed "$seed" --drift random-walk --out "$out/$name" --quiet
done
