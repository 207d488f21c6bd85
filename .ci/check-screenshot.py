"""Checks a studio screenshot: a PNG of the window size whose central viewport shows a lit hand
(many distinct colours, skin-like pixels) rather than a blank or uniform image."""
import struct
import sys
import zlib

path = sys.argv[1]
data = open(path, "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
pos, chunks = 8, {}
idat = b""
while pos < len(data):
    n = struct.unpack(">I", data[pos:pos + 4])[0]
    kind = data[pos + 4:pos + 8]
    body = data[pos + 8:pos + 8 + n]
    if kind == b"IHDR":
        w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
    if kind == b"IDAT":
        idat += body
    pos += 12 + n
assert depth == 8 and ctype in (2, 6), f"{path}: unexpected PNG format {depth}/{ctype}"
bpp = 4 if ctype == 6 else 3
raw = zlib.decompress(idat)
stride = w * bpp
rows, prev = [], bytearray(stride)
for y in range(h):
    f = raw[y * (stride + 1)]
    line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
    for i in range(stride):
        a = line[i - bpp] if i >= bpp else 0
        b = prev[i]
        c = prev[i - bpp] if i >= bpp else 0
        if f == 1: line[i] = (line[i] + a) & 255
        elif f == 2: line[i] = (line[i] + b) & 255
        elif f == 3: line[i] = (line[i] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    rows.append(line)
    prev = line
assert w >= 800 and h >= 500, f"{path}: {w}x{h} is smaller than the window"
colours, skin = set(), 0
for y in range(h // 4, 3 * h // 4, 2):
    for x in range(w // 3, 2 * w // 3, 2):
        r, g, b = rows[y][x * bpp:x * bpp + 3]
        colours.add((r >> 3, g >> 3, b >> 3))
        if r > g > b and r > 90 and r - b > 30:
            skin += 1
print(f"{path}: {w}x{h}, {len(colours)} colours and {skin} skin-toned samples in the viewport")
assert len(colours) > 50, "the viewport is nearly uniform"
assert skin > 200, "no lit hand in the viewport"
