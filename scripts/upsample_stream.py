#!/usr/bin/env python3
"""Upsamples an 8-bit NRRD volume to N^3 one output slice at a time, for sizes whose
resampling teem-unu cannot hold: `unu resample` keeps a float copy of the whole output
(32 GiB at 2048^3). Trilinear, cell-centred, edges repeated, rounded to the nearest integer:
what `unu resample -k tent` does when it upsamples. Memory is the input and two slices.

Usage: python3 scripts/upsample_stream.py INPUT.nrrd N OUTPUT.nrrd
"""

import gzip
import os
import sys

import numpy as np


def read_nrrd(path):
    """The header's fields and the payload as a (z, y, x) uint8 array."""
    with open(path, "rb") as f:
        if not f.readline().startswith(b"NRRD"):
            raise SystemExit("upsample: %s is not a NRRD file" % path)
        fields = {}
        while True:
            line = f.readline()
            if not line:
                raise SystemExit("upsample: %s ends inside its header" % path)
            line = line.decode("ascii", "replace").rstrip("\r\n")
            if line == "":
                break
            if line.startswith("#") or ":" not in line:
                continue
            key, value = line.split(":", 1)
            fields[key.strip()] = value.strip()
        payload = f.read()
    if fields.get("type") not in ("unsigned char", "uchar", "uint8", "uint8_t"):
        raise SystemExit("upsample: %s is not 8-bit (type: %s)" % (path, fields.get("type")))
    sizes = [int(s) for s in fields["sizes"].split()]
    if len(sizes) != 3:
        raise SystemExit("upsample: %s is not 3-dimensional" % path)
    encoding = fields.get("encoding", "raw")
    if encoding in ("gzip", "gz"):
        payload = gzip.decompress(payload)
    elif encoding != "raw":
        raise SystemExit("upsample: encoding %s is not read here" % encoding)
    count = sizes[0] * sizes[1] * sizes[2]
    if len(payload) < count:
        raise SystemExit("upsample: %s holds %d bytes of %d" % (path, len(payload), count))
    data = np.frombuffer(payload[:count], dtype=np.uint8).reshape(sizes[2], sizes[1], sizes[0])
    return fields, data


def taps(source, n):
    """For each of n cell-centred output samples over `source` input samples: the two input
    samples around it (edges repeated) and the second's weight."""
    x = (np.arange(n, dtype=np.float64) + 0.5) * (source / n) - 0.5
    x = np.clip(x, 0.0, source - 1.0)
    lo = np.floor(x).astype(np.int64)
    hi = np.minimum(lo + 1, source - 1)
    return lo, hi, (x - lo).astype(np.float32)


def main():
    if len(sys.argv) != 4:
        raise SystemExit(__doc__.strip().splitlines()[-1])
    src, n, dest = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    if n < 1:
        raise SystemExit("upsample: N must be positive")
    fields, data = read_nrrd(src)
    sz, sy, sx = data.shape
    spacings = [float(s) for s in fields.get("spacings", "1 1 1").split()]
    xs, ys, zs = taps(sx, n), taps(sy, n), taps(sz, n)
    header = ["NRRD0004",
              "content: resample(%s)" % fields.get("content", "volume"),
              "type: unsigned char",
              "dimension: 3",
              "sizes: %d %d %d" % (n, n, n),
              "spacings: %s" % " ".join("%.17g" % (s * m / n)
                                        for s, m in zip(spacings, (sx, sy, sz))),
              "centerings: cell cell cell",
              "encoding: raw"]
    part = dest + ".part"
    with open(part, "wb") as out:
        out.write(("\n".join(header) + "\n\n").encode("ascii"))
        for k in range(n):
            z0, z1, fz = zs[0][k], zs[1][k], zs[2][k]
            plane = data[z0].astype(np.float32) * (1 - fz) + data[z1].astype(np.float32) * fz
            rows = plane[ys[0]] * (1 - ys[2])[:, None] + plane[ys[1]] * ys[2][:, None]
            full = rows[:, xs[0]] * (1 - xs[2])[None, :] + rows[:, xs[1]] * xs[2][None, :]
            out.write(np.clip(np.floor(full + 0.5), 0, 255).astype(np.uint8).tobytes())
            if k % 128 == 127:
                print("upsample: %d of %d slices" % (k + 1, n), file=sys.stderr)
    os.replace(part, dest)


if __name__ == "__main__":
    main()
