#!/usr/bin/env bash
# Geometric refinement (calica calibrate --refine) against the net alone and
# no correction, in the loop protocol (believed theta off, image as
# recorded), on the held-out sequences of make-eval-data.sh (plus any other
# calica sequence under DATA_EVAL_DIR, e.g. highway and tunnel-wall) and on
# the KITTI evaluation frames of ../shared/data/kitti/SPLITS.md.
#   seq-net     --model MODEL --refine --window 10, deviation drawn per window
#               within the full label ranges (--inject-seed 7)
#   seq-none    the same from the believed theta alone (--model none)
#   kitti-q     KITTI frames, one frame a window, a quarter of the label ranges
#   kitti-zero  KITTI frames, believed = KITTI's calibration (no deviation)
# Each result's summary holds the means per stage (none = believed, net,
# refined); one markdown table per protocol is printed.
# Usage: assets/models/eval-refine.sh CALICA_BIN MODEL OUT [DATA_EVAL_DIR] [KITTI_ROOT]
set -euo pipefail
bin=${1:?calica binary}; model=${2:?model .safetensors}; out=${3:?output folder}
data=${4:-data-eval}; kitti=${5:-../shared/data/kitti}
mkdir -p "$out/seq-net" "$out/seq-none" "$out/kitti-q" "$out/kitti-zero"
for seq in "$data"/*/; do
  seq=${seq%/}
  [ -f "$seq/calib_usm.json" ] || continue
  name=$(basename "$seq")
  "$bin" calibrate --model "$model" --data "$seq" --inject-seed 7 --inject-into believed --refine --window 10 \
    --threads 2 --out "$out/seq-net/$name.json" > /dev/null 2>&1
  "$bin" calibrate --model none --data "$seq" --inject-seed 7 --inject-into believed --refine --window 10 \
    --threads 2 --out "$out/seq-none/$name.json" > /dev/null 2>&1
done
if [ -d "$kitti/object/testing" ]; then
  k() { local o=$1; shift; "$bin" calibrate --model "$model" --refine --window 1 --threads 2 "$@" --out "$o" > /dev/null 2>&1; }
  for p in q zero; do
    extra=(); [ $p = q ] && extra=(--inject-seed 7 --inject-into believed --inject-scale 0.25)
    k "$out/kitti-$p/object-testing.json" --data "$kitti/object/testing" "${extra[@]}"
    k "$out/kitti-$p/object-training-000000.json" --data "$kitti/object/training" --frames 0:1 "${extra[@]}"
    k "$out/kitti-$p/object-training-000006.json" --data "$kitti/object/training" --frames 6:7 "${extra[@]}"
    k "$out/kitti-$p/raw-drive-UNKNOWN.json" --data "$kitti/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync" "${extra[@]}"
  done
fi
python3 - "$out" <<'PY'
import glob, json, os, sys
keys = ["rot_axis_mean_deg", "trans_axis_mean_m", "f_err_px", "xi_err", "field_rms_px", "overlay_rms_px"]
for protocol in ("seq-net", "seq-none", "kitti-q", "kitti-zero"):
    files = sorted(glob.glob(os.path.join(sys.argv[1], protocol, "*.json")))
    if not files:
        continue
    print(f"\n{protocol}\n\n| data | frames | stage | rot axis mean [deg] | trans axis mean [m] | f [px] | xi | field RMS [px] | overlay RMS [px] | refine status |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for f in files:
        d = json.load(open(f))
        frames = [x for x in d["frames"] if x.get("stage_errors")]
        if not frames:
            continue
        statuses = {}
        for x in frames:
            s = x.get("refine", {}).get("status", "-")
            statuses[s] = statuses.get(s, 0) + 1
        for stage in ("none", "net", "refined"):
            rows = [x["stage_errors"][stage] for x in frames if stage in x["stage_errors"]]
            if not rows:
                continue
            m = [sum(r[k] for r in rows) / len(rows) for k in keys]
            st = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) if stage == "refined" else ""
            print(f"| {os.path.basename(f)[:-5]} | {len(rows)} | {stage} | {m[0]:.3f} | {m[1]:.3f} | {m[2]:.1f} | {m[3]:.3f} | {m[4]:.1f} | {m[5]:.1f} | {st} |")
PY
