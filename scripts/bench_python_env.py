#!/usr/bin/env python3
"""Step rates of rescue_sim.gym, one process, no recording: RescueEnv on the paper map and
RescueParallelEnv on generated `crowd` floors of 4, 16 and 64 robots, each with the default
360-beam lidar and without it; random actions, 2,000 steps (resets included), best of 3.

    python scripts/bench_python_env.py   (needs target/release/rescue-sim for `generate`)
"""
import subprocess
import tempfile
import time
from pathlib import Path

import rescue_sim as rs
from rescue_sim.gym import RescueEnv, RescueParallelEnv

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "rescue-sim"
STEPS = 2000


def rate(env, parallel):
    best = 0.0
    for rep in range(3):
        if parallel:
            env.reset(seed=rep + 1)
            t = time.perf_counter()
            for _ in range(STEPS):
                if not env.agents:
                    env.reset()
                env.step({a: env.action_space(a).sample() for a in env.agents})
        else:
            env.reset(seed=rep + 1)
            t = time.perf_counter()
            for _ in range(STEPS):
                _, _, te, tr, _ = env.step(env.action_space.sample())
                if te or tr:
                    env.reset()
        best = max(best, STEPS / (time.perf_counter() - t))
    return best


print("| environment | floor | robots | steps/s, 360-beam lidar | steps/s, no lidar |")
print("|---|---|---|---|---|")
paper = rs.Scenario.paper()
plans = paper.solve()
print(f"| RescueEnv (one robot driven) | paper | 2 | {rate(RescueEnv(paper, plans=plans), False):,.0f} | "
      f"{rate(RescueEnv(paper, plans=plans, lidar=False), False):,.0f} |")
with tempfile.TemporaryDirectory() as d:
    for n in [4, 16, 64]:
        subprocess.run([str(BIN), "generate", "crowd", "--robots", str(n), "--seed", "1", "--out", d],
                       check=True, capture_output=True)
        toml = next(p for p in Path(d).glob(f"*n{n}*.toml"))
        scn = rs.Scenario.load(toml)
        pl = scn.solve()
        a = rate(RescueParallelEnv(scn, plans=pl), True)
        b = rate(RescueParallelEnv(scn, plans=pl, lidar=False), True)
        print(f"| RescueParallelEnv (every robot an agent) | {toml.stem} | {n} | {a:,.0f} | {b:,.0f} |")
