#!/usr/bin/env bash
# Zero-deviation bias of a model (MODEL_CARD.md, "Known flaw"): single passes
# with believed = truth on the held-out sequences written by make-eval-data.sh,
# and per sequence the mean SIGNED f and xi errors (a net with no bias gives
# about 0) beside the rotation and translation errors.
# Usage: assets/models/zero-deviation-bias.sh CALICA_BIN MODEL [DATA_EVAL_DIR]
set -euo pipefail
bin=${1:?calica binary}; model=${2:?model .safetensors}; data=${3:-data-eval}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for seq in "$data"/*/; do
  seq=${seq%/}
  [ -f "$seq/calib_usm.json" ] || continue
  "$bin" calibrate --model "$model" --data "$seq" --threads 1 --out "$out/$(basename "$seq").json" > /dev/null 2>&1
done
python3 - "$out" <<'PY'
import glob, json, os, sys
print("| sequence | signed f error [px] | signed xi error | rot [deg] | trans [m] |")
print("|---|---|---|---|---|")
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    fr = json.load(open(f))["frames"]
    n = len(fr)
    mean = lambda g: sum(g(x) for x in fr) / n
    print("| %s | %+.1f | %+.3f | %.3f | %.3f |" % (
        os.path.basename(f)[:-5], mean(lambda x: x["predicted"]["f"] - x["truth"]["f"]),
        mean(lambda x: x["predicted"]["xi"] - x["truth"]["xi"]),
        mean(lambda x: x["errors"]["rot_axis_mean_deg"]), mean(lambda x: x["errors"]["trans_axis_mean_m"])))
PY
