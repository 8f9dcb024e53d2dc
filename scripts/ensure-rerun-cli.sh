#!/usr/bin/env bash
# Makes sure the `rerun` command (viewer + `rerun rrd ...` tools) of the SDK version this crate
# links against is on PATH: installs `rerun-sdk==$RERUN_VERSION` with pip unless `rerun --version`
# already reports it. Idempotent and quiet; exits non-zero when the install fails.
set -euo pipefail

RERUN_VERSION="${RERUN_VERSION:-0.36.3}"

have_version() {
    command -v rerun >/dev/null 2>&1 || return 1
    rerun --version 2>/dev/null | grep -Eq "(^|[^0-9.])${RERUN_VERSION//./\\.}([^0-9.]|$)"
}

if have_version; then
    exit 0
fi

PY="${PYTHON:-}"
if [ -z "$PY" ]; then
    for c in python3 python; do
        if command -v "$c" >/dev/null 2>&1; then PY="$c"; break; fi
    done
fi
if [ -z "$PY" ]; then
    echo "ensure-rerun-cli: no python3 found to install rerun-sdk==${RERUN_VERSION}" >&2
    exit 1
fi

pip_install() {
    "$PY" -m pip install --quiet --disable-pip-version-check "$@" "rerun-sdk==${RERUN_VERSION}"
}
# Debian/Ubuntu system Pythons refuse plain installs (PEP 668); fall back to --break-system-packages.
if ! pip_install 2>/dev/null; then
    if ! pip_install --break-system-packages; then
        echo "ensure-rerun-cli: pip install rerun-sdk==${RERUN_VERSION} failed" >&2
        exit 1
    fi
fi
hash -r
if ! have_version; then
    echo "ensure-rerun-cli: installed rerun-sdk==${RERUN_VERSION}, but \`rerun --version\` does not report it" >&2
    echo "  (is pip's script directory on PATH? found: $(command -v rerun || echo none))" >&2
    exit 1
fi
