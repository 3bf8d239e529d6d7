#!/usr/bin/env bash
# The README's main command, until `calica validate` exists (issue 6): set up,
# render the default city with a drifting calibration (thermal + a shock),
# summarise it, and calibrate the checkerboard baseline.
#   scripts/run.sh [OUT_DIR]      (default: out/)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out}
scripts/setup.sh build
mkdir -p "$out"
rm -rf "$out/city" "$out/checkerboard"
build/app/calica sim --scene city --frames 50 --seed 1 --drift thermal+shock --out "$out/city"
build/app/calica info "$out/city"
build/app/calica sim --scene checkerboard --frames 10 --seed 1 --spp 4 --out "$out/checkerboard"
build/app/calica checkerboard --data "$out/checkerboard" --out "$out/checkerboard/calib_checkerboard.json"
