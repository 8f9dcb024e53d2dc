#!/usr/bin/env bash
# Installs what the tests need (the `rerun` CLI, for checking .rrd recordings; Chromium,
# ChromeDriver and Selenium, for the web viewer's browser test; maturin, numpy and pytest for
# the Python package) and runs them: clippy, the Rust tests, then the Python tests.
# Tests run in release: Rapier and value iteration are slow unoptimised.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-rerun-cli.sh
bash scripts/ensure-browser.sh
log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
# Lints first (release profile, so that it shares the build's dependency artifacts). The lints
# the project allows on purpose are in Cargo.toml's [lints.clippy], with the reasons.
cargo clippy --release --locked --workspace --all-targets -- -D warnings || { status=$?; echo "clippy: failed"; }
cargo test --release --locked "$@" 2>&1 | tee "$log" || status=$?
# The Python package: the wheel (scripts/wheel.sh) and its tests (python/tests).
bash scripts/py-test.sh 2>&1 | tee -a "$log" || status=$?
# One closing line over every test binary (unit, integration and doc tests) and pytest.
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     / passed in [0-9.]+s/ { for (i = 1; i <= NF; i++) { if ($i == "passed" || $i == "passed,") p += $(i-1); if ($i == "failed" || $i == "failed,") f += $(i-1) } }
     END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
exit "$status"
