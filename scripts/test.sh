#!/usr/bin/env bash
# Installs what the tests need (the `rerun` CLI, for checking .rrd recordings) and runs them.
# Tests run in release: Rapier and value iteration are slow unoptimised.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-rerun-cli.sh
cargo test --release --locked "$@"
