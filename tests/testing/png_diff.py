#!/usr/bin/env python3
"""Where two same-sized PNG screenshots differ, as JSON on stdout.

    png_diff.py A.png B.png [--threshold 16]

Prints {"width", "height", "changed": pixels whose largest channel
difference exceeds the threshold, "centroid": [x, y] and "bbox": [x0, y0,
x1, y1] of those pixels in [0, 1] image coordinates (y down), "rows": the
changed count in each tenth of the image from the top}. Reads 8-bit RGB and
RGBA non-interlaced PNGs (what Chromium's --screenshot writes) with the
standard library alone.
"""
import json
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"png_diff: {path} is not a PNG")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    width, height, depth, color, _, _, interlace = header
    if depth != 8 or color not in (2, 6) or interlace != 0:
        sys.exit(f"png_diff: {path}: only 8-bit RGB/RGBA, not interlaced")
    bpp = 3 if color == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def main():
    args = sys.argv[1:]
    threshold = 16
    if "--threshold" in args:
        i = args.index("--threshold")
        threshold = int(args[i + 1])
        del args[i:i + 2]
    wa, ha, ba, ra = read_png(args[0])
    wb, hb, bb, rb = read_png(args[1])
    if (wa, ha) != (wb, hb):
        sys.exit(f"png_diff: sizes differ: {wa}x{ha} vs {wb}x{hb}")
    changed, sx, sy = 0, 0.0, 0.0
    x0, y0, x1, y1 = wa, ha, -1, -1
    tenths = [0] * 10
    for y in range(ha):
        for x in range(wa):
            d = max(abs(ra[y][x * ba + k] - rb[y][x * bb + k]) for k in range(3))
            if d > threshold:
                changed += 1
                sx += x
                sy += y
                x0, y0, x1, y1 = min(x0, x), min(y0, y), max(x1, x), max(y1, y)
                tenths[y * 10 // ha] += 1
    out = {"width": wa, "height": ha, "changed": changed, "rows": tenths}
    if changed:
        out["centroid"] = [sx / changed / wa, sy / changed / ha]
        out["bbox"] = [x0 / wa, y0 / ha, (x1 + 1) / wa, (y1 + 1) / ha]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
