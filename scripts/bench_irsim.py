#!/usr/bin/env python3
"""IR-SIM's step rate beside rescue_sim.gym's (issue 20), in IR-SIM's own venv: a 50 x 50 m world
with 12 rectangular obstacles, N omnidirectional disc robots of radius 0.8 m, each with a 2D
lidar of 360 beams and 10 m range (IR-SIM's `lidar2d`, against its obstacles and the other
robots), driving toward one goal ('dash'), step 0.1 s, headless; best of 3 runs of 2,000 steps
(with lidars, fewer for many robots: 2,000 / 500 / 200 / 50 steps for 1 / 4 / 16 / 64 robots).
IR-SIM simulates kinematics (no physics engine), shapely geometry for collisions and lidar.

    bash scripts/bench_peers.sh
"""
import random
import sys
import tempfile
import time
from pathlib import Path

import irsim

LIDAR_STEPS = {1: 2000, 4: 500, 16: 200, 64: 50}

# A robot's `lidar2d` as both IR-SIM benchmarks give it (360 beams over 360 degrees, 10 m),
# under its robot entry (`scripts/bench_irsim_floor.py` imports it).
LIDAR_YAML = [
    "    sensors:",
    "      - name: 'lidar2d'",
    "        range_min: 0",
    "        range_max: 10",
    "        angle_range: 6.283",
    "        number: 360",
]


def world(n, lidar):
    rng = random.Random(1)
    lines = [
        "world:",
        "  height: 50",
        "  width: 50",
        "  step_time: 0.1",
        "  sample_time: 0.1",
        "  collision_mode: 'unobstructed'",
        "robot:",
        f"  - number: {n}",
        "    distribution: {name: 'random', range_low: [2, 2, -3.14], range_high: [48, 48, 3.14]}",
        "    kinematics: {name: 'omni'}",
        "    shape: {name: 'circle', radius: 0.8}",
        "    behavior: {name: 'dash'}",
        "    vel_max: [1, 1]",
        "    goal: [25, 25, 0]",
    ]
    if lidar:
        lines += LIDAR_YAML
    lines.append("obstacle:")
    for _ in range(12):
        x, y = rng.uniform(5, 45), rng.uniform(5, 45)
        lines += [
            "  - shape: {name: 'rectangle', length: 4, width: 2}",
            f"    state: [{x:.1f}, {y:.1f}, 0]",
        ]
    return "\n".join(lines) + "\n"


def main():
    scale = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    print("| IR-SIM 2.12.0, 50 x 50 m, 12 obstacles | robots | steps/s, 360-beam lidar | steps/s, no lidar |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for n in [1, 4, 16, 64]:
            rates = []
            for lidar in [True, False]:
                p = Path(d) / f"w{n}{lidar}.yaml"
                p.write_text(world(n, lidar))
                best = 0.0
                steps = max(10, int(scale * (LIDAR_STEPS[n] if lidar else 2000)))
                for rep in range(3):
                    env = irsim.make(str(p), headless=True, seed=rep + 1, log_level="ERROR")
                    t = time.perf_counter()
                    for _ in range(steps):
                        env.step()
                    best = max(best, steps / (time.perf_counter() - t))
                    env.end(0) if hasattr(env, "end") else None
                rates.append(best)
            print(f"| | {n} | {rates[0]:,.1f} | {rates[1]:,.1f} |", flush=True)


if __name__ == "__main__":
    main()
