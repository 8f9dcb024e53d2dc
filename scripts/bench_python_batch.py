#!/usr/bin/env python3
"""`Scenario.batch` from Python against `rescue-sim batch`, interleaved in one run.

Both solve the paper scenario's plans and run the same seeds on the same threads, headless;
each is timed from the call to its result (the CLI as a process: start-up, solving, missions,
summary). Usage: python scripts/bench_python_batch.py [SEEDS] [ROUNDS]
"""
import subprocess
import sys
import time
from pathlib import Path

import rescue_sim as rs

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "rescue-sim"
seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 400
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
py, cli = [], []
for _ in range(rounds):
    t = time.perf_counter()
    recs = rs.Scenario.paper().batch(seeds=seeds, jobs=2)
    py.append(time.perf_counter() - t)
    assert len(recs) == seeds
    t = time.perf_counter()
    subprocess.run([str(BIN), "batch", "--seeds", str(seeds), "--jobs", "2"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cli.append(time.perf_counter() - t)
py.sort()
cli.sort()
mp, mc = py[len(py) // 2], cli[len(cli) // 2]
print(f"| paper, {seeds} seeds, 2 threads | {seeds / mc:.1f} | {seeds / mp:.1f} | {mp / mc:.3f} |")
