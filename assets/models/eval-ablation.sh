#!/usr/bin/env bash
# The evaluation half of train-ablation.sh (MODEL_CARD.md "Ablation"): from
# the run folders in OUT it writes OUT/tables.md with
#   table 1: the terminal validation losses of every experiment (the last
#            row of its metrics.csv) beside the paper's;
#   table 2: end to end (exp4-siamese) against the isolated pair
#            (isolated-intrinsic, then isolated-extrinsic: calibrate
#            --then-model), single pass, --inject-seed 7, per protocol
#            (image: the paper's; believed: the loop's) and data group
#            (held-out sequences; KITTI evaluation frames of SPLITS.md):
#            eps_pred [px] on a checkerboard recording of each held-out
#            sequence's lens (calica checkerboard --score; eps0 beside),
#            rotation, translation, f, xi, field and overlay RMS;
#   rerun:   the terminal losses of the experiment trained twice.
# Usage: assets/models/eval-ablation.sh CALICA_BINARY OUT [DATA_EVAL_DIR] [KITTI_ROOT]
# A result already in OUT/eval is kept (a stopped run resumes); remove
# OUT/eval to evaluate again.
set -euo pipefail
bin=$(realpath "${1:?calica binary}")
out=$(realpath "${2:?run folder of train-ablation.sh}")
data=${3:-data-eval}; kitti=${4:-../shared/data/kitti}
root=$(cd "$(dirname "$0")/../.." && pwd)
e2e=$out/exp4-siamese/exp4-siamese.safetensors
intr=$out/isolated-intrinsic/isolated-intrinsic.safetensors
extr=$out/isolated-extrinsic/isolated-extrinsic.safetensors
for m in "$e2e" "$intr" "$extr"; do [ -f "$m" ] || { echo "eval-ablation.sh: $m: missing (train first)" >&2; exit 2; }; done
ev=$out/eval
mkdir -p "$ev/boards"

# A checkerboard recording (the shipped checkerboard scene, 20 frames, seed
# 81) with the lens of sequence $1; echoes its folder.
board_for() {
  local lens name yaml
  lens=$(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(d['f'], d['xi'], d['cx'], d['cy'])" "$1/calib_usm.json")
  read -r f xi cx cy <<<"$lens"
  name=board-f$f-xi$xi
  yaml=$ev/boards/$name.yaml
  if [ ! -f "$ev/boards/$name/calibration_truth.csv" ]; then
    sed -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    f:\).*/\1 $f/" \
        -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    xi:\).*/\1 $xi/" \
        -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cx:\).*/\1 $cx/" \
        -e "/^  camera:/,/^  cam_from_lidar:/ s/^\(    cy:\).*/\1 $cy/" \
        "$root/assets/scenes/checkerboard.yaml" > "$yaml"
    "$bin" sim --scene "$yaml" --frames 20 --seed 81 --drift none --out "$ev/boards/$name" --quiet > /dev/null
  fi
  echo "$ev/boards/$name"
}

for protocol in image believed; do
  extra=(); [ "$protocol" = believed ] && extra=(--inject-into believed)
  for setup in e2e isolated; do
    dir=$ev/$protocol/$setup
    mkdir -p "$dir/heldout" "$dir/kitti"
    models=(--model "$e2e"); [ "$setup" = isolated ] && models=(--model "$intr" --then-model "$extr")
    # run RESULT.json ARGS...: calibrate unless the result exists.
    run() {
      local result=$1; shift
      [ -f "$result" ] || "$bin" calibrate "${models[@]}" --inject-seed 7 "${extra[@]}" --threads 2 "$@" --out "$result" > /dev/null
    }
    for seq in "$data"/*/; do
      seq=${seq%/}
      [ -f "$seq/calib_usm.json" ] || continue
      name=$(basename "$seq")
      run "$dir/heldout/$name.json" --data "$seq"
      [ -f "$dir/heldout/$name.board.json" ] ||
        "$bin" checkerboard --data "$(board_for "$seq")" --score "$dir/heldout/$name.json" \
          --out "$dir/heldout/$name.board.json" > /dev/null
    done
    if [ -d "$kitti/object/testing" ]; then
      run "$dir/kitti/object-testing.json" --data "$kitti/object/testing"
      run "$dir/kitti/object-training-000000.json" --data "$kitti/object/training" --frames 0:1
      run "$dir/kitti/object-training-000006.json" --data "$kitti/object/training" --frames 6:7
      run "$dir/kitti/raw-drive-UNKNOWN.json" --data "$kitti/raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync"
    fi
  done
done

python3 - "$out" > "$out/tables.md" <<'PY'
import csv, glob, json, math, os, sys
out = sys.argv[1]
ev = os.path.join(out, "eval")
exps = [("exp1-rgb-frozen", "I", "no", "yes", "no"), ("exp2-depth-frozen", "II", "yes", "no", "no"),
        ("exp3-two-trunks", "III", "yes", "yes", "no"), ("exp4-siamese", "IV", "yes", "yes", "yes"),
        ("isolated-intrinsic", "DSNet-like", "yes", "yes", "yes"), ("isolated-extrinsic", "LCCNet-like", "yes", "yes", "no")]
paper = {"I": ["-", "-", "6.658e-4", "0.0014"], "II": ["11.41", "0.070", "-", "-"],
         "III": ["11.41", "0.068", "6.054e-4", "0.0010"], "IV": ["11.02", "0.067", "4.758e-4", "0.0010"]}
terms = ["val_lf", "val_lxi", "val_lq", "val_lt"]

def last_row(run):
    rows = list(csv.DictReader(open(os.path.join(run, "metrics.csv"))))
    return rows[-1] if rows else None

def seconds(run):
    p = os.path.join(run, "done")
    return int(open(p).read()) if os.path.exists(p) else None

print("## Table 1: terminal validation losses\n")
print("Smooth-L1 (f: the scale s, xi: dxi / 0.48, t: / 0.2 m; beta 0.1) and the mean geodesic angle / 2 deg (R), "
      "label-range units, over 512 validation labels; the paper's in its own units beside.\n")
print("| Exp. | config | RGB trained | depth trained | Siamese | f-loss | xi-loss | R-loss | t-loss | val rot [deg] | val trans [m] | val f [px] | val xi | steps | time [s] | paper f / xi / R / t |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name, exp, rgb, dep, sia in exps:
    run = os.path.join(out, name)
    if not os.path.exists(os.path.join(run, "run", "metrics.csv")):
        continue
    r = last_row(os.path.join(run, "run"))
    if r is None:
        continue
    intr, extr = name != "isolated-extrinsic", name != "isolated-intrinsic"
    vals = [r[t] if (intr if t in ("val_lf", "val_lxi") else extr) else None for t in terms]
    cells = [f"{float(v):.4f}" if v is not None else "-" for v in vals]
    print(f"| {exp} | {name} | {rgb} | {dep} | {sia} | " + " | ".join(cells) +
          f" | {float(r['val_rot_axis_mean_deg']):.3f} | {float(r['val_trans_axis_mean_m']):.4f} | {float(r['val_f_err_px']):.1f} | {float(r['val_xi_err']):.4f}"
          f" | {r['step']} | {seconds(run)} | {' / '.join(paper.get(exp, ['-'] * 4))} |")

reruns = sorted(glob.glob(os.path.join(out, "rerun-*")))
for rr in reruns:
    name = os.path.basename(rr)[len("rerun-"):]
    if seconds(rr) is None or seconds(os.path.join(out, name)) is None:
        continue  # compared once both runs have finished
    a, b = last_row(os.path.join(out, name, "run")), last_row(os.path.join(rr, "run"))
    if a is None or b is None:
        continue
    print(f"\n**Rerun of {name}** (same config, data and seed, from scratch): terminal losses first / second run")
    print("\n| term | first | second | relative difference |\n|---|---|---|---|")
    for t in ["val_loss"] + terms:
        x, y = float(a[t]), float(b[t])
        print(f"| {t} | {x:.6f} | {y:.6f} | {abs(y - x) / max(abs(x), 1e-12) * 100:.3f} % |")

keys = [("rot_axis_mean_deg", "rot [deg]", 3), ("trans_axis_mean_m", "trans [m]", 4), ("f_err_px", "f [px]", 1),
        ("xi_err", "xi", 3), ("field_rms_px", "field RMS [px]", 1), ("overlay_rms_px", "overlay RMS [px]", 1)]

def rows_of(files, pick):
    vals = []
    for f in files:
        for fr in json.load(open(f))["frames"]:
            se = fr.get("stage_errors")
            if se:
                vals.append(pick(se))
    return vals

def mean(es, k):
    v = [e[k] for e in es if e.get(k) is not None and e[k] >= 0]
    return sum(v) / len(v) if v else float("nan")

def eps(board_files, key):
    v = [json.load(open(f))["scored"][key] for f in board_files]
    v = [x for x in v if x >= 0]
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")

def eps0(board_files):
    v = [json.load(open(f))["eps0_px"] for f in board_files]
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")

print("\n## Table 2: end to end against the isolated pair (single pass, --inject-seed 7)\n")
print("eps_pred: RMSE of the checkerboard corners of a recording with each held-out sequence's lens, reprojected "
      "with the predicted intrinsics (`calica checkerboard --score`), pooled over frames; eps0 is the baseline's own.\n")
for protocol in ("image", "believed"):
    for group in ("heldout", "kitti"):
        e2e = sorted(glob.glob(os.path.join(ev, protocol, "e2e", group, "*.json")))
        e2e = [f for f in e2e if not f.endswith(".board.json")]
        iso = [f.replace("/e2e/", "/isolated/") for f in e2e]
        if not e2e:
            continue
        n = len(rows_of(e2e, lambda s: s))
        title = {"image": "paper protocol (image re-sampled to the injected truth)",
                 "believed": "loop protocol (believed theta off, image as recorded)"}[protocol]
        print(f"\n{title}, {'held-out sequences' if group == 'heldout' else 'KITTI evaluation frames'} ({n} frames)\n")
        print("| | eps_pred [px] | " + " | ".join(h for _, h, _ in keys) + " |")
        print("|---" * (len(keys) + 2) + "|")
        b_e2e = [f[:-5] + ".board.json" for f in e2e]
        b_iso = [f[:-5] + ".board.json" for f in iso]
        have_b = all(os.path.exists(f) for f in b_e2e + b_iso)
        table = [("no correction", rows_of(e2e, lambda s: s["none"]), eps(b_e2e, "eps_believed_px") if have_b else None),
                 ("end to end (Exp IV)", rows_of(e2e, lambda s: s["net"]), eps(b_e2e, "eps_pred_px") if have_b else None),
                 # The chain's f and xi are the intrinsic net's (the extrinsic net predicts none).
                 ("isolated: intrinsic net alone", rows_of(iso, lambda s: s["passes"][0]), eps(b_iso, "eps_pred_px") if have_b else None),
                 ("isolated: intrinsic -> extrinsic", rows_of(iso, lambda s: s["net"]), eps(b_iso, "eps_pred_px") if have_b else None)]
        for label, es, e in table:
            ecell = f"{e:.3f}" if e is not None else "-"
            print(f"| {label} | {ecell} | " + " | ".join(f"{mean(es, k):.{p}f}" for k, _, p in keys) + " |")
        if have_b:
            print(f"\neps0 (the checkerboard baseline's own RMSE, pooled over the recordings): {eps0(b_e2e):.3f} px; "
                  f"eps_pred of the true intrinsics (the floor at the baseline's poses): {eps(b_e2e, 'eps_truth_px'):.3f} px")
print("\nKITTI has no checkerboard recording here (eps_pred: -). The paper (KITTI, single pass): intrinsic reprojection 0.021 px (ours) vs 0.024 px (DSNet), baseline 0.018 px; "
      "rotation 0.154 vs 0.204 deg (LCCNet); translation 0.060 vs 0.082 m.")
PY
echo "eval-ablation.sh: tables in $out/tables.md"
