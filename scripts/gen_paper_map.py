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
    # Hall A / corridor wall, door x 6..16
    (0, 6, 30, 31), (16, 24, 30, 31),
    # Hall A / room B
    (24, 25, 30, 52),
    # rooms B, C / corridor, doors x 34..42 (room B) and 57..65 (room C)
    (24, 34, 30, 31), (42, 57, 30, 31), (65, 76, 30, 31),
    # room B / room C
    (52, 53, 30, 52),
    # room C, corridor / north-east hall, door y 42..48
    (75, 76, 15, 42), (75, 76, 48, 52),
    # north-east hall / south-east exit room
    (75, 90, 15, 16),
    # south rooms / corridor, doors x 10..18 and 44..52
    (0, 10, 14, 15), (18, 44, 14, 15), (52, 70, 14, 15),
    # south rooms: D | E, E | exit room
    (30, 31, 0, 14), (69, 70, 0, 14),
    # rubble (the damaged building)
    (28, 33, 20, 25),      # corridor, west
    (46, 50, 24, 30),      # corridor, by room B's door
    (79, 87, 35, 38),      # north-east hall, between the Fig. 6 starts and its door
    (36, 44, 45, 48),      # room B, north of victim 2
    (60, 66, 38, 44),      # room C
    (80, 84, 4, 8),        # exit room
]
doors = [
    (-1, 0, 31, 43),       # west entrance (robots come in here)
    (90, 91, 6, 14),       # east exit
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
