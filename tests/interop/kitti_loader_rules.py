#!/usr/bin/env python3
"""Check a KITTI folder, file by file, against the rules that common KITTI loaders apply.

Stdlib only (no numpy, no PIL, no pykitti). Usage:

  kitti_loader_rules.py raw BASEDIR DATE DRIVE [--allow-missing KIND[,KIND...]]
  kitti_loader_rules.py odometry BASEDIR SEQUENCE [--calib-keys object] [--allow-missing ...]

Prints one `FAIL <file>: <rule>` line per broken rule, `SKIP <file>: ...` for an absent file
that --allow-missing permits, and finally `OK <n> files checked` (exit 0) or
`FAILED <k> of <n>` (exit 1). Bad arguments exit 2.

Layouts (as pykitti opens them):
  raw:      BASEDIR/DATE/calib_{cam_to_cam,velo_to_cam,imu_to_velo}.txt and the drive folder
            BASEDIR/DATE/DATE_drive_DRIVE_sync/{image_00..03,velodyne_points,oxts}/data/*.
            DRIVE is 4 digits, or the literal UNKNOWN (the shipped real sample is named
            2011_09_26_drive_UNKNOWN_sync). CalibNet/LCCNet-style loaders read the same two
            date-level files plus image_02/data/*.png and velodyne_points/data/*.bin.
  odometry: BASEDIR/sequences/SEQ/{calib.txt,times.txt,image_0..3/*.png,velodyne/*.bin} and
            BASEDIR/poses/SEQ.txt (required for SEQ < 11, the sequences KITTI gives poses for).
  --calib-keys object: the KITTI object benchmark folder BASEDIR/SEQUENCE (e.g. SEQUENCE =
            training) with image_2/, velodyne/ and calib/NNNNNN.txt. Each calib/NNNNNN.txt is the
            per-frame version of odometry calib.txt: P0..P3 are the same, Tr_velo_to_cam plays the
            part of Tr, and R0_rect (= raw R_rect_00) and Tr_imu_to_velo are added. No times.txt
            or poses. Object frames come from many drives, so stems need not be consecutive and
            image sizes may differ between frames (each frame's principal point must lie in its
            image). Blank lines are allowed in these files (the shipped files end with one;
            object-benchmark loaders skip them; pykitti's read_calib_file would raise, see
            pykitti issue #40, but pykitti does not read object calib files).

--allow-missing kinds: timestamps (image_0X/timestamps.txt, velodyne_points/timestamps*.txt,
oxts/timestamps.txt, odometry times.txt), oxts (the oxts/ folder), imu_calib
(calib_imu_to_velo.txt), poses (poses/SEQ.txt). Files that are present are always checked.

Rules and where they come from (pykitti = utiasSTARS/pykitti; devkit = raw_data_devkit_readme.txt):
  calib parse   pykitti/utils.py read_calib_file: `key: values` split at the first ':' (else the
                first ' '); a line with neither (e.g. blank) raises; values that do not all
                parse as float are dropped (calib_time); keys are looked up verbatim.
  calib keys    pykitti/raw.py _load_calib*: P_rect_00..03 (12), R_rect_00..03 (9), R (9) and
                T (3) of calib_velo_to_cam and calib_imu_to_velo; devkit: S_xx 2, K_xx 9, D_xx 5,
                R_xx 9, T_xx 3, S_rect_xx 2. pykitti/odometry.py _load_calib: P0..P3 (12), Tr (12).
                Rotations orthonormal to 1e-4, det +1. P: fx, fy > 0 (pykitti divides by fx),
                third row 0 0 1 (pykitti takes K = P[:3,:3]).
  images        pykitti raw/odometry _get_file_lists: sorted glob of *.png; cam0/1 opened as 'L',
                cam2/3 as 'RGB'. PNG signature, chunk CRCs, IHDR 8-bit, colour type 2 (grey 0 also
                allowed for cameras 0/1), IDAT inflates to the IHDR size; one size per camera,
                equal to S_rect_0X when calib_cam_to_cam has it.
  velodyne      pykitti/utils.py load_velo_scan: float32 reshaped to (-1, 4) -> size a positive
                multiple of 16; devkit x,y,z,reflectance -> all finite, reflectance in [0, 1].
  stems         files are indexed by position in the sorted glob, so: raw 10 digits, odometry 6
                digits, consecutive from the first, the same stems in every image/velodyne/oxts
                folder (CalibNet/LCCNet pair image_02 and velodyne files by stem).
  timestamps    pykitti/raw.py _load_timestamps: strptime(line[:-4], '%Y-%m-%d %H:%M:%S.%f'), so
                every line `YYYY-MM-DD HH:MM:SS.fffffffff` ending in a newline; devkit: one line
                per data file, non-decreasing; velodyne start <= timestamp <= end.
  oxts          pykitti/utils.py load_oxts_packets_and_poses: one packet per line, 30 fields,
                last 5 via int(); devkit: one record per file, 30 values, last 5 integers,
                lat/lon in range, roll/yaw in [-pi, pi], pitch in [-pi/2, pi/2];
                dataformat.txt with 30 lines.
  odometry      pykitti/odometry.py: times.txt float(line) per line (one per image,
                non-decreasing); poses np.fromstring(line).reshape(3, 4): 12 floats per line,
                one line per image, rotation part orthonormal.
"""

import argparse
import array
import datetime
import math
import os
import re
import struct
import sys
import zlib

KINDS = ('timestamps', 'oxts', 'imu_calib', 'poses')
TS_RE = re.compile(r'^\d{4}-\d{2}-\d{2} \d{2}:\d{2}:\d{2}\.\d{9}$')
INT_RE = re.compile(r'^[+-]?\d+$')
PNG_SIG = b'\x89PNG\r\n\x1a\n'
CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
ROT_TOL = 1e-4
ANG_TOL = 1e-6


def short(items, n=5):
    items = list(items)
    more = ' ... (%d in all)' % len(items) if len(items) > n else ''
    return ', '.join(str(i) for i in items[:n]) + more


class Report:
    """Collects checked files and failures; prints FAIL/SKIP lines as they come."""

    def __init__(self):
        self.checked, self.failed = set(), set()

    def see(self, path):
        self.checked.add(path)

    def fail(self, path, rule):
        self.checked.add(path)
        self.failed.add(path)
        print('FAIL %s: %s' % (path, rule))

    def present(self, path, kind, allowed, why):
        """True if path exists; else SKIP (kind allowed) or FAIL (required)."""
        if os.path.exists(path):
            return True
        if kind in allowed:
            print('SKIP %s: absent, allowed by --allow-missing %s' % (path, kind))
        else:
            self.fail(path, 'required file missing (%s)' % why)
        return False

    def finish(self):
        if self.failed:
            print('FAILED %d of %d' % (len(self.failed), len(self.checked)))
            return 1
        print('OK %d files checked' % len(self.checked))
        return 0


def read_lines(rep, path):
    """Text lines as pykitti reads them (open(path, 'r').readlines()); None on failure."""
    rep.see(path)
    try:
        with open(path, 'r') as f:
            return f.readlines()
    except (OSError, UnicodeDecodeError) as e:
        rep.fail(path, 'cannot be read as text (%s)' % e)
        return None


def read_bytes(rep, path):
    """The file's bytes; None (and a failure) when it cannot be read."""
    rep.see(path)
    try:
        with open(path, 'rb') as f:
            return f.read()
    except OSError as e:
        rep.fail(path, 'cannot be read (%s)' % e)
        return None


def list_data(folder, ext):
    """[(stem, path)] of folder/*ext, sorted, as glob.glob sees it (no dot-files)."""
    if not os.path.isdir(folder):
        return []
    names = sorted(n for n in os.listdir(folder) if n.endswith(ext) and not n.startswith('.'))
    return [(n[:-len(ext)], os.path.join(folder, n)) for n in names]


# ---------------------------------------------------------------- calibration

def read_calib(rep, path, allow_blank=False):
    """{key: [floats]} parsed as pykitti read_calib_file does, plus the dropped keys."""
    lines = read_lines(rep, path)
    if lines is None:
        return None, set()
    data, dropped = {}, set()
    for no, line in enumerate(lines, 1):
        if ':' in line:
            key, value = line.split(':', 1)
        elif ' ' in line:
            key, value = line.split(' ', 1)
        else:
            if not (allow_blank and not line.strip()):
                rep.fail(path, 'line %d has neither ":" nor " " (blank?); pykitti read_calib_file '
                               'raises ValueError on it' % no)
            continue
        if not key.strip():
            continue
        if key != key.strip():
            rep.fail(path, 'line %d: key %r has surrounding whitespace; loaders look keys up '
                           'verbatim' % (no, key))
        try:
            vals = [float(x) for x in value.split()]
        except ValueError:
            dropped.add(key)        # non-numeric (calib_time): pykitti skips it
            continue
        if key in data:
            rep.fail(path, 'line %d: key %s defined twice (pykitti keeps the last)' % (no, key))
        data[key] = vals
    return data, dropped


def get_key(rep, path, calib, key, count, required=True):
    data, dropped = calib
    if key not in data:
        if key in dropped:
            rep.fail(path, '%s has non-numeric values (read_calib_file drops it)' % key)
        elif required:
            rep.fail(path, 'required key %s missing (loader raises KeyError)' % key)
        return None
    vals = data[key]
    if len(vals) != count:
        rep.fail(path, '%s has %d values, needs %d' % (key, len(vals), count))
        return None
    if not all(math.isfinite(v) for v in vals):
        rep.fail(path, '%s has non-finite values' % key)
        return None
    return vals


def check_rotation(rep, path, name, r):
    """r: 9 values row-major. Orthonormal to ROT_TOL with det +1."""
    m = [r[0:3], r[3:6], r[6:9]]
    err = max(abs(sum(m[i][k] * m[j][k] for k in range(3)) - (i == j))
              for i in range(3) for j in range(3))
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
           - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    if err > ROT_TOL or abs(det - 1.0) > ROT_TOL:
        rep.fail(path, '%s is not a rotation (max|RR^T-I| = %.2e, det = %.6f)' % (name, err, det))


def rot_of_3x4(t):
    return t[0:3] + t[4:7] + t[8:11]


def check_projection(rep, path, name, p):
    if not (p[0] > 0 and p[5] > 0):
        rep.fail(path, '%s: fx, fy must be > 0 (pykitti divides by fx)' % name)
    if max(abs(p[8]), abs(p[9]), abs(p[10] - 1.0)) > 1e-6:
        rep.fail(path, '%s: third row must be [0 0 1 t] (K = P[:3,:3])' % name)


def check_cam_to_cam(rep, path):
    """Returns {camera index: (w, h)} from S_rect_0X."""
    calib = read_calib(rep, path)
    sizes = {}
    if calib[0] is None:
        return sizes
    for c in range(4):
        p = get_key(rep, path, calib, 'P_rect_0%d' % c, 12)
        if p:
            check_projection(rep, path, 'P_rect_0%d' % c, p)
        for key, required in (('R_rect_0%d' % c, True), ('R_0%d' % c, False)):
            r = get_key(rep, path, calib, key, 9, required)
            if r:
                check_rotation(rep, path, key, r)
        for key, n in (('S_0%d', 2), ('K_0%d', 9), ('D_0%d', 5), ('T_0%d', 3)):
            get_key(rep, path, calib, key % c, n, required=False)
        s = get_key(rep, path, calib, 'S_rect_0%d' % c, 2, required=False)
        if s:
            if all(v > 0 and v == int(v) for v in s):
                sizes[c] = (int(s[0]), int(s[1]))
            else:
                rep.fail(path, 'S_rect_0%d must be two positive integers' % c)
    get_key(rep, path, calib, 'corner_dist', 1, required=False)
    return sizes


def check_rigid(rep, path, extra=()):
    """calib_velo_to_cam.txt / calib_imu_to_velo.txt: R (9), T (3)."""
    calib = read_calib(rep, path)
    if calib[0] is None:
        return
    r = get_key(rep, path, calib, 'R', 9)
    if r:
        check_rotation(rep, path, 'R', r)
    get_key(rep, path, calib, 'T', 3)
    for key, n in extra:
        get_key(rep, path, calib, key, n, required=False)


def check_frame_calib(rep, path, object_keys):
    """Odometry calib.txt (P0..P3, Tr) or object calib/NNNNNN.txt. Returns {cam: P} or {}."""
    calib = read_calib(rep, path, allow_blank=object_keys)
    if calib[0] is None:
        return {}
    ps = {}
    for c in range(4):
        p = get_key(rep, path, calib, 'P%d' % c, 12)
        if p:
            check_projection(rep, path, 'P%d' % c, p)
            ps[c] = p
    trs = [('Tr_velo_to_cam', True), ('Tr_imu_to_velo', False)] if object_keys else [('Tr', True)]
    for key, required in trs:
        t = get_key(rep, path, calib, key, 12, required)
        if t:
            check_rotation(rep, path, 'rotation of ' + key, rot_of_3x4(t))
    if object_keys:
        r = get_key(rep, path, calib, 'R0_rect', 9)
        if r:
            check_rotation(rep, path, 'R0_rect', r)
    return ps


# ---------------------------------------------------------------- sensor data

def check_png(rep, path, grey_ok):
    """Returns (w, h) from IHDR, or None."""
    data = read_bytes(rep, path)
    if data is None:
        return None
    if data[:8] != PNG_SIG:
        rep.fail(path, 'no PNG signature')
        return None
    pos, ihdr, idat, ended, broken = 8, None, [], False, False
    while pos + 8 <= len(data) and not (ended or broken):
        length, ctype = struct.unpack('>I4s', data[pos:pos + 8])
        body, crc = data[pos + 8:pos + 8 + length], data[pos + 8 + length:pos + 12 + length]
        if len(body) != length or len(crc) != 4:
            rep.fail(path, 'truncated inside chunk %r' % ctype)
            broken = True
            continue
        if zlib.crc32(ctype + body) & 0xffffffff != struct.unpack('>I', crc)[0]:
            rep.fail(path, 'CRC mismatch in chunk %r' % ctype)
            broken = True
            continue
        if ihdr is None and ctype != b'IHDR':
            rep.fail(path, 'first chunk is %r, not IHDR' % ctype)
            return None
        if ctype == b'IHDR':
            ihdr = struct.unpack('>IIBBBBB', body)
        idat += [body] if ctype == b'IDAT' else []
        ended = ctype == b'IEND'
        pos += 12 + length
    if ihdr is None:
        rep.fail(path, 'no IHDR chunk')
        return None
    w, h, depth, colour, _, _, interlace = ihdr
    if depth != 8:
        rep.fail(path, 'bit depth %d, needs 8' % depth)
    if colour not in ((0, 2) if grey_ok else (2,)):
        rep.fail(path, 'colour type %d, needs %s' % (colour, '0 or 2' if grey_ok else '2 (RGB)'))
    if not ended and not broken:
        rep.fail(path, 'no IEND chunk (file truncated?)')
    elif not broken and interlace == 0 and depth == 8 and colour in CHANNELS:
        try:
            size = len(zlib.decompress(b''.join(idat)))
            if size != h * (1 + w * CHANNELS[colour]):
                rep.fail(path, 'IDAT inflates to %d bytes, IHDR %dx%d needs %d'
                         % (size, w, h, h * (1 + w * CHANNELS[colour])))
        except zlib.error as e:
            rep.fail(path, 'IDAT does not inflate (%s)' % e)
    return (w, h)


def check_camera(rep, folder, files, grey_ok, expect=None, same_size=True, ps=None):
    """files: [(stem, path)]. expect: (w, h) from S_rect; ps: {stem: P} for principal point."""
    first = None
    for stem, path in files:
        size = check_png(rep, path, grey_ok)
        if size is None:
            continue
        if expect and size != expect:
            rep.fail(path, 'size %dx%d differs from S_rect %dx%d' % (size + expect))
        if same_size and first and size != first[1]:
            rep.fail(path, 'size %dx%d differs from %s (%dx%d)' % (size + (first[0],) + first[1]))
        first = first or (os.path.basename(path), size)
        p = (ps or {}).get(stem)
        if p and not (0 < p[2] < size[0] and 0 < p[6] < size[1]):
            rep.fail(path, 'principal point (%.1f, %.1f) of its P lies outside %dx%d'
                     % (p[2], p[6], size[0], size[1]))


def check_velo(rep, path):
    data = read_bytes(rep, path)
    if data is None:
        return
    size = len(data)
    if size <= 0 or size % 16:
        rep.fail(path, 'size %d bytes is not a positive multiple of 16 (load_velo_scan reshapes '
                       'float32 to (-1, 4))' % size)
        return
    pts = array.array('f')
    pts.frombytes(data)
    if sys.byteorder != 'little':
        pts.byteswap()
    bad = [i // 4 for i, v in enumerate(pts) if not math.isfinite(v)]
    if bad:
        rep.fail(path, '%d non-finite values, points %s' % (len(bad), short(sorted(set(bad)))))
        return
    refl = pts[3::4]
    if min(refl) < 0.0 or max(refl) > 1.0:
        rep.fail(path, 'reflectance outside [0, 1] (min %g, max %g)' % (min(refl), max(refl)))


def check_stems(rep, folder, files, digits, consecutive, ref=None):
    """Stem format, consecutiveness, and equality with ref = (ref_folder, ref_stems)."""
    stems = [s for s, _ in files]
    bad = [s for s in stems if not re.match(r'^\d{%d}$' % digits, s)]
    if bad:
        rep.fail(folder, 'stems not %d digits: %s' % (digits, short(bad)))
    elif consecutive and stems:
        gaps = [s for i, s in enumerate(stems) if int(s) != int(stems[0]) + i]
        if gaps:
            rep.fail(folder, 'stems not consecutive from %s (pykitti indexes by sorted position); '
                             'first break at %s' % (stems[0], gaps[0]))
    if ref is not None and set(stems) != set(ref[1]):
        missing, extra = sorted(set(ref[1]) - set(stems)), sorted(set(stems) - set(ref[1]))
        rep.fail(folder, 'stems differ from %s: missing [%s] extra [%s]'
                 % (ref[0], short(missing), short(extra)))


def check_timestamps(rep, path, count):
    """Devkit timestamps file parsed as pykitti raw._load_timestamps. Returns the lines or None."""
    lines = read_lines(rep, path)
    if lines is None:
        return None
    bad, order = [], []
    if lines and not lines[-1].endswith('\n') and TS_RE.match(lines[-1]):
        rep.fail(path, 'last line has no newline; pykitti line[:-4] would cut a real digit')
        lines[-1] += '\n'
    for no, line in enumerate(lines, 1):
        ok = line.endswith('\n') and TS_RE.match(line[:-1])
        try:
            ok = ok and datetime.datetime.strptime(line[:-4], '%Y-%m-%d %H:%M:%S.%f')
        except ValueError:
            ok = False
        if not ok:
            bad.append(no)
        elif no > 1 and line < lines[no - 2]:
            order.append(no)
    if bad:
        rep.fail(path, 'lines not "YYYY-MM-DD HH:MM:SS.fffffffff\\n" (pykitti strptime of '
                       'line[:-4]): %s' % short(bad))
    if order:
        rep.fail(path, 'timestamps decrease at lines %s' % short(order))
    if len(lines) != count:
        rep.fail(path, '%d lines for %d data files (needs one per file)' % (len(lines), count))
    return None if bad or order or len(lines) != count else [l[:-1] for l in lines]


def check_oxts(rep, path):
    lines = read_lines(rep, path)
    if lines is None:
        return
    if len(lines) != 1:
        rep.fail(path, '%d lines; one record per file (pykitti makes a packet of each line)'
                 % len(lines))
    for no, line in enumerate(lines, 1):
        f = line.split()
        if len(f) != 30:
            rep.fail(path, 'line %d has %d fields, needs exactly 30 (OxtsPacket)' % (no, len(f)))
            continue
        try:
            v = [float(x) for x in f]
        except ValueError:
            rep.fail(path, 'line %d has non-numeric fields' % no)
            continue
        if not all(math.isfinite(x) for x in v):
            rep.fail(path, 'line %d has non-finite values' % no)
        if not all(INT_RE.match(x) for x in f[-5:]):
            rep.fail(path, 'line %d: last 5 fields must be integers: %s' % (no, ' '.join(f[-5:])))
        lim = [('lat', 0, 90), ('lon', 1, 180), ('roll', 3, math.pi),
               ('pitch', 4, math.pi / 2), ('yaw', 5, math.pi)]
        for name, i, bound in lim:
            if not abs(v[i]) <= bound + ANG_TOL:
                rep.fail(path, 'line %d: %s = %g outside [-%g, %g]'
                         % (no, name, v[i], bound, bound))


# ---------------------------------------------------------------- dataset layouts

def run_raw(rep, base, date, drive, allowed):
    date_dir = os.path.join(base, date)
    drive_dir = os.path.join(date_dir, '%s_drive_%s_sync' % (date, drive))
    sizes = {}
    p = os.path.join(date_dir, 'calib_cam_to_cam.txt')
    if rep.present(p, None, allowed, 'pykitti raw._load_calib_cam_to_cam'):
        sizes = check_cam_to_cam(rep, p)
    p = os.path.join(date_dir, 'calib_velo_to_cam.txt')
    if rep.present(p, None, allowed, 'pykitti raw._load_calib_rigid'):
        check_rigid(rep, p, extra=(('delta_f', 2), ('delta_c', 2)))
    p = os.path.join(date_dir, 'calib_imu_to_velo.txt')
    if rep.present(p, 'imu_calib', allowed, 'pykitti raw._load_calib'):
        check_rigid(rep, p)
    if not os.path.isdir(drive_dir):
        rep.fail(drive_dir, 'drive folder missing')
        return
    ref = None
    for c in (2, 0, 1, 3):
        cam = 'image_0%d' % c
        folder = os.path.join(drive_dir, cam, 'data')
        files = list_data(folder, '.png')
        if not files:
            if c == 2:
                rep.fail(folder, 'no *.png files (camera 2 is required)')
            continue
        check_stems(rep, folder, files, 10, True, ref)
        ref = ref or ('%s/data' % cam, [s for s, _ in files])
        check_camera(rep, folder, files, grey_ok=c < 2, expect=sizes.get(c))
        ts = os.path.join(drive_dir, cam, 'timestamps.txt')
        if rep.present(ts, 'timestamps', allowed, 'devkit: one timestamp per frame'):
            check_timestamps(rep, ts, len(files))
    folder = os.path.join(drive_dir, 'velodyne_points', 'data')
    files = list_data(folder, '.bin')
    if not files:
        rep.fail(folder, 'no *.bin files (velodyne is required)')
    else:
        check_stems(rep, folder, files, 10, True, ref)
        for _, path in files:
            check_velo(rep, path)
        ts = {}
        for name in ('timestamps', 'timestamps_start', 'timestamps_end'):
            p = os.path.join(drive_dir, 'velodyne_points', name + '.txt')
            if rep.present(p, 'timestamps', allowed, 'devkit: velodyne sweep timestamps'):
                ts[name] = (p, check_timestamps(rep, p, len(files)))
        if len(ts) == 3 and all(v[1] for v in ts.values()):
            mid, start, end = (ts[k][1] for k in ('timestamps', 'timestamps_start',
                                                   'timestamps_end'))
            bad = [i + 1 for i in range(len(mid)) if not start[i] <= mid[i] <= end[i]]
            if bad:
                rep.fail(ts['timestamps'][0], 'not within [start, end] at lines %s' % short(bad))
    run_oxts(rep, os.path.join(drive_dir, 'oxts'), ref, allowed)


def run_oxts(rep, oxts_dir, ref, allowed):
    kind = 'oxts' if 'oxts' in allowed else 'timestamps'
    if not os.path.isdir(oxts_dir) and 'oxts' in allowed:
        print('SKIP %s: absent, allowed by --allow-missing oxts' % oxts_dir)
        return
    folder = os.path.join(oxts_dir, 'data')
    files = list_data(folder, '.txt')
    if rep.present(folder, 'oxts', allowed, 'pykitti raw._load_oxts globs it'):
        check_stems(rep, folder, files, 10, True, ref)
        for _, path in files:
            check_oxts(rep, path)
    p = os.path.join(oxts_dir, 'dataformat.txt')
    if rep.present(p, 'oxts', allowed, 'devkit oxts format description'):
        lines = read_lines(rep, p)
        if lines is not None and len([l for l in lines if l.strip()]) != 30:
            rep.fail(p, '%d non-empty lines, needs 30' % len([l for l in lines if l.strip()]))
    p = os.path.join(oxts_dir, 'timestamps.txt')
    if rep.present(p, kind, allowed, 'pykitti raw._load_timestamps'):
        check_timestamps(rep, p, len(files))


def read_float_lines(rep, path, per_line):
    """[[floats]] for a file of per_line whitespace-separated floats a line, or None."""
    lines = read_lines(rep, path)
    if lines is None:
        return None
    rows, bad = [], []
    for no, line in enumerate(lines, 1):
        try:
            v = [float(x) for x in line.split()]
        except ValueError:
            v = []
        if len(v) != per_line or not all(math.isfinite(x) for x in v):
            bad.append(no)
        rows.append(v)
    if bad:
        rep.fail(path, 'lines without exactly %d finite numbers: %s' % (per_line, short(bad)))
        return None
    return rows


def run_odometry(rep, base, seq, allowed, object_keys):
    seq_dir = os.path.join(base, seq) if object_keys else os.path.join(base, 'sequences', seq)
    if not os.path.isdir(seq_dir):
        rep.fail(seq_dir, 'sequence folder missing')
        return
    per_stem = {}                        # stem -> {cam: P}, for principal-point checks
    if object_keys:
        folder = os.path.join(seq_dir, 'calib')
        calibs = list_data(folder, '.txt')
        if not calibs:
            rep.fail(folder, 'no calib/*.txt files')
        for stem, path in calibs:
            per_stem[stem] = check_frame_calib(rep, path, True)
    else:
        p = os.path.join(seq_dir, 'calib.txt')
        if rep.present(p, None, allowed, 'pykitti odometry._load_calib'):
            per_stem[None] = check_frame_calib(rep, p, False)
    ref, n_images = None, 0
    for c in (2, 0, 1, 3):
        folder = os.path.join(seq_dir, 'image_%d' % c)
        files = list_data(folder, '.png')
        if not files:
            if c == 2:
                rep.fail(folder, 'no *.png files (camera 2 is required)')
            continue
        check_stems(rep, folder, files, 6, not object_keys, ref)
        ref = ref or ('image_%d' % c, [s for s, _ in files])
        n_images = n_images or len(files)
        ps = {s: per_stem.get(s if object_keys else None, {}).get(c) for s, _ in files}
        check_camera(rep, folder, files, grey_ok=c < 2, same_size=not object_keys, ps=ps)
    folder = os.path.join(seq_dir, 'velodyne')
    files = list_data(folder, '.bin')
    if not files:
        rep.fail(folder, 'no *.bin files (velodyne is required)')
    else:
        check_stems(rep, folder, files, 6, not object_keys, ref)
        for _, path in files:
            check_velo(rep, path)
    if object_keys:
        check_stems(rep, os.path.join(seq_dir, 'calib'), calibs, 6, False, ref)
        return
    p = os.path.join(seq_dir, 'times.txt')
    if rep.present(p, 'timestamps', allowed, 'pykitti odometry._load_timestamps'):
        rows = read_float_lines(rep, p, 1)
        if rows is not None:
            dec = [i + 1 for i in range(1, len(rows)) if rows[i][0] < rows[i - 1][0]]
            if dec:
                rep.fail(p, 'times decrease at lines %s' % short(dec))
            if len(rows) != n_images:
                rep.fail(p, '%d lines for %d images (needs one per image)' % (len(rows), n_images))
    p = os.path.join(base, 'poses', seq + '.txt')
    pose_allowed = allowed | {'poses'} if int(seq) >= 11 else allowed
    if rep.present(p, 'poses', pose_allowed, 'KITTI gives poses for sequences 00-10'):
        rows = read_float_lines(rep, p, 12)
        if rows is not None:
            if len(rows) != n_images:
                rep.fail(p, '%d poses for %d images (needs one per image)' % (len(rows), n_images))
            for i, t in enumerate(rows):
                check_rotation(rep, p, 'rotation of pose line %d' % (i + 1), rot_of_3x4(t))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = ap.add_subparsers(dest='mode')
    sub.required = True
    r = sub.add_parser('raw')
    r.add_argument('basedir')
    r.add_argument('date')
    r.add_argument('drive')
    o = sub.add_parser('odometry')
    o.add_argument('basedir')
    o.add_argument('sequence')
    o.add_argument('--calib-keys', choices=['object'])
    for p in (r, o):
        p.add_argument('--allow-missing', default='', metavar='KIND[,KIND...]',
                       help='kinds that may be absent: ' + ', '.join(KINDS))
    a = ap.parse_args(argv)
    allowed = set(k for k in a.allow_missing.split(',') if k)
    if allowed - set(KINDS):
        ap.error('unknown --allow-missing kind(s): %s' % ', '.join(sorted(allowed - set(KINDS))))
    if not os.path.isdir(a.basedir):
        ap.error('BASEDIR %s is not a directory' % a.basedir)
    rep = Report()
    if a.mode == 'raw':
        if not re.match(r'^\d{4}_\d{2}_\d{2}$', a.date):
            ap.error('DATE must be YYYY_MM_DD')
        if not re.match(r'^(\d{4}|UNKNOWN)$', a.drive):
            ap.error('DRIVE must be 4 digits (or the literal UNKNOWN of the shipped sample)')
        run_raw(rep, a.basedir, a.date, a.drive, allowed)
    else:
        if a.calib_keys != 'object' and not re.match(r'^\d{2}$', a.sequence):
            ap.error('SEQUENCE must be 2 digits (e.g. 00)')
        run_odometry(rep, a.basedir, a.sequence, allowed, a.calib_keys == 'object')
    return rep.finish()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
