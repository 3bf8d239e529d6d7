#!/usr/bin/env python3
"""Whole-process mutation fuzzing of the built calica binary.

Each run mutates one seed file (a KITTI calibration, calib_usm.json, a sweep,
an image, a model header, a scene YAML, a sequence's CSV / poses) and runs the
sub-command that reads it (`calica info FILE|SEQ`, `calica sim --scene`).
A run is a finding when
  - it dies on a signal or exits with anything but 0 or 2 (crash),
  - it outlives its timeout (hang),
  - it exits 2 with more than one stderr line, or exits 0 with any stderr,
  - a mutant that must be rejected (a rotation matrix zeroed, a key written
    twice) exits 0.
Usage: scripts/fuzz_process.py CALICA_BIN [RUNS] [SEED] [OUT_DIR]
Prints one line per finding and a summary; exit 1 when anything was found.
Python's standard library only (the machine has no PyPI).
"""
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KITTI = os.path.join(os.path.dirname(ROOT), "shared", "data", "kitti")

EXTREMES = [b"0", b"-1", b"1e9", b"-1e9", b"1e-9", b"nan", b"inf", b"1e400", b"-0", b"4294967296", b"", b"x"]


def mutate_bytes(data, rng):
    """Generic byte-level mutations: flips, cuts, splices, number swaps."""
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        kind = rng.randrange(6)
        if not data:
            data = bytearray(rng.randbytes(8))
        pos = rng.randrange(len(data))
        if kind == 0:
            data[pos] ^= 1 << rng.randrange(8)
        elif kind == 1:
            del data[pos:pos + rng.randint(1, 64)]
        elif kind == 2:
            data[pos:pos] = rng.randbytes(rng.randint(1, 16))
        elif kind == 3:
            data = data[:pos]
        elif kind == 4:
            src = rng.randrange(len(data))
            data[pos:pos] = data[src:src + rng.randint(1, 128)]
        else:
            nums = list(re.finditer(rb"-?\d+(\.\d+)?(e-?\d+)?", bytes(data)))
            if nums:
                m = rng.choice(nums)
                data[m.start():m.end()] = rng.choice(EXTREMES)
    return bytes(data)


def duplicate_line(text, rng, pattern):
    """Writes one `key: value` line (matching `pattern`) a second time."""
    lines = text.split(b"\n")
    idx = [i for i, l in enumerate(lines) if re.match(pattern, l)]
    if not idx:
        return None
    i = rng.choice(idx)
    lines.insert(i + 1, lines[i])
    return b"\n".join(lines)


def kitti_zero_rotation(text, rng):
    keys = [k for k in (b"R0_rect", b"Tr_velo_to_cam", b"R_rect_00", b"R") if re.search(rb"^" + k + rb":", text, re.M)]
    if not keys:
        return None
    key = rng.choice(keys)

    def zero(m):
        return m.group(1) + b" ".join(b"0" for _ in m.group(2).split())

    return re.sub(rb"^(" + key + rb":\s*)(.*)$", zero, text, count=1, flags=re.M)


def json_duplicate_member(text, rng):
    try:
        j = json.loads(text)
    except ValueError:
        return None
    key = rng.choice([k for k in j]) if isinstance(j, dict) and j else None
    if key is None:
        return None
    body = text.rstrip().rstrip(b"}")
    return body + b', "' + key.encode() + b'": ' + json.dumps(j[key]).encode() + b"}"


class Seed:
    def __init__(self, name, path, command, must_reject=None, timeout=20):
        self.name, self.path, self.command, self.timeout = name, path, command, timeout
        self.must_reject = must_reject or []  # (label, fn(bytes, rng) -> bytes or None)


def make_seeds(calica, work):
    seeds = []
    obj = os.path.join(KITTI, "object", "training")
    if os.path.isdir(obj):
        seeds.append(Seed("kitti-object-calib", os.path.join(obj, "calib", "000001.txt"), ["info", "{file}"],
                          [("zero-rotation", kitti_zero_rotation),
                           ("duplicate-key", lambda t, r: duplicate_line(t, r, rb"^[A-Za-z_0-9]+:"))]))
        seeds.append(Seed("kitti-bin", os.path.join(obj, "velodyne", "000001.bin"), ["info", "{file}"]))
        seeds.append(Seed("kitti-png", os.path.join(obj, "image_2", "000001.png"), ["info", "{file}"]))
    for drive_calib in ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt"):
        for root, _, files in os.walk(os.path.join(KITTI, "raw")):
            if drive_calib in files:
                seeds.append(Seed("kitti-raw-" + drive_calib[6:-4], os.path.join(root, drive_calib), ["info", "{file}"],
                                  [("zero-rotation", kitti_zero_rotation),
                                   ("duplicate-key", lambda t, r: duplicate_line(t, r, rb"^[A-Za-z_0-9]+:"))]))
                break
    seq = os.path.join(work, "seed-seq")
    subprocess.run([calica, "sim", "--scene", "city", "--frames", "2", "--out", seq, "--quiet"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seeds.append(Seed("calib-usm-json", os.path.join(seq, "calib_usm.json"), ["info", "{file}"],
                      [("duplicate-key", json_duplicate_member)]))
    for name in ("calibration_truth.csv", "poses.txt"):
        seeds.append(Seed("seq-" + name, os.path.join(seq, name), ["info", "{seq}"]))
    exr = sorted(os.listdir(os.path.join(seq, "depth_02", "data")))[0]
    seeds.append(Seed("depth-exr", os.path.join(seq, "depth_02", "data", exr), ["info", "{file}"]))
    model = os.path.join(ROOT, "assets", "models", "calica-s.safetensors")
    if os.path.exists(model):
        seeds.append(Seed("safetensors", model, ["info", "{file}"]))
    for scene in ("city", "highway", "tunnel-wall"):
        seeds.append(Seed("scene-" + scene, os.path.join(ROOT, "assets", "scenes", scene + ".yaml"),
                          ["sim", "--scene", "{file}", "--frames", "1", "--quiet", "--out", "{out}"],
                          [("duplicate-key", lambda t, r: duplicate_line(t, r, rb"^  [a-z_]+: "))], timeout=120))
    return seeds, seq


def main():
    calica = os.path.abspath(sys.argv[1])
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    rng = random.Random(int(sys.argv[3]) if len(sys.argv) > 3 else 1)
    out_dir = sys.argv[4] if len(sys.argv) > 4 else os.path.join(tempfile.gettempdir(), "calica-fuzz-process")
    os.makedirs(out_dir, exist_ok=True)
    work = tempfile.mkdtemp(prefix="calica-fuzz-process-")
    seeds, seq = make_seeds(calica, work)
    findings, counts, t0 = [], {}, time.time()
    for i in range(runs):
        seed = seeds[i % len(seeds)]
        data = open(seed.path, "rb").read()
        label, must_reject = "bytes", False
        if seed.must_reject and rng.random() < 0.3:
            label, fn = rng.choice(seed.must_reject)
            mutant = fn(data, rng)
            must_reject = mutant is not None
            if mutant is None:
                label, mutant = "bytes", mutate_bytes(data, rng)
        else:
            mutant = mutate_bytes(data, rng)
        # The mutant replaces the seed inside a copy of its folder layout.
        case = os.path.join(work, "case")
        shutil.rmtree(case, ignore_errors=True)
        if "{seq}" in seed.command:
            shutil.copytree(seq, case)
            target = os.path.join(case, os.path.basename(seed.path))
        else:
            os.makedirs(case)
            target = os.path.join(case, os.path.basename(seed.path))
        with open(target, "wb") as f:
            f.write(mutant)
        args = [a.replace("{file}", target).replace("{seq}", case).replace("{out}", os.path.join(case, "out"))
                for a in seed.command]
        try:
            p = subprocess.run([calica] + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=seed.timeout)
            rc, err = p.returncode, p.stderr.decode("utf-8", "replace")
        except subprocess.TimeoutExpired:
            rc, err = None, ""
        verdict = None
        if rc is None:
            verdict = "hang (> %d s)" % seed.timeout
        elif rc not in (0, 2):
            verdict = "crash (rc %d)" % rc
        elif rc == 2 and err.count("\n") != 1:
            verdict = "stderr of %d lines on rc 2" % err.count("\n")
        elif rc == 0 and err:
            verdict = "stderr on success"
        elif rc == 0 and must_reject:
            verdict = "accepted a %s mutant" % label
        key = (seed.name, rc)
        counts[key] = counts.get(key, 0) + 1
        if verdict:
            keep = os.path.join(out_dir, "%s-%04d%s" % (seed.name, i, os.path.splitext(target)[1]))
            shutil.copyfile(target, keep)
            findings.append(verdict)
            print("FINDING %s: %s %s -> %s | %s" % (seed.name, label, keep, verdict, err.strip()[:200]), flush=True)
    shutil.rmtree(work, ignore_errors=True)
    elapsed = time.time() - t0
    print("fuzz_process: %d runs in %.0f s (%.2f runs/s), %d findings" % (runs, elapsed, runs / elapsed, len(findings)))
    for (name, rc), n in sorted(counts.items(), key=lambda kv: (kv[0][0], str(kv[0][1]))):
        print("  %-28s rc %-4s %d" % (name, rc, n))
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
