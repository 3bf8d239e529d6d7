#!/usr/bin/env bash
# Single-pass evaluation of a model as in MODEL_CARD.md: the held-out
# sequences written by make-eval-data.sh in three protocols, and the KITTI
# evaluation frames of ../shared/data/kitti/SPLITS.md in the paper's.
#   image     --inject-seed 7: a deviation per frame, the image re-sampled to it
#             (the paper's protocol)
#   believed  --inject-seed 7 --inject-into believed: image as recorded, the
#             believed theta off (the loop's case)
#   zero      no deviation (believed = truth)
# Prints one markdown table per protocol from each result's summary (means
# over the frames) and keeps the results under OUT.
# Usage: assets/models/eval-heldout.sh CALICA_BIN MODEL OUT [DATA_EVAL_DIR] [KITTI_ROOT]
set -euo pipefail
bin=${1:?calica binary}; model=${2:?model .safetensors}; out=${3:?output folder}
data=${4:-data-eval}; kitti=${5:-../shared/data/kitti}
mkdir -p "$out/image" "$out/believed" "$out/zero" "$out/kitti"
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
  k() { "$bin" calibrate --model "$model" --inject-seed 7 --threads 1 "$@" > /dev/null 2>&1; }
  k --data "$kitti/object/testing" --out "$out/kitti/object-testing.json"
  k --data "$kitti/object/training" --frames 0:1 --out "$out/kitti/object-training-000000.json"
  k --data "$kitti/object/training" --frames 6:7 --out "$out/kitti/object-training-000006.json"
  k --data "$kitti/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync" --out "$out/kitti/raw-drive-UNKNOWN.json"
fi
python3 - "$out" <<'PY'
import glob, json, math, os, sys

def rot(q):  # (w, x, y, z) -> 3x3
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]

def rotvec_deg(a, b):  # rotation vector of a * b^T, degrees
    m = [[sum(a[i][k] * b[j][k] for k in range(3)) for j in range(3)] for i in range(3)]
    angle = math.acos(max(-1.0, min(1.0, (m[0][0] + m[1][1] + m[2][2] - 1) / 2)))
    if angle < 1e-12:
        return [0.0, 0.0, 0.0]
    s = angle / (2 * math.sin(angle)) * 180 / math.pi
    return [s * (m[2][1] - m[1][2]), s * (m[0][2] - m[2][0]), s * (m[1][0] - m[0][1])]

for protocol in ("image", "believed", "zero", "kitti"):
    files = sorted(glob.glob(os.path.join(sys.argv[1], protocol, "*.json")))
    if not files:
        continue
    print(f"\n{protocol}\n\n| data | frames | rot axis mean [deg] | trans axis mean [m] | f [px] | xi "
          "| rotation bias [deg] | signed f [px] | signed xi |")
    print("|---|---|---|---|---|---|---|---|---|")
    for f in files:
        d = json.load(open(f))
        s, frames = d["summary"], [x for x in d["frames"] if x.get("truth")]
        # Bias: the norm of the mean signed rotation error (camera frame), and
        # the mean signed f and xi errors; a net without bias gives about 0.
        e = [rotvec_deg(rot(x["predicted"]["cam_from_lidar"]["q"]), rot(x["truth"]["cam_from_lidar"]["q"])) for x in frames]
        n = max(1, len(frames))
        bias = math.sqrt(sum((sum(v[i] for v in e) / n) ** 2 for i in range(3)))
        sf = sum(x["predicted"]["f"] - x["truth"]["f"] for x in frames) / n
        sxi = sum(x["predicted"]["xi"] - x["truth"]["xi"] for x in frames) / n
        print("| %s | %d | %.3f | %.4f | %.1f | %.3f | %.3f | %+.1f | %+.3f |" % (
              os.path.basename(f)[:-5], s["frames_with_truth"], s["rot_axis_mean_deg"], s["trans_axis_mean_m"],
              s["f_err_px"], s["xi_err"], bias, sf, sxi))
PY
