#!/usr/bin/env python3
"""Writes two test DEMs around missions/hilly-field.json's field (docs/terrain.md,
"Figures"): EPSG:4326 GeoTIFFs, 32-bit float heights AMSL on a 2 m grid
(pixel-is-area), GDAL nodata -9999, written with the standard library only.

- gully.tif: the bundled field's hills with a 6 m deep, 25 m wide gully
  crossing the field diagonally;
- terrace.tif: a ridge along the field with a 2.5 m terrace step (over one
  2 m cell) across it, and no data further than 30 m outside the field.

python3 tools/make_test_dems.py OUTDIR
"""
import math
import struct
import sys

LAT0, LON0 = 51.9851, 5.6637
CELL_M = 2.0
WEST, EAST, SOUTH, NORTH = -80.0, 400.0, -80.0, 280.0
M_LAT = 111_132.92 - 559.82 * math.cos(2 * math.radians(LAT0))
M_LON = 111_412.84 * math.cos(math.radians(LAT0)) - 93.5 * math.cos(3 * math.radians(LAT0))
NODATA = -9999.0


def hills(x, y):
    return (10.0 + 9.0 * math.sin(2 * math.pi * x / 400.0) * math.cos(2 * math.pi * y / 300.0)
            + 8.0 * math.exp(-((x - 200.0) ** 2 + (y - 80.0) ** 2) / 3600.0) + 0.02 * x)


def gully(x, y):
    d = (x - 0.8 * y - 90.0) / math.hypot(1.0, 0.8)
    return hills(x, y) - 6.0 * math.exp(-(d / 12.5) ** 2)


def terrace(x, y):
    if x < -30 or x > 350 or y < -30 or y > 230:
        return None
    ridge = 12.0 + 7.0 * math.exp(-((y - 100.0) / 70.0) ** 2) + 0.01 * x
    return ridge + (2.5 if x > 161.0 else 0.0)


def write(path, f):
    w = int((EAST - WEST) / CELL_M)
    h = int((NORTH - SOUTH) / CELL_M)
    dlon, dlat = CELL_M / M_LON, CELL_M / M_LAT
    lon_w, lat_n = LON0 + WEST / M_LON, LAT0 + NORTH / M_LAT
    data = bytearray()
    for r in range(h):
        for c in range(w):
            x = WEST + (c + 0.5) * CELL_M
            y = NORTH - (r + 0.5) * CELL_M
            z = f(x, y)
            data += struct.pack('<f', NODATA if z is None else round(z, 2))
    keys = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326]
    extra = bytearray()
    base = 8 + len(data)

    def blob(b):
        off = base + len(extra)
        extra.extend(b)
        if len(extra) % 2:
            extra.append(0)
        return off

    scale = blob(struct.pack('<3d', dlon, dlat, 0.0))
    tie = blob(struct.pack('<6d', 0.0, 0.0, 0.0, lon_w, lat_n, 0.0))
    geo = blob(struct.pack('<%dH' % len(keys), *keys))
    nod = b'-9999\0'
    nodo = blob(nod)
    SHORT, LONG, ASCII, DOUBLE = 3, 4, 2, 12
    entries = [
        (256, LONG, 1, w), (257, LONG, 1, h), (258, SHORT, 1, 32), (259, SHORT, 1, 1),
        (262, SHORT, 1, 1), (273, LONG, 1, 8), (277, SHORT, 1, 1), (278, LONG, 1, h),
        (279, LONG, 1, len(data)), (339, SHORT, 1, 3), (33550, DOUBLE, 3, scale),
        (33922, DOUBLE, 6, tie), (34735, SHORT, len(keys), geo), (42113, ASCII, len(nod), nodo),
    ]
    ifd_off = base + len(extra)
    ifd = struct.pack('<H', len(entries))
    for tag, typ, count, val in entries:
        ifd += struct.pack('<HHI', tag, typ, count)
        ifd += struct.pack('<HH', val, 0) if (typ == SHORT and count == 1) else struct.pack('<I', val)
    ifd += struct.pack('<I', 0)
    with open(path, 'wb') as out:
        out.write(b'II*\0' + struct.pack('<I', ifd_off) + bytes(data) + bytes(extra) + ifd)


if __name__ == '__main__':
    d = sys.argv[1] if len(sys.argv) > 1 else '.'
    write(f'{d}/gully.tif', gully)
    write(f'{d}/terrace.tif', terrace)
