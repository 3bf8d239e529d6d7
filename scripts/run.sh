#!/usr/bin/env bash
# The README's main command: set up, then run `calica validate` on its
# embedded default (assets/suites/default.yaml with the shipped model
# assets/models/calica-s.safetensors): every scenario is rendered with the
# true, drifting calibration in the loop, tracked, scored and gated.
#   scripts/run.sh [OUT_DIR]      (default: calica-report/)
# Writes OUT_DIR/report.json and OUT_DIR/report.html; exits 0 when the gate
# passes, 1 when it fails, 2 on bad input.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-calica-report}
scripts/setup.sh build
exec build/app/calica validate --out "$out"
