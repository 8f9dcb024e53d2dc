#!/usr/bin/env python3
"""POGEMA's step rate beside rescue_sim.gym's (issue 20), in POGEMA's own venv (it pins an older
gymnasium): a 64 x 64 grid world of obstacle density 0.3, observation radius 5, random actions,
2,000 steps (resets included), best of 3, for 1, 4, 16 and 64 agents; the actions are drawn
before the clock starts, as scripts/bench_python_env.py does. POGEMA simulates agents
moving a cell a step on a grid, with no physics, sensors or noise.

    bash scripts/bench_peers.sh
"""
import time

import numpy as np
from pogema import GridConfig, pogema_v0

STEPS = 2000
print("| POGEMA 1.4.0, 64 x 64, obs radius 5 | agents | steps/s |")
print("|---|---|---|")
for n in [1, 4, 16, 64]:
    best = 0.0
    for rep in range(3):
        env = pogema_v0(grid_config=GridConfig(num_agents=n, size=64, density=0.3, seed=rep + 1,
                                               obs_radius=5, max_episode_steps=256))
        env.reset()
        acts = np.random.default_rng(7).integers(0, env.action_space.n, (STEPS, n)).tolist()
        t = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if all(term) or all(trunc):
                env.reset()
        best = max(best, STEPS / (time.perf_counter() - t))
    print(f"| | {n} | {best:,.0f} |")
