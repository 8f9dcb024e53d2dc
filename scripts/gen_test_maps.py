#!/usr/bin/env python3
"""Writes the project's test layouts into maps/ (run from the repository root).

corridor.txt: two 12 m x 12 m rooms joined by a 40 m corridor, 5 m wide, with one alcove
              half way along its north side; the exit is in the west room.
door.txt:     two rooms 20 m x 20 m side by side, one 5 m door between them; the exit is at
              the end of a short hall off the south room wall... (see door.toml)
office.txt:   an 80 m x 44 m office floor: rooms off a central corridor, 4 m doors, two exits.
"""

def render(w, h, walls, doors, path):
    g = [['.'] * w for _ in range(h)]
    def fill(x0, x1, y0, y1, ch):
        for y in range(max(0, y0), min(h, y1)):
            for x in range(max(0, x0), min(w, x1)):
                g[y][x] = ch
    fill(0, w, 0, h, '#')
    for r in walls:   # here: free rectangles carved out of solid rock
        fill(*r, '.')
    for r in doors:   # solid rectangles put back
        fill(*r, '#')
    with open(path, 'w') as f:
        for y in reversed(range(h)):
            f.write(''.join(g[y]) + '\n')

# corridor: x 0..66, y 0..16; rooms x 1..13 and 53..65 (y 1..13); corridor y 4..9 (5 m)
render(66, 18,
       [(1, 13, 1, 13), (53, 65, 1, 13), (13, 53, 4, 9), (30, 36, 9, 15)],
       [],
       'maps/corridor.txt')

# door: two rooms x 1..21 and 22..42, y 1..21, wall x 21..22 with door y 8..13;
# a hall south of the east room leads to the exit.
render(43, 30,
       [(1, 21, 8, 28), (22, 42, 8, 28), (21, 22, 15, 20), (28, 36, 1, 8)],
       [],
       'maps/door.txt')

# office: 80 x 44 m inside a 1 m wall; corridor y 19..25 along x; rooms north and south,
# 4 m doors; exits at both corridor ends.
W, H = 82, 46
free = [(1, 81, 19, 26)]                      # corridor 7 m wide
for k in range(5):
    x0 = 1 + k * 16
    free.append((x0, x0 + 15, 27, 45))        # north rooms
    free.append((x0, x0 + 15, 1, 18))         # south rooms
    free.append((x0 + 5, x0 + 9, 26, 27))     # north door
    free.append((x0 + 6, x0 + 10, 18, 19))    # south door
free.append((0, 1, 20, 25))                   # west exit opening
free.append((81, 82, 20, 25))                 # east exit opening
render(W, H, free, [(30, 34, 33, 37), (52, 56, 6, 10)], 'maps/office.txt')
