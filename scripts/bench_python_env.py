#!/usr/bin/env python3
"""Step rates of rescue_sim.gym, one process, no recording: RescueEnv on the paper map (with the
paper's two robots, one driven, and with one robot alone) and RescueParallelEnv on generated
`crowd` floors of 4, 16 and 64 robots, each with the default 360-beam lidar and without it;
2,000 steps (resets included) of uniformly random actions, best of 3. The actions are drawn
before the clock starts, so that the rate is the environment's and not gymnasium's sampler's
(`Box.sample()` alone costs about 15 us a call here); scripts/bench_pogema.py does the same.

    python scripts/bench_python_env.py   (needs target/release/rescue-sim for `generate`)
"""
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import rescue_sim as rs
from rescue_sim.gym import RescueEnv, RescueParallelEnv

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "rescue-sim"
STEPS = 2000


def actions(space, n):
    """`n` uniformly random actions of a velocity `Box`, drawn at once."""
    rng = np.random.default_rng(7)
    return rng.uniform(space.low, space.high, (n,) + space.shape).astype(np.float32)


def rate(env, parallel):
    best = 0.0
    for rep in range(3):
        if parallel:
            env.reset(seed=rep + 1)
            agents = list(env.possible_agents)
            acts = actions(env.action_space(agents[0]), STEPS * len(agents)).reshape(STEPS, len(agents), 2)
            t = time.perf_counter()
            for s in range(STEPS):
                if not env.agents:
                    env.reset()
                row = acts[s]
                env.step({a: row[k] for k, a in enumerate(agents) if a in env.agents})
        else:
            env.reset(seed=rep + 1)
            acts = actions(env.action_space, STEPS)
            t = time.perf_counter()
            for a in acts:
                _, _, te, tr, _ = env.step(a)
                if te or tr:
                    env.reset()
        best = max(best, STEPS / (time.perf_counter() - t))
    return best


print("| environment | floor | robots | steps/s, 360-beam lidar | steps/s, no lidar |")
print("|---|---|---|---|---|")
paper = rs.Scenario.paper()
plans = paper.solve()
# One robot alone on the paper map: it goes for both victims (planned coordination, optimal
# assignment: the paper's reactive rule serves one victim a robot).
alone = paper.with_set({
    "robots": [{"name": "r1", "start": [5.0, 38.0], "radius": 0.8}],
    "tasks.assignment": "optimal",
    "sim.coordination": "planned",
})
alone_plans = alone.solve()
print(f"| RescueEnv (the robot driven) | paper, one robot | 1 | {rate(RescueEnv(alone, plans=alone_plans), False):,.0f} | "
      f"{rate(RescueEnv(alone, plans=alone_plans, lidar=False), False):,.0f} |")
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
