"""A random policy for 1,000 steps of each environment, printing the step rate (trains nothing).

    python python/examples/random_policy.py [SCENARIO.toml]
"""
import sys
import time

import rescue_sim as rs
from rescue_sim.gym import RescueEnv, RescueParallelEnv

scn = rs.Scenario.load(sys.argv[1]) if len(sys.argv) > 1 else rs.Scenario.paper()

env = RescueEnv(scn, robot=scn.robots[0])
obs, info = env.reset(seed=1)
t, steps, episodes = time.perf_counter(), 0, 0
while steps < 1000:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    steps += 1
    if terminated or truncated:
        episodes += 1
        obs, info = env.reset()
print(f"RescueEnv ({scn.name}, {len(scn.robots)} robots): {steps / (time.perf_counter() - t):,.0f} steps/s, {episodes} episodes ended")

team = RescueParallelEnv(scn)
obs, infos = team.reset(seed=1)
t, steps = time.perf_counter(), 0
while steps < 1000:
    if not team.agents:
        obs, infos = team.reset()
    obs, rewards, terms, truncs, infos = team.step({a: team.action_space(a).sample() for a in team.agents})
    steps += 1
print(f"RescueParallelEnv ({len(scn.robots)} agents): {steps / (time.perf_counter() - t):,.0f} team steps/s")
