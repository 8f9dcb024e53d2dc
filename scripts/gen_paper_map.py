#!/usr/bin/env python3
"""Writes maps/paper.txt: the paper's damaged building, 90 m x 52 m inside, 1 m cells.

World frame: metres, x right, y up. The map's lower-left corner is at ORIGIN (see paper.toml).
Rectangles are [x0, x1) x [y0, y1) in world metres. Run from the repository root.
"""
ORIGIN = (-8, -1)          # map lower-left corner in world metres
W, H = 105, 54             # cells: x in [-8, 97), y in [-1, 53)

walls = [
    # map border
    (-8, -7, -1, 53), (96, 97, -1, 53), (-8, 97, -1, 0), (-8, 97, 52, 53),
    # building outer walls (1 m thick, outside the 90 x 52 interior); doors cut below
    (-1, 0, -1, 53), (90, 91, -1, 53),
    # what is left of the interior walls after the damage
    (20, 52, 26, 27),      # long east-west wall through the middle, open at both ends
    (75, 76, 0, 10),       # partition of the exit hall, south part
    (75, 76, 20, 30),      # partition of the exit hall, north part (door y 10..20)
    (52, 53, 36, 52),      # north rooms: west wall
    (66, 67, 40, 52),      # north rooms: partition
    # rubble
    (26, 29, 35, 40),      # on robot 2's way to victim 2
    (38, 44, 14, 18),      # south of the middle wall
    (8, 12, 10, 16),       # south-west
    (60, 64, 28, 31),      # north of victim 1
    (79, 82, 24, 28),      # exit hall, between the Fig. 6 starts and the door
    (82, 86, 4, 7),        # exit hall, south of the exit
    (56, 60, 44, 47),      # north room
]
doors = [
    (-1, 0, 31, 43),       # west entrance (robots come in here)
    (90, 91, 6, 16),       # east exit
]

grid = [['.'] * W for _ in range(H)]

def fill(x0, x1, y0, y1, ch):
    for y in range(y0, y1):
        for x in range(x0, x1):
            c, r = x - ORIGIN[0], y - ORIGIN[1]
            if 0 <= c < W and 0 <= r < H:
                grid[r][c] = ch

for rect in walls:
    fill(*rect, '#')
for rect in doors:
    fill(*rect, '.')
# keep the map border closed
for r in range(H):
    grid[r][0] = grid[r][W - 1] = '#'
for c in range(W):
    grid[0][c] = grid[H - 1][c] = '#'

with open('maps/paper.txt', 'w') as f:
    for r in reversed(range(H)):   # first line is the top of the map
        f.write(''.join(grid[r]) + '\n')
