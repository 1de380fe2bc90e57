"""The probability raster of the `lake-search` scenario's `raster` variant.

What another tool (a lost-person behaviour model) would hand over: the
probability mass by cell of 0.001 x 0.0005 degrees (about 77 x 56 m),
decaying with the distance from the trail the hikers took (150 m scale)
and from the lake's shore (120 m scale), 60 : 40, as an Esri ASCII grid.
`gdal_translate -of GTiff -a_srs EPSG:4326 -ot Float32 -co COMPRESS=DEFLATE
lake-search-prior.asc lake-search-prior.tif` makes the GeoTIFF the
scenario embeds (both files are committed; run this only to change them).
"""
import math

WEST, SOUTH, DX, DY = 14.066, 46.347, 0.001, 0.0005
NC, NR = 58, 58
KX, KY = 111320 * math.cos(math.radians(46.36)), 111200


def metres(lon, lat):
    return ((lon - WEST) * KX, (lat - SOUTH) * KY)


def seg_dist(p, a, b):
    (px, py), (ax, ay), (bx, by) = p, a, b
    dx, dy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


# The trail's centre line and the lake's shore (as in scenarios.rs).
trail = [metres(14.0715, 46.34875), metres(14.0775, 46.37025)]
cx, cy, ax, ay = 14.0935, 46.3627, 0.0135, 0.0062
shore = []
for k in range(14):
    t = 2 * math.pi * k / 14
    wob = 1 + 0.08 * math.sin(3 * t) + 0.05 * math.cos(5 * t)
    shore.append(metres(cx + ax * wob * math.cos(t), cy + ay * wob * math.sin(t)))
shore.append(shore[0])

rows = []
for r in range(NR):
    row = []
    for c in range(NC):
        p = metres(WEST + (c + 0.5) * DX, SOUTH + (NR - r - 0.5) * DY)
        dt = seg_dist(p, *trail)
        ds = min(seg_dist(p, shore[k], shore[k + 1]) for k in range(14))
        m = 0.6 * math.exp(-dt / 150) + 0.4 * math.exp(-ds / 120)
        row.append("%.6g" % (m / 1000))
    rows.append(" ".join(row))
with open("lake-search-prior.asc", "w") as f:
    f.write("ncols %d\nnrows %d\nxllcorner %r\nyllcorner %r\ndx %r\ndy %r\n" % (NC, NR, WEST, SOUTH, DX, DY))
    f.write("\n".join(rows) + "\n")
