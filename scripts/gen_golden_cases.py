#!/usr/bin/env python3
"""Writes the generated golden missions of tests/golden_missions.rs into tests/data/golden/.

Each case is a floor of a family from `rescue-sim generate` with 2 to 32 robots, some made
optimal or greedy with capacity above 1, plus random events (collapses, clears, victims found
late, a robot failure) drawn from a fixed seed, so the files are the same on every run.

    cargo build --release && python3 scripts/gen_golden_cases.py target/release/rescue-sim
"""
import random
import re
import subprocess
import sys
from pathlib import Path

# (family, floor seed, robots, assignment, capacity, events)
CASES = [
    ("corridor", 11, 2, "manual", 1, False),
    ("corridor", 12, 6, "optimal", 2, True),
    ("corridor", 13, 24, "optimal", 1, True),
    ("rooms", 21, 4, "greedy", 1, True),
    ("rooms", 22, 12, "optimal", 3, True),
    ("rooms", 23, 32, "optimal", 1, False),
    ("warehouse", 31, 8, "optimal", 1, True),
    ("warehouse", 32, 16, "greedy", 2, True),
    ("crowd", 41, 8, "optimal", 1, True),
    ("crowd", 42, 3, "manual", 1, True),
    ("dead-end", 51, 2, "manual", 1, False),
    ("dead-end", 52, 2, "optimal", 1, True),
]


def free_cells(map_text, margin=2):
    rows = map_text.splitlines()
    h = len(rows)
    out = []
    for r, line in enumerate(rows):
        y = h - 1 - r
        for x, c in enumerate(line):
            if c != ".":
                continue
            # Two cells of free space around it, so that most are admissible.
            ok = all(
                0 <= r + dy < h
                and 0 <= x + dx < len(rows[r + dy])
                and rows[r + dy][x + dx] == "."
                for dy in range(-margin, margin + 1)
                for dx in range(-margin, margin + 1)
            )
            if ok:
                out.append((x + 0.5, y + 0.5))
    # A narrow floor (a one-lane dead end) has no cell that clear: take what it has.
    return out if out or margin == 0 else free_cells(map_text, margin - 1)


def events(rng, cells, robots):
    out = []
    rects = []
    for _ in range(rng.randint(1, 3)):
        cx, cy = rng.choice(cells)
        w, h = rng.randint(1, 5), rng.randint(1, 5)
        r = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
        t = round(rng.uniform(0.5, 120.0), 1)
        out.append(f'time = {t}\nkind = "collapse"\nrect = [{r[0]:.2f}, {r[1]:.2f}, {r[2]:.2f}, {r[3]:.2f}]')
        rects.append((t, r))
    for t, r in rects:
        if rng.random() < 0.5:
            t2 = round(t + rng.uniform(1.0, 100.0), 1)
            out.append(f'time = {t2}\nkind = "clear"\nrect = [{r[0]:.2f}, {r[1]:.2f}, {r[2]:.2f}, {r[3]:.2f}]')
    for j in range(rng.randint(0, 2)):
        vx, vy = rng.choice(cells)
        t = round(rng.uniform(1.0, 150.0), 1)
        out.append(
            f'time = {t}\nkind = "victim"\nname = "late{j}"\nposition = [{vx:.2f}, {vy:.2f}]\n'
            f"priority = {rng.randint(0, 2)}\nreport_delay = {rng.choice([0.0, 5.0])}"
        )
    if rng.random() < 0.5:
        t = round(rng.uniform(1.0, 150.0), 1)
        out.append(f'time = {t}\nkind = "robot_failure"\nrobot = "r{rng.randint(1, robots)}"')
    return "".join(f"\n[[events]]\n{e}\n" for e in out)


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else "target/release/rescue-sim"
    out = Path(__file__).resolve().parent.parent / "tests/data/golden"
    out.mkdir(parents=True, exist_ok=True)
    for family, seed, robots, assignment, capacity, with_events in CASES:
        subprocess.run(
            [binary, "generate", family, "--seed", str(seed), "--robots", str(robots), "-o", str(out)],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        name = f"{family}-s{seed}-n{robots}"
        path = out / f"{name}.toml"
        toml = path.read_text()
        map_text = (out / f"{name}.txt").read_text()
        if assignment != "manual":
            toml = re.sub(r'^victim = "v\d+"\n', "", toml, flags=re.M)
            toml = re.sub(r'^exit = ".*"\n', "", toml, flags=re.M)
            toml = toml.replace('assignment = "manual"', f'assignment = "{assignment}"')
            toml = toml.replace("[[robots]]\n", f"[[robots]]\ncapacity = {capacity}\n")
        rng = random.Random(seed * 1000 + robots)
        noise = rng.choice(["gaussian", "slip", "none"])
        toml = toml.replace("[sim]\n", f'[sim]\nnoise = "{noise}"\n')
        toml = re.sub(r"^time_limit = .*$", "time_limit = 5000", toml, flags=re.M)
        if with_events:
            toml += events(rng, free_cells(map_text), robots)
        header = (
            f"# Golden mission (tests/golden_missions.rs), made by scripts/gen_golden_cases.py:\n"
            f"# {family} seed {seed}, {robots} robots, {assignment} assignment, capacity {capacity}.\n"
        )
        path.write_text(header + toml)
        print(path)


if __name__ == "__main__":
    main()
