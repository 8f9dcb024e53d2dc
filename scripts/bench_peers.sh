#!/usr/bin/env bash
# The peers of issue 20's step rates, each in a venv of its own under target/ (not run by CI):
# POGEMA 1.4.0 (scripts/bench_pogema.py) and IR-SIM 2.12.0 (scripts/bench_irsim.py), beside
# scripts/bench_python_env.py's rates of rescue_sim.gym (run that in the venv of
# scripts/py-test.sh); and issue 19's real-time factors on den520d with lidars
# (scripts/bench_irsim_floor.py).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=target/pogema-venv
if ! "$VENV/bin/python" -c "import pogema" 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "pogema==1.4.0"
fi
"$VENV/bin/python" scripts/bench_pogema.py
VENV=target/irsim-venv
if ! "$VENV/bin/python" -c "import irsim" 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "ir-sim==2.12.0"
fi
MPLBACKEND=Agg "$VENV/bin/python" scripts/bench_irsim.py 2>&1 | grep -v "backend"
# Issue 19's side by side: IR-SIM on den520d with 16 lidars and its fog map, against
# `rescue-sim bench sensing`'s den520d row (the release binary, built by the first README command).
MPLBACKEND=Agg "$VENV/bin/python" scripts/bench_irsim_floor.py --rescue-sim target/release/rescue-sim 2>&1 | grep -v "backend"
