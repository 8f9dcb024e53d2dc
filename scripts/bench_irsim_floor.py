#!/usr/bin/env python3
"""IR-SIM on issue 19's floor: its real-time factor with 360-beam lidars and its fog map.

IR-SIM 2.12.0 (in its own venv: `bash scripts/bench_peers.sh` makes it) on den520d (MovingAI,
256 x 257 cells of 1 m, vendored in tests/data/maps/movingai/), given to IR-SIM as its obstacle
map (an image, black = wall), with 16 omnidirectional disc robots of radius 0.8 m at seeded
random free cells, each driving to a seeded random free goal ('dash', 1 m/s), each with IR-SIM's
`lidar2d` of 360 beams over 360 degrees and 10 m, and the world's fog map (the map revealed by
the lidars' line of sight: IR-SIM's nearest peer of a belief map). Step 0.1 s (a scan a step,
10 Hz), headless. IR-SIM's simulated time is capped: it runs STEPS steps (default 50: 5 s
simulated), best of 3, and the real-time factor is simulated time over wall time.

The rescue-sim side is `rescue-sim bench sensing`'s den520d row (the same floor, 16 robots,
360 beams, 10 m, 10 Hz; Rapier discs, noise, the monitor and the team's planning, and the
belief map); this script prints both and their ratio when given rescue-sim's binary.

    target/irsim-venv/bin/python scripts/bench_irsim_floor.py [STEPS] [--rescue-sim target/release/rescue-sim]
"""
import argparse
import random
import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import irsim
import matplotlib

from bench_irsim import LIDAR_YAML

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MAP = ROOT / "tests/data/maps/movingai/den520d.map"


def load_movingai(path):
    lines = path.read_text().splitlines()
    h = int(lines[1].split()[1])
    w = int(lines[2].split()[1])
    rows = lines[4 : 4 + h]
    # MovingAI: '.' and 'G' are passable, everything else is not; row 0 is the top.
    return np.array([[c in ".G" for c in r[:w]] for r in rows], dtype=bool)


def world_yaml(png, w, h, starts, goals):
    lines = [
        "world:",
        f"  height: {h}",
        f"  width: {w}",
        "  step_time: 0.1",
        "  sample_time: 0.1",
        "  collision_mode: 'unobstructed'",
        f"  obstacle_map: '{png}'",
        "  fog_map: true",
        "robot:",
    ]
    for s, g in zip(starts, goals):
        lines += [
            "  - number: 1",
            "    kinematics: {name: 'omni'}",
            "    shape: {name: 'circle', radius: 0.8}",
            "    behavior: {name: 'dash'}",
            "    vel_max: [1, 1]",
            f"    state: [{s[0]}, {s[1]}, 0]",
            f"    goal: [{g[0]}, {g[1]}, 0]",
        ] + LIDAR_YAML
    return "\n".join(lines) + "\n"


def ours(binary):
    out = subprocess.run([binary, "bench", "sensing"], capture_output=True, text=True).stdout
    m = re.search(r"^\| den520d \(auto layout, 2 exits\) \| 16 \| \d+ \| (\d+) \| (\d+) \|", out, re.M)
    return (int(m.group(1)), int(m.group(2))) if m else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("steps", nargs="?", type=int, default=50)
    ap.add_argument("--rescue-sim")
    args = ap.parse_args()
    free = load_movingai(MAP)
    h, w = free.shape
    # Cell (col, row from the bottom) is free; centres in metres on 1 m cells.
    cells = [(c + 0.5, h - 1 - r + 0.5) for r in range(h) for c in range(w) if free[r, c]]
    rng = random.Random(1)
    # Starts at least 2 m apart (discs of 0.8 m), each with a goal of its own.
    starts = []
    while len(starts) < 16:
        p = rng.choice(cells)
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= 4 for q in starts):
            starts.append(p)
    goals = [rng.choice(cells) for _ in starts]
    with tempfile.TemporaryDirectory() as d:
        png = Path(d) / "den520d.png"
        mpimg.imsave(png, free.astype(np.float64), cmap="gray", vmin=0, vmax=1)
        yaml = Path(d) / "world.yaml"
        yaml.write_text(world_yaml(png, w, h, starts, goals))
        best = 0.0
        for rep in range(3):
            env = irsim.make(str(yaml), headless=True, seed=rep + 1, log_level="ERROR")
            t = time.perf_counter()
            for _ in range(args.steps):
                env.step()
            wall = time.perf_counter() - t
            best = max(best, args.steps * 0.1 / wall)
            print(f"IR-SIM run {rep + 1}: {args.steps} steps ({args.steps * 0.1:.1f} s simulated) in {wall:.2f} s", flush=True)
    print(f"IR-SIM 2.12.0, den520d, 16 robots, 360-beam lidars, fog map: real-time factor {best:.3f} (best of 3)")
    if args.rescue_sim:
        r = ours(args.rescue_sim)
        if r:
            print(f"rescue-sim, den520d, 16 robots, 360-beam lidars (bench sensing): real-time factor {r[1]} (without lidars {r[0]})")
            print(f"ratio of real-time factors, rescue-sim / IR-SIM: {r[1] / best:,.0f}x")


if __name__ == "__main__":
    main()
