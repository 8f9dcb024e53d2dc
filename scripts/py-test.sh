#!/usr/bin/env bash
# Builds the wheel (scripts/wheel.sh), installs it with the pinned test dependencies into
# target/py-test, and runs the Python tests (python/tests) against the CLI of
# `cargo build --release`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/wheel.sh --quiet
VENV="${RESCUE_SIM_PY_TEST_VENV:-target/py-test}"
REQ=scripts/py-test-requirements.txt
if ! "$VENV/bin/python" -c "import pytest, numpy" 2>/dev/null \
    || [ "$(cat "$VENV/.requirements" 2>/dev/null)" != "$(sha256sum "$REQ")" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
    sha256sum "$REQ" > "$VENV/.requirements"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/rescue_sim-*.whl
cargo build --release --locked --quiet
RESCUE_SIM_BIN="$PWD/target/release/rescue-sim" "$VENV/bin/python" -m pytest -q python/tests "$@"
