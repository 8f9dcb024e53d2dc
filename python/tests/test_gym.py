"""rescue_sim.gym: the environments pass Gymnasium's and PettingZoo's own API checks, reset
reproduces a run bit for bit, and the grid actions are the MDP's action codes (driving the
solved policy picks up the victim and brings it out, with the rewards documented)."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import rescue_sim as rs
from rescue_sim.gym import RescueEnv, RescueParallelEnv


@pytest.mark.parametrize("action", ["velocity", "grid"])
def test_rescue_env_passes_gymnasiums_checker(action):
    check_env(RescueEnv(action=action), skip_render_check=True)


def test_parallel_env_passes_pettingzoos_api_test():
    parallel_api_test(RescueParallelEnv(), num_cycles=300)
    parallel_api_test(RescueParallelEnv(rs.Scenario.load(rs_maps("office.toml")), action="grid"), num_cycles=100)


def rs_maps(name):
    from pathlib import Path

    return Path(__file__).resolve().parents[2] / "maps" / name


def run(env, seed, actions):
    o, _ = env.reset(seed=seed)
    out = [o]
    for a in actions:
        o, r, te, tr, _ = env.step(a)
        out.append((o, r, te, tr))
        if te or tr:
            break
    return out


def same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def test_reset_with_a_seed_reproduces_the_run_bit_for_bit():
    env = RescueEnv()
    acts = [env.action_space.sample() for _ in range(300)]
    a, b = run(env, 7, acts), run(env, 7, acts)
    assert same(a, b)
    c = run(env, 8, acts)
    assert not same(a, c)
    # Without a seed, reset draws the mission's seed from the env's own generator.
    env.reset(seed=1)
    _, info = env.reset()
    assert isinstance(info["seed"], int)


def test_driving_the_solved_policy_rescues_the_victim_with_the_rewards_documented():
    scn = rs.Scenario.paper()
    plans = scn.solve()
    env = RescueEnv(scn, robot="r1", action="grid", plans=plans)
    o, _ = env.reset(seed=2)
    h, w = plans.shape
    ox, oy = plans.origin
    res = plans.resolution
    rewards, bonus = [], []
    for goal in ["v1", "exit"]:
        pol = plans.policy(goal)
        for _ in range(5000):
            x, y = o["position"]
            a = int(pol[h - 1 - int((y - oy) / res), int((x - ox) / res)])
            o, r, te, tr, info = env.step(max(a, 0))
            rewards.append(r)
            if r > 0:
                bonus.append((goal, o["carried"]))
            if te or tr or (goal == "v1" and o["carried"] == 1):
                break
    assert not tr and te, "out through the exit: terminated"
    assert bonus == [("v1", 1), ("exit", 0)]
    # A step costs 0.1 (1 a simulated second); a pick-up and a rescue give 10 each.
    assert sum(r < 0 for r in rewards) == len(rewards) - 2
    assert all(abs(r + 0.1) < 1e-9 for r in rewards if r < 0)
    assert sorted(r for r in rewards if r > 0) == pytest.approx([9.9, 9.9])


def test_registered_ids_and_options():
    e = gymnasium.make("rescue_sim/RescueGrid-v0")
    assert e.action_space == gymnasium.spaces.Discrete(4)
    e.reset(seed=1)
    e = gymnasium.make("rescue_sim/Rescue-v0", robot="r2", lidar=False)
    o, _ = e.reset(seed=1)
    assert "lidar" not in o and set(o) == {"position", "velocity", "goal", "carried"}
    with pytest.raises(ValueError, match="no robot 'r9'"):
        RescueEnv(robot="r9")
    with pytest.raises(ValueError, match="action"):
        RescueEnv(action="teleport")
    env = RescueEnv()
    env.reset(seed=1)
    o, *_ = env.step(np.array([100.0, 0.0], np.float32))  # scaled down to the top speed
    assert env.observation_space.contains(o)


def test_a_bad_velocity_clip_raises_instead_of_panicking():
    # Regression (review of session 7): a negative or NaN clip reached f64::clamp, which panics.
    from rescue_sim._core import Mission

    scn = rs.Scenario.paper()
    m = Mission(scn, scn.solve(), [], 1, False)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="vclip"):
            m.observe(0, bad)
    floats, carried, exited, *_ = m.observe(0, 2.0)
    assert len(floats) == 6 * 4 and carried == 0 and not exited
