#!/usr/bin/env python3
"""Probe principal curvatures with Teem's gage (teem-gprobe) as a peer for vdbhatch.

Usage:
  python3 bench/teem/teem_probe.py --volume VOL.nrrd --points PTS.txt \
      --kernel bspline|c4hexic -o OUT.csv [--repeat N]

For every world-space point in PTS.txt (one "x y z" per line, '#' comments) this
writes one CSV row "x,y,z,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z" (input order) with the
gage scalar items k1, k2, curvdir1, curvdir2, and prints one JSON timing line.
Points outside the volume get NaN (teem-gprobe would silently repeat the previous
answer for them).  See README.md next to this file for the conventions.

Standard library only.
"""

import argparse
import json
import math
import os
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time

ITEMS = ("k1", "k2", "curvdir1", "curvdir2")
ITEM_LEN = {"k1": 1, "k2": 1, "curvdir1": 3, "curvdir2": 3}
# gage kernel names for (-k00, -k11, -k22): value, 1st and 2nd derivative.
KERNELS = {
    "bspline": ("bspl3", "bspl3d", "bspl3dd"),  # cubic B-spline (approximating, no prefilter)
    "c4hexic": ("c4hexic", "c4hexicd", "c4hexicdd"),  # C4 hexic (interpolating)
}
CSV_HEADER = "x,y,z,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z"

NRRD_TYPES = {
    # canonical name -> (struct code, size)
    "signed char": ("b", 1), "unsigned char": ("B", 1),
    "short": ("h", 2), "unsigned short": ("H", 2),
    "int": ("i", 4), "unsigned int": ("I", 4),
    "long long int": ("q", 8), "unsigned long long int": ("Q", 8),
    "float": ("f", 4), "double": ("d", 8),
}
TYPE_ALIASES = {
    "int8": "signed char", "int8_t": "signed char", "signed char": "signed char",
    "uchar": "unsigned char", "unsigned char": "unsigned char", "uint8": "unsigned char",
    "uint8_t": "unsigned char",
    "short": "short", "short int": "short", "signed short": "short", "signed short int": "short",
    "int16": "short", "int16_t": "short",
    "ushort": "unsigned short", "unsigned short": "unsigned short",
    "unsigned short int": "unsigned short", "uint16": "unsigned short", "uint16_t": "unsigned short",
    "int": "int", "signed int": "int", "int32": "int", "int32_t": "int",
    "uint": "unsigned int", "unsigned int": "unsigned int", "uint32": "unsigned int",
    "uint32_t": "unsigned int",
    "longlong": "long long int", "long long": "long long int", "long long int": "long long int",
    "signed long long": "long long int", "signed long long int": "long long int",
    "int64": "long long int", "int64_t": "long long int",
    "ulonglong": "unsigned long long int", "unsigned long long": "unsigned long long int",
    "unsigned long long int": "unsigned long long int", "uint64": "unsigned long long int",
    "uint64_t": "unsigned long long int",
    "float": "float", "double": "double",
}


class ProbeError(Exception):
    pass


# --------------------------------------------------------------------------- NRRD input

def read_nrrd_header(path):
    """Returns (fields: dict lower-case key -> value string, header_bytes, n_lines)."""
    with open(path, "rb") as f:
        head = b""
        lines = []
        while True:
            line = f.readline()
            if not line:
                break  # detached header without trailing blank line
            head += line
            text = line.decode("latin-1").rstrip("\r\n")
            if text == "":
                break
            lines.append(text)
            if len(head) > 1 << 20:
                raise ProbeError("%s: header longer than 1 MiB" % path)
    if not lines or not lines[0].startswith("NRRD000"):
        raise ProbeError("%s: not a NRRD file (no NRRD000x magic)" % path)
    fields = {}
    for text in lines[1:]:
        if text.startswith("#") or ":=" in text:
            continue  # comment or key/value pair
        if ": " not in text:
            raise ProbeError("%s: cannot parse header line %r" % (path, text))
        key, value = text.split(": ", 1)
        fields[key.strip().lower()] = value.strip()
    return fields, head, head.count(b"\n")


def parse_vector(text):
    text = text.strip()
    if not (text.startswith("(") and text.endswith(")")):
        raise ProbeError("bad NRRD vector %r" % text)
    return [float(v) for v in text[1:-1].split(",")]


def parse_space_directions(text):
    vecs = []
    rest = text.strip()
    while rest:
        if rest.startswith("none"):
            raise ProbeError("'none' in space directions: not a 3D scalar volume")
        end = rest.find(")")
        if not rest.startswith("(") or end < 0:
            raise ProbeError("bad space directions %r" % text)
        vecs.append(parse_vector(rest[: end + 1]))
        rest = rest[end + 1:].strip()
    return vecs


def normalize_volume(path, tmpdir):
    """Writes a detached header tmpdir/volume.nhdr that gives gage world-space orientation.

    Returns (nhdr_path, sizes, origin, directions[axis] -> 3-vector, notes).
    gage only uses real world coordinates when the header has 'space directions' and
    'space origin'; with plain 'spacings' it makes up a world frame centred on the volume.
    Spacings-only files therefore get space directions diag(spacings) and origin (0,0,0).
    Any 'centers' field is dropped so gage uses its default cell centring, whose
    probe bounds are index -0.5 .. size-0.5 (node centring allows only 0 .. size-1 and
    rejects a probe exactly on the first sample because of round-off).
    """
    fields, _head, nlines = read_nrrd_header(path)
    notes = []
    if fields.get("dimension") != "3":
        raise ProbeError("%s: need dimension: 3, got %r" % (path, fields.get("dimension")))
    type_name = TYPE_ALIASES.get(fields.get("type", "").lower())
    if type_name is None or type_name == "block":
        raise ProbeError("%s: unsupported type %r" % (path, fields.get("type")))
    if type_name not in ("float", "unsigned char"):
        notes.append("type %r is not float/unsigned char; passing it to gage anyway" % type_name)
    sizes = [int(v) for v in fields["sizes"].split()]
    if len(sizes) != 3 or min(sizes) < 1:
        raise ProbeError("%s: bad sizes %r" % (path, fields.get("sizes")))
    encoding = fields.get("encoding", "raw")
    if "space directions" in fields:
        dirs = parse_space_directions(fields["space directions"])
        if len(dirs) != 3 or any(len(d) != 3 for d in dirs):
            raise ProbeError("%s: need three 3-vectors in space directions" % path)
        if "space origin" in fields:
            origin = parse_vector(fields["space origin"])
        else:
            origin = [0.0, 0.0, 0.0]
            notes.append("no space origin; using (0,0,0)")
        space_line = ("space: %s" % fields["space"]) if "space" in fields else "space dimension: 3"
        if "space dimension" in fields and fields["space dimension"] != "3":
            raise ProbeError("%s: space dimension must be 3" % path)
    elif "spacings" in fields:
        sp = [float(v) for v in fields["spacings"].split()]
        if len(sp) != 3 or any(not math.isfinite(s) or s == 0 for s in sp):
            raise ProbeError("%s: bad spacings %r" % (path, fields["spacings"]))
        dirs = [[sp[0], 0.0, 0.0], [0.0, sp[1], 0.0], [0.0, 0.0, sp[2]]]
        origin = [0.0, 0.0, 0.0]
        space_line = "space: 3D-right-handed"
        notes.append("spacings only: using space directions diag(spacings), origin (0,0,0)")
        if "axis mins" in fields:
            notes.append("'axis mins' ignored")
    else:
        dirs = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        origin = [0.0, 0.0, 0.0]
        space_line = "space: 3D-right-handed"
        notes.append("no spacings or space directions: unit spacing, origin (0,0,0)")
    if fields.get("centers", fields.get("centerings", "")).split().count("node"):
        notes.append("node centring in input dropped (probe bounds become cell-centred)")

    out = ["NRRD0004", "type: %s" % type_name, "dimension: 3",
           "sizes: %d %d %d" % tuple(sizes), space_line,
           "space directions: " + " ".join("(%r,%r,%r)" % tuple(d) for d in dirs),
           "space origin: (%r,%r,%r)" % tuple(origin),
           "encoding: %s" % encoding]
    if "endian" in fields:
        out.append("endian: %s" % fields["endian"])
    data_file = fields.get("data file", fields.get("datafile"))
    if data_file is None:
        # attached header: skip the header lines of the original file
        if "byte skip" in fields or "line skip" in fields:
            raise ProbeError("%s: byte/line skip in an attached header is not supported" % path)
        out.append("line skip: %d" % nlines)
        out.append("data file: %s" % os.path.abspath(path))
    else:
        if data_file.startswith("LIST") or len(data_file.split()) > 1 or "%" in data_file:
            raise ProbeError("%s: multi-file 'data file' forms are not supported" % path)
        if not os.path.isabs(data_file):
            data_file = os.path.join(os.path.dirname(os.path.abspath(path)), data_file)
        for key in ("line skip", "byte skip"):
            if key in fields:
                out.append("%s: %s" % (key, fields[key]))
        out.append("data file: %s" % data_file)
    nhdr = os.path.join(tmpdir, "volume.nhdr")
    with open(nhdr, "w") as f:
        f.write("\n".join(out) + "\n")
    return nhdr, sizes, origin, dirs, notes


def inverse3(m):
    """Inverse of the 3x3 matrix m (list of rows)."""
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det == 0:
        raise ProbeError("singular space directions")
    return [[(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
            [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
            [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det]]


def inside_mask(points, sizes, origin, dirs):
    """True where gage (cell centring) accepts the point: index in [-0.5, size-0.5]."""
    # world = origin + M idx, with the columns of M being the space directions
    m = [[dirs[0][r], dirs[1][r], dirs[2][r]] for r in range(3)]
    inv = inverse3(m)
    eps = 1e-9
    mask = []
    for p in points:
        d = (p[0] - origin[0], p[1] - origin[1], p[2] - origin[2])
        ok = all(math.isfinite(v) for v in p)
        if ok:
            for ax in range(3):
                idx = inv[ax][0] * d[0] + inv[ax][1] * d[1] + inv[ax][2] * d[2]
                if not (-0.5 + eps <= idx <= sizes[ax] - 0.5 - eps):
                    ok = False
                    break
        mask.append(ok)
    return mask


# --------------------------------------------------------------------------- points

def read_points(path):
    pts = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            line = line.split("#", 1)[0].replace(",", " ").strip()
            if not line:
                continue
            vals = line.split()
            if len(vals) != 3:
                raise ProbeError("%s:%d: expected 3 numbers, got %r" % (path, lineno, line))
            try:
                pts.append(tuple(float(v) for v in vals))
            except ValueError:
                raise ProbeError("%s:%d: not a number in %r" % (path, lineno, line))
    return pts


def write_points_nrrd(path, pts):
    """3 x N double, raw little endian: the -pi input of teem-gprobe."""
    with open(path, "wb") as f:
        f.write(("NRRD0004\ntype: double\ndimension: 2\nsizes: 3 %d\n"
                 "encoding: raw\nendian: little\n\n" % len(pts)).encode())
        f.write(struct.pack("<%dd" % (3 * len(pts)), *[c for p in pts for c in p]))


def read_answer_nrrd(path, count, ncomp):
    """Reads teem-gprobe's output (double, raw, attached): count*ncomp values."""
    fields, head, _ = read_nrrd_header(path)
    type_name = TYPE_ALIASES.get(fields.get("type", "").lower())
    if fields.get("encoding", "raw") != "raw" or type_name not in ("float", "double"):
        raise ProbeError("%s: unexpected gprobe output (%s, %s)"
                         % (path, fields.get("type"), fields.get("encoding")))
    code, size = NRRD_TYPES[type_name]
    endian = "<" if fields.get("endian", "little") == "little" else ">"
    n = count * ncomp
    with open(path, "rb") as f:
        f.seek(len(head))
        data = f.read(n * size)
    if len(data) != n * size:
        raise ProbeError("%s: expected %d values, file is short" % (path, n))
    vals = struct.unpack("%s%d%s" % (endian, n, code), data)
    return [vals[i * ncomp:(i + 1) * ncomp] for i in range(count)]


# --------------------------------------------------------------------------- gprobe

def gprobe_cmd(gprobe, vol, item, kernel, pts_nrrd, out_nrrd):
    k00, k11, k22 = KERNELS[kernel]
    return [gprobe, "-v", "0", "-i", vol, "-k", "scalar", "-q", item,
            "-k00", k00, "-k11", k11, "-k22", k22,
            "-pi", pts_nrrd, "-t", "double", "-o", out_nrrd]


def run_timed(cmd):
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    if res.returncode != 0:
        raise ProbeError("command failed (%d): %s\n%s" % (
            res.returncode, " ".join(cmd), res.stderr.decode(errors="replace")))
    return dt


def fmt(v):
    return "nan" if not math.isfinite(v) else repr(float(v))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--volume", required=True, help="3D scalar NRRD")
    ap.add_argument("--points", required=True, help="text file of world-space x y z")
    ap.add_argument("--kernel", required=True, choices=sorted(KERNELS))
    ap.add_argument("-o", "--output", required=True, help="output CSV")
    ap.add_argument("--repeat", type=int, default=3, help="timing repeats (median); default 3")
    ap.add_argument("--gprobe", default=shutil.which("teem-gprobe") or "teem-gprobe",
                    help="teem-gprobe executable")
    ap.add_argument("--keep-temp", action="store_true", help="keep the temporary directory")
    ap.add_argument("--print-commands", action="store_true",
                    help="print the teem-gprobe command lines to stderr")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")

    tmpdir = tempfile.mkdtemp(prefix="teem_probe_")
    try:
        vol, sizes, origin, dirs, notes = normalize_volume(args.volume, tmpdir)
        for n in notes:
            print("teem_probe: note: %s" % n, file=sys.stderr)
        pts = read_points(args.points)
        mask = inside_mask(pts, sizes, origin, dirs)
        inside = [p for p, ok in zip(pts, mask) if ok]
        if len(inside) < len(pts):
            print("teem_probe: note: %d of %d points outside the volume -> NaN"
                  % (len(pts) - len(inside), len(pts)), file=sys.stderr)

        answers = {}
        per_item = {}
        if inside:
            pts_nrrd = os.path.join(tmpdir, "points.nrrd")
            one_nrrd = os.path.join(tmpdir, "point1.nrrd")
            write_points_nrrd(pts_nrrd, inside)
            write_points_nrrd(one_nrrd, inside[:1])
            printed = set()
            full_t = {q: [] for q in ITEMS}
            one_t = {q: [] for q in ITEMS}
            for _ in range(args.repeat):
                for q in ITEMS:
                    out = os.path.join(tmpdir, "%s.nrrd" % q)
                    out1 = os.path.join(tmpdir, "%s_1.nrrd" % q)
                    cmd = gprobe_cmd(args.gprobe, vol, q, args.kernel, pts_nrrd, out)
                    cmd1 = gprobe_cmd(args.gprobe, vol, q, args.kernel, one_nrrd, out1)
                    if args.print_commands and q not in printed:
                        print(" ".join(cmd), file=sys.stderr)
                        printed.add(q)
                    one_t[q].append(run_timed(cmd1))
                    full_t[q].append(run_timed(cmd))
            for q in ITEMS:
                answers[q] = read_answer_nrrd(os.path.join(tmpdir, "%s.nrrd" % q),
                                              len(inside), ITEM_LEN[q])
                tf = statistics.median(full_t[q])
                to = statistics.median(one_t[q])
                probe = tf - to
                per_item[q] = {"seconds_total": round(tf, 6), "seconds_load": round(to, 6),
                               "probes_per_second": (round(len(inside) / probe, 1)
                                                     if probe > 0 else None)}

        nan3 = (float("nan"),) * 3
        with open(args.output, "w") as f:
            f.write(CSV_HEADER + "\n")
            j = 0
            for p, ok in zip(pts, mask):
                if ok:
                    row = (list(p) + [answers["k1"][j][0], answers["k2"][j][0]]
                           + list(answers["curvdir1"][j]) + list(answers["curvdir2"][j]))
                    j += 1
                else:
                    row = list(p) + [float("nan")] * 2 + list(nan3) + list(nan3)
                f.write(",".join(fmt(v) for v in row) + "\n")

        total = sum(v["seconds_total"] for v in per_item.values())
        load = sum(v["seconds_load"] for v in per_item.values())
        rate = len(inside) / (total - load) if inside and total > load else None
        report = {"points": len(inside), "seconds_total": round(total, 6),
                  "seconds_load": round(load, 6),
                  "probes_per_second": round(rate, 1) if rate else None,
                  "points_outside": len(pts) - len(inside), "kernel": args.kernel,
                  "gage_kernels": list(KERNELS[args.kernel]), "repeat": args.repeat,
                  "items": per_item}
        print(json.dumps(report))
        return 0
    except ProbeError as e:
        print("teem_probe: error: %s" % e, file=sys.stderr)
        return 1
    finally:
        if args.keep_temp:
            print("teem_probe: temp dir kept: %s" % tmpdir, file=sys.stderr)
        else:
            shutil.rmtree(tmpdir, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
