#!/usr/bin/env bash
# Builds the Python wheel of rescue-sim (python/: the `rescue_sim` package and its native
# module, pyo3 abi3 for CPython >= 3.10) into target/wheels/, with maturin from PyPI (pinned)
# in a venv of its own (target/py-venv). After `cargo build --release` it compiles only the
# bindings and pyo3's crates: the main crate is reused, same profile and features.
# Install it into your venv with: pip install target/wheels/rescue_sim-*.whl
set -euo pipefail
cd "$(dirname "$0")/.."
MATURIN_VERSION=1.16.0
VENV="${RESCUE_SIM_PY_VENV:-target/py-venv}"
if ! "$VENV/bin/maturin" --version 2>/dev/null | grep -q " ${MATURIN_VERSION}\$"; then
    echo "wheel: installing maturin==${MATURIN_VERSION} into $VENV" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "maturin==${MATURIN_VERSION}"
fi
rm -f target/wheels/rescue_sim-*.whl
"$VENV/bin/maturin" build --release --locked -m python/Cargo.toml --out target/wheels "$@"
