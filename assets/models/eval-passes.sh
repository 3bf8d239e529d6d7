#!/usr/bin/env bash
# Multi-pass inference (`calica calibrate --passes K`), K = 1..5, read from one
# --passes 5 run per data set and protocol (each pass's errors are in
# RESULT.json's stage_errors.passes):
#   image     --inject-seed 7: the image re-sampled to a deviated truth (the paper's protocol)
#   believed  --inject-seed 7 --inject-into believed: image as recorded, believed theta off (the loop's)
# on the held-out sequences of make-eval-data.sh and on the KITTI evaluation
# frames of ../shared/data/kitti/SPLITS.md. Prints per protocol and data
# group one markdown table: no correction, then pass 1..5, means over the
# frames of rotation, translation, f, xi, field and overlay RMS, and the net
# time per pass.
# Usage: assets/models/eval-passes.sh CALICA_BIN MODEL OUT [DATA_EVAL_DIR] [KITTI_ROOT]
set -euo pipefail
bin=${1:?calica binary}; model=${2:?model .safetensors}; out=${3:?output folder}
data=${4:-data-eval}; kitti=${5:-../shared/data/kitti}
passes=5
for protocol in image believed; do
  mkdir -p "$out/$protocol/heldout" "$out/$protocol/kitti"
  extra=(); [ "$protocol" = believed ] && extra=(--inject-into believed)
  run() { "$bin" calibrate --model "$model" --inject-seed 7 "${extra[@]}" --passes $passes --threads 1 "$@" > /dev/null; }
  for seq in "$data"/*/; do
    seq=${seq%/}
    [ -f "$seq/calib_usm.json" ] || continue
    run --data "$seq" --out "$out/$protocol/heldout/$(basename "$seq").json"
  done
  if [ -d "$kitti/object/testing" ]; then
    run --data "$kitti/object/testing" --out "$out/$protocol/kitti/object-testing.json"
    run --data "$kitti/object/training" --frames 0:1 --out "$out/$protocol/kitti/object-training-000000.json"
    run --data "$kitti/object/training" --frames 6:7 --out "$out/$protocol/kitti/object-training-000006.json"
    run --data "$kitti/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync" --out "$out/$protocol/kitti/raw-drive-UNKNOWN.json"
  fi
done
python3 - "$out" "$passes" <<'PY'
import glob, json, os, sys
out, passes = sys.argv[1], int(sys.argv[2])
keys = [("rot_axis_mean_deg", "rot axis mean [deg]", 3), ("trans_axis_mean_m", "trans axis mean [m]", 3),
        ("f_err_px", "f [px]", 1), ("xi_err", "xi", 3), ("field_rms_px", "field RMS [px]", 1),
        ("overlay_rms_px", "overlay RMS [px]", 1)]
for protocol in ("image", "believed"):
    for group in ("heldout", "kitti"):
        files = sorted(glob.glob(os.path.join(out, protocol, group, "*.json")))
        if not files:
            continue
        rows = {k: [] for k in ["none"] + list(range(passes))}
        ms = []
        for f in files:
            d = json.load(open(f))
            ms.append((d["summary"]["ms_per_pass"], d["summary"]["frames"]))
            for fr in d["frames"]:
                se = fr.get("stage_errors")
                if not se:
                    continue
                rows["none"].append(se["none"])
                for k in range(passes):
                    rows[k].append(se["passes"][k])
        n = len(rows["none"])
        ms_mean = sum(m * w for m, w in ms) / sum(w for _, w in ms)
        print(f"\n{protocol}, {group} ({n} frames; net {ms_mean:.1f} ms per pass)\n")
        print("| | " + " | ".join(h for _, h, _ in keys) + " |")
        print("|---" * (len(keys) + 1) + "|")
        for k in ["none"] + list(range(passes)):
            label = "no correction" if k == "none" else f"K = {k + 1}"
            vals = [sum(e[key] for e in rows[k]) / n for key, _, _ in keys]
            print(f"| {label} | " + " | ".join(f"{v:.{p}f}" for v, (_, _, p) in zip(vals, keys)) + " |")
PY
