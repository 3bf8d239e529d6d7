#!/usr/bin/env python3
"""Tables of single-pass results (calica calibrate RESULT.json) per protocol.

Usage: summarise-net.py OUT  (OUT/PROTOCOL/*.json, as eval-heldout.sh writes them)

Per file: the net's errors (means over the frames with truth) beside no correction
(stage_errors.none: the believed theta), rotation, translation, f, xi and the
image-space field / overlay RMS (docs/DESIGN.md), the rotation bias (norm of the
mean signed rotation error: a net without bias gives about 0), and the coverage of
the predicted 2-sigma intervals per group (confidence: f, xi, rotation and
translation per camera axis; 0.85-0.99 is issue 20's target), and what the
tracker's sigma gate makes of the frames: a frame whose predicted rotation sigma
exceeds the gate (TrackerOptions::max_sigma_rot_deg, 0.45 deg) is rejected and the
believed theta kept, so "gated" errors are the net's on accepted frames and no
correction's on rejected ones.
Files NAME-sSEED.json (the KITTI frames, one file per deviation seed) share a row;
a last row per protocol pools the frames of all files.
"""
import glob, json, math, os, re, sys

GATE_SIGMA_ROT_DEG = 0.45  # calica/tracker/tracker.h TrackerOptions::max_sigma_rot_deg

KEYS = ["rot_axis_mean_deg", "trans_axis_mean_m", "f_err_px", "xi_err", "field_rms_px", "overlay_rms_px"]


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


def frame_stats(x):
    p, t = x["predicted"], x["truth"]
    e = rotvec_deg(rot(p["cam_from_lidar"]["q"]), rot(t["cam_from_lidar"]["q"]))
    c = x.get("confidence")
    cov = None
    if c:
        dt = [abs(a - b) for a, b in zip(p["cam_from_lidar"]["t"], t["cam_from_lidar"]["t"])]
        # sigma_rot_deg is the RMS geodesic angle: sigma_rot_deg / sqrt(3) per
        # axis; sigma_trans_m is per axis. A Gaussian error with these sigmas
        # lies within 2 sigma per axis 95 % of the time.
        s_axis = c["sigma_rot_deg"] / math.sqrt(3.0)
        cov = {"f": abs(p["f"] - t["f"]) <= 2 * c["sigma_f_px"],
               "xi": abs(p["xi"] - t["xi"]) <= 2 * c["sigma_xi"],
               "rot": sum(abs(v) <= 2 * s_axis for v in e) / 3.0,
               "trans": sum(d <= 2 * c["sigma_trans_m"] for d in dt) / 3.0}
    return e, cov


def row(name, frames):
    n = len(frames)
    net = [sum(x["errors"][k] for x in frames) / n for k in KEYS]
    none = [sum(x["stage_errors"]["none"][k] for x in frames) / n for k in KEYS]
    stats = [frame_stats(x) for x in frames]
    bias = math.sqrt(sum((sum(s[0][i] for s in stats) / n) ** 2 for i in range(3)))
    covs = [s[1] for s in stats if s[1]]
    cov = " / ".join("%.2f" % (sum(c[g] for c in covs) / len(covs)) for g in ("f", "xi", "rot", "trans")) if covs else "-"
    fmt = lambda m: "%.3f | %.4f | %.1f | %.3f | %.1f | %.1f" % tuple(m)
    accepted = [x.get("confidence", {}).get("sigma_rot_deg", 0.0) <= GATE_SIGMA_ROT_DEG for x in frames]
    gated = [(x["errors"] if a else x["stage_errors"]["none"]) for x, a in zip(frames, accepted)]
    gate = "%d/%d | %.3f | %.4f | %.1f" % (sum(accepted), n, *[sum(g[k] for g in gated) / n for k in
                                                              ("rot_axis_mean_deg", "trans_axis_mean_m", "field_rms_px")])
    return "| %s | %d | %s | %s | %.3f | %s | %s |" % (name, n, fmt(net), fmt(none), bias, cov, gate)


out = sys.argv[1]
for protocol in sorted(os.listdir(out)):
    files = sorted(glob.glob(os.path.join(out, protocol, "*.json")))
    if not files:
        continue
    print(f"\n{protocol}\n")
    print("| data | frames | rot [deg] | trans [m] | f [px] | xi | field [px] | overlay [px] "
          "| none: rot | trans | f | xi | field | overlay | rot bias [deg] | 2-sigma coverage f / xi / rot / trans "
          "| gate: accepted | rot | trans | field |")
    print("|---" * 20 + "|")
    # Files NAME-sSEED.json (one per deviation seed) make one row NAME.
    groups = {}
    for f in files:
        name = re.sub(r"-s\d+$", "", os.path.basename(f)[:-5])
        groups.setdefault(name, []).extend(x for x in json.load(open(f))["frames"] if x.get("truth") and x.get("errors"))
    pooled = []
    for name, frames in groups.items():
        if frames:
            print(row(name, frames))
            pooled += frames
    if len(groups) > 1 and pooled:
        print(row("**all**", pooled))
