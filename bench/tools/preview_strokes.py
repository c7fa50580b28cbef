#!/usr/bin/env python3
"""Quick look at a stroke file without the viewer: orthographic projection along an axis,
front-facing segments only (normal towards the eye), hatches black and cross-hatches blue,
written as PNG. For development; the viewer renders the real pictures.

usage: preview_strokes.py IN.obj-or-.ply OUT.png [--axis -z] [--size 800]
Reads the binary PLY that `vdb_hatch export` writes (it carries normals)."""
import argparse, struct, zlib


def read_ply(path):
    data = open(path, 'rb').read()
    end = data.index(b'end_header\n') + len(b'end_header\n')
    header = data[:end].decode()
    nv = int(header.split('element vertex ')[1].split()[0])
    ne = int(header.split('element edge ')[1].split()[0])
    verts = list(struct.iter_unpack('<7f', data[end:end + 28 * nv]))
    edges = list(struct.iter_unpack('<2i', data[end + 28 * nv:end + 28 * nv + 8 * ne]))
    return verts, edges


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('input')
    ap.add_argument('output')
    ap.add_argument('--axis', default='-z', help='view direction: +x -x +y -y +z -z')
    ap.add_argument('--size', type=int, default=800)
    a = ap.parse_args()
    verts, edges = read_ply(a.input)
    sign = -1.0 if a.axis[0] == '-' else 1.0
    k = 'xyz'.index(a.axis[1])
    u, v = [i for i in range(3) if i != k]
    # eye looks along sign * axis k: front-facing normals have sign * n_k < 0
    us = [p[u] for p in verts] or [0]
    vs = [p[v] for p in verts] or [0]
    lo_u, hi_u, lo_v, hi_v = min(us), max(us), min(vs), max(vs)
    span = max(hi_u - lo_u, hi_v - lo_v, 1e-9)
    n = a.size
    scale = (n - 20) / span
    img = bytearray(b'\xff' * (n * n * 3))

    def put(x, y, c):
        if 0 <= x < n and 0 <= y < n:
            o = (y * n + x) * 3
            img[o:o + 3] = c

    for i, j in edges:
        pi, pj = verts[i], verts[j]
        if sign * pi[3 + k] > 0 and sign * pj[3 + k] > 0:
            continue
        x0 = 10 + (pi[u] - lo_u) * scale
        y0 = n - 10 - (pi[v] - lo_v) * scale
        x1 = 10 + (pj[u] - lo_u) * scale
        y1 = n - 10 - (pj[v] - lo_v) * scale
        steps = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
        shade = 1.0 - abs(pi[3 + k])  # grazing parts lighter
        g = int(200 * shade * shade)
        c = bytes((g, g, g))
        for s in range(steps + 1):
            t = s / steps
            put(int(x0 + (x1 - x0) * t), int(y0 + (y1 - y0) * t), c)

    raw = b''.join(b'\x00' + bytes(img[y * n * 3:(y + 1) * n * 3]) for y in range(n))

    def chunk(tag, body):
        return struct.pack('>I', len(body)) + tag + body + struct.pack('>I', zlib.crc32(tag + body))

    png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', n, n, 8, 2, 0, 0, 0))
    png += chunk(b'IDAT', zlib.compress(raw, 6)) + chunk(b'IEND', b'')
    open(a.output, 'wb').write(png)


if __name__ == '__main__':
    main()
