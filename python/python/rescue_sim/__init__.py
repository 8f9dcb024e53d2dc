"""rescue-sim from Python: plan (grid MDPs, value iteration) and simulate (Rapier) rescue robots.

    import rescue_sim
    scn = rescue_sim.Scenario.paper().with_set({"sim.noise": "gaussian"})
    plans = scn.solve()
    v1 = plans.values("v1")            # numpy float64 (H, W), row 0 the top row, NaN at walls
    report = scn.run(seed=1)           # the dict of `rescue-sim run --json`
    records = scn.batch(seeds=100)     # the lines of `rescue-sim batch --records`, as dicts

Errors raise ValueError (bad input) or OSError (files) with the command line's messages.
"""

from ._core import Plans, Scenario, __version__

__all__ = ["Plans", "Scenario", "__version__"]
