# Three hand-drawn maps no navrl run has trained or been tuned on: a warehouse with 0.7 m
# aisles, an office, a pillar field. `python3 draw.py` in this folder rewrites the PGM and
# YAML files (ROS map_server format, 5 cm cells, no stored pairs: the experiment generates
# reachable ones).
res = 0.05
def write(name, w_m, h_m, rects):
    W, H = round(w_m / res), round(h_m / res)
    img = [[254] * W for _ in range(H)]
    def fill(x0, y0, x1, y1):
        for j in range(round(y0 / res), round(y1 / res)):
            for i in range(round(x0 / res), round(x1 / res)):
                if 0 <= i < W and 0 <= j < H:
                    img[H - 1 - j][i] = 0  # PGM rows run top-down
    t = 0.1
    fill(0, 0, w_m, t); fill(0, h_m - t, w_m, h_m); fill(0, 0, t, h_m); fill(w_m - t, 0, w_m, h_m)
    for r in rects:
        fill(*r)
    with open(name + '.pgm', 'wb') as f:
        f.write(b'P5\n%d %d\n255\n' % (W, H))
        f.write(bytes(v for row in img for v in row))
    with open(name + '.yaml', 'w') as f:
        f.write(f"image: {name}.pgm\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n")

# Warehouse 12 x 9 m: five double shelf rows (0.8 m deep) with 0.7 m aisles, two blocks
# separated by a 1.2 m cross aisle, 1.0 m end aisles; a pallet stack in the loading area.
shelves = []
x = 1.0
for k in range(6):
    for (y0, y1) in [(1.0, 4.0), (5.2, 8.0)]:
        shelves.append((x, y0, x + 0.8, y1))
    x += 0.8 + 0.7
shelves.append((10.2, 2.0, 11.0, 2.8))
write('warehouse', 12.0, 9.0, shelves)

# Office 14 x 8 m: a 1.4 m corridor along the middle, three rooms each side with 0.8 m
# doors, a desk island in two rooms.
walls = []
cy0, cy1 = 3.3, 4.7
for (y0, y1) in [(cy0 - 0.1, cy0), (cy1, cy1 + 0.1)]:
    # corridor walls with doors at each room's middle
    doors = [2.2, 6.8, 11.4]
    xs = [0.0]
    for d in doors:
        xs += [d - 0.4, d + 0.4]
    xs.append(14.0)
    for a, b in zip(xs[0::2], xs[1::2]):
        walls.append((a, y0, b, y1))
for xw in [4.6, 9.2]:
    walls.append((xw, 0.0, xw + 0.1, cy0))
    walls.append((xw, cy1, xw + 0.1, 8.0))
walls += [(1.5, 1.0, 3.0, 1.8), (7.5, 5.8, 8.5, 6.8), (12.0, 5.5, 12.4, 7.0)]
write('office', 14.0, 8.0, walls)

# A pillar field 10 x 10 m: 0.3 m pillars on a jittered 0.9 m lattice (gaps 0.45-0.75 m),
# with a few crates; seeded.
import random
rng = random.Random(7)
rects = []
y = 1.0
while y < 9.0:
    x = 1.0
    while x < 9.0:
        if rng.random() < 0.8:
            jx, jy = rng.uniform(-0.075, 0.075), rng.uniform(-0.075, 0.075)
            rects.append((x + jx, y + jy, x + jx + 0.3, y + jy + 0.3))
        x += 0.9
    y += 0.9
write('pillars', 10.0, 10.0, rects)
