#!/usr/bin/env bash
# Installs what the tests need (the `rerun` CLI, for checking .rrd recordings) and runs them.
# Tests run in release: Rapier and value iteration are slow unoptimised.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-rerun-cli.sh
log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
# Lints first (release profile, so that it shares the build's dependency artifacts). The three
# allowed lints fire only in src/mdp/solver.rs and src/sim/mission.rs, which other branches are
# rewriting; drop the -A flags once those files are clean.
cargo clippy --release --locked --all-targets -- -D warnings \
    -A clippy::needless_range_loop -A clippy::int_plus_one -A clippy::neg_cmp_op_on_partial_ord \
    || { status=$?; echo "clippy: failed"; }
cargo test --release --locked "$@" 2>&1 | tee "$log" || status=$?
# One closing line over every test binary (unit, integration and doc tests).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
exit "$status"
