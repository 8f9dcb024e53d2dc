"""Gymnasium and PettingZoo environments on the real mission (Rapier, actuation noise, the
collision monitor): one step is one control tick (0.1 s by default).

- ``RescueEnv(scn, robot="r1", action="velocity"|"grid")``: a ``gymnasium.Env`` for one robot;
  the others follow their joint plan, which leaves the controlled robot out (their collision
  monitor keeps them off it).
- ``RescueParallelEnv(scn, action=...)``: a PettingZoo ``ParallelEnv`` for the whole team.

Observation (a dict): ``position`` (m), ``velocity`` (m/s), ``goal`` (the robot's next stop, its
next victim or its exit, minus its position; zero once outside), ``lidar`` (float32 ranges of the
``[sensing]`` lidar, the default 360-beam one when the scenario has none; ``lidar=False`` leaves
it out), ``carried`` (victims on board).

Action: ``"velocity"``, a world-frame velocity ``Box(2)`` within +-``sim.max_speed`` (a faster
one is scaled down); ``"grid"``, ``Discrete(4)``: 0 up (+y), 1 down, 2 left (-x), 3 right, at
``sim.max_speed`` (the MDP's action codes).

Reward per step, for the robot: ``-1`` per simulated second (``-0.1`` a tick), ``+10`` for each
victim it picks up, ``+10`` for each victim it brings out, ``-5`` for each contact (wall or
robot) it takes part in.

Episodes: ``terminated`` when the robot is out through an exit (its job done) or the mission
has ended by itself (every victim out, or a failure such as no joint plan); ``truncated`` at the
time limit or when the watchdog ends a stuck mission. ``reset(seed=...)`` gives the same run,
bit for bit, for the same seed and actions.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - the extra is documented
    raise ImportError("rescue_sim.gym needs gymnasium: pip install gymnasium pettingzoo") from e

from . import Scenario
from ._core import Mission

TIME_COST = -1.0  # per simulated second
PICKUP_REWARD = 10.0
RESCUE_REWARD = 10.0
CONTACT_PENALTY = -5.0

_GRID_MOVES = np.array([[0.0, 1.0], [0.0, -1.0], [-1.0, 0.0], [1.0, 0.0]])


def _scenario(scn: Optional[Scenario]) -> Scenario:
    if scn is None:
        return Scenario.paper()
    if isinstance(scn, (str, bytes)) or hasattr(scn, "__fspath__"):
        return Scenario.load(scn)
    return scn


class _Team:
    """The mission and the spaces of the driven robots."""

    def __init__(self, scn, names, action, lidar, plans):
        if action not in ("velocity", "grid"):
            raise ValueError(f"action must be 'velocity' or 'grid', got {action!r}")
        self.scn = _scenario(scn)
        self.plans = plans if plans is not None else self.scn.solve()
        self.mission = Mission(self.scn, self.plans, list(names), 1, lidar)
        self.names = list(names)
        self.index = {n: i for i, n in enumerate(self.mission.robots)}
        self.action = action
        self.lidar = lidar
        x0, y0, x1, y1 = self.mission.extent
        span = float(np.hypot(x1 - x0, y1 - y0))
        vmax = float(self.mission.max_speed)
        obs = {
            "position": spaces.Box(np.array([x0 - 1, y0 - 1], np.float32), np.array([x1 + 1, y1 + 1], np.float32), dtype=np.float32),
            # Rapier may overshoot the command a little (a push, noise): twice the top speed.
            "velocity": spaces.Box(-2 * vmax, 2 * vmax, (2,), np.float32),
            "goal": spaces.Box(-span - 1, span + 1, (2,), np.float32),
        }
        if lidar:
            beams, rng = self.mission.lidar_shape
            obs["lidar"] = spaces.Box(0.0, float(rng), (beams,), np.float32)
        self.caps = self.mission.capacities
        self.obs_spaces = {}
        for n in self.names:
            o = dict(obs)
            o["carried"] = spaces.Discrete(self.caps[self.index[n]] + 1)
            self.obs_spaces[n] = spaces.Dict(o)
        if action == "velocity":
            self.act_space = spaces.Box(-vmax, vmax, (2,), np.float32)
        else:
            self.act_space = spaces.Discrete(4)
        self.vmax = vmax
        self.tick_cost = TIME_COST * self.mission.dt

    def command(self, a) -> tuple[float, float]:
        if self.action == "grid":
            v = _GRID_MOVES[int(a)] * self.vmax
        elif isinstance(a, np.ndarray) and a.shape == (2,):
            v = a  # the common case, without a conversion
        else:
            v = np.asarray(a, dtype=np.float64).reshape(2)
        return (float(v[0]), float(v[1]))

    def observe(self, name) -> tuple[dict[str, Any], float, bool]:
        """The robot's observation, its reward for the last step and whether it is out."""
        k = self.index[name]
        floats, carried, exited, picked, rescued, contacts = self.mission.observe(k, 2 * self.vmax)
        a = np.frombuffer(floats, dtype=np.float32).copy()
        o = {"position": a[0:2], "velocity": a[2:4], "goal": a[4:6], "carried": min(carried, self.caps[k])}
        if self.lidar:
            o["lidar"] = a[6:]
        reward = self.tick_cost + PICKUP_REWARD * picked + RESCUE_REWARD * rescued + CONTACT_PENALTY * contacts
        return o, float(reward), exited


class RescueEnv(gymnasium.Env):
    """One robot of the team, driven by the agent; see the module's documentation."""

    metadata = {"render_modes": []}

    def __init__(self, scn=None, robot: str = "r1", action: str = "velocity", lidar: bool = True, plans=None):
        self._team = _Team(scn, [robot], action, lidar, plans)
        self.robot = robot
        self.observation_space = self._team.obs_spaces[robot]
        self.action_space = self._team.act_space
        self._done = True

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        mission_seed = int(self.np_random.integers(0, 2**63 - 1)) if seed is None else int(seed)
        self._team.mission.reset(mission_seed)
        self._done = False
        return self._team.observe(self.robot)[0], {"time_s": 0.0, "seed": mission_seed}

    def step(self, action):
        if self._done:
            raise RuntimeError("the episode is over: call reset()")
        t = self._team
        end = t.mission.step([t.command(action)])
        obs, reward, exited = t.observe(self.robot)
        truncated = bool(end is not None and end[1])
        terminated = bool(not truncated and (end is not None or exited))
        self._done = terminated or truncated
        info = {"time_s": t.mission.time}
        if end is not None:
            info["mission_success"] = end[0]
        return obs, float(reward), terminated, truncated, info


try:
    from pettingzoo import ParallelEnv
except ImportError:  # pragma: no cover - the extra is documented
    ParallelEnv = object


class RescueParallelEnv(ParallelEnv):
    """The whole team, each robot an agent; see the module's documentation."""

    metadata = {"render_modes": [], "name": "rescue_sim_parallel_v0"}

    def __init__(self, scn=None, action: str = "velocity", lidar: bool = True, plans=None):
        s = _scenario(scn)
        self._team = _Team(s, s.robots, action, lidar, plans)
        self.possible_agents = list(s.robots)
        self.agents = []
        self._seed_rng = np.random.default_rng()

    def observation_space(self, agent):
        return self._team.obs_spaces[agent]

    def action_space(self, agent):
        return self._team.act_space

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._seed_rng = np.random.default_rng(seed)
            mission_seed = int(seed)
        else:
            mission_seed = int(self._seed_rng.integers(0, 2**63 - 1))
        self._team.mission.reset(mission_seed)
        self.agents = list(self.possible_agents)
        obs = {a: self._team.observe(a)[0] for a in self.agents}
        return obs, {a: {"time_s": 0.0} for a in self.agents}

    def step(self, actions):
        t = self._team
        # Robots no longer agents (out, or the episode over) hold still.
        cmds = [t.command(actions[a]) if a in actions and a in self.agents else (0.0, 0.0) for a in t.names]
        end = t.mission.step(cmds)
        truncated = bool(end is not None and end[1])
        over = end is not None
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        for a in self.agents:
            obs[a], rew[a], exited = t.observe(a)
            trunc[a] = truncated
            term[a] = bool(not truncated and (over or exited))
            info[a] = {"time_s": t.mission.time}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, info


gymnasium.register(id="rescue_sim/Rescue-v0", entry_point="rescue_sim.gym:RescueEnv")
gymnasium.register(
    id="rescue_sim/RescueGrid-v0",
    entry_point="rescue_sim.gym:RescueEnv",
    kwargs={"action": "grid"},
)
