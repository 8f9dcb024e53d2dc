#!/usr/bin/env bash
# Makes sure the browser test (tests/web_viewer.rs) has what it drives: Debian's Chromium and
# ChromeDriver (installed with apt-get when missing) and Selenium in a venv of its own,
# target/web-venv (pinned in scripts/web-test-requirements.txt). Idempotent; prints nothing when
# all is there; exits non-zero when an install fails.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    echo "ensure-browser: installing Debian's chromium and chromium-driver" >&2
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    export DEBIAN_FRONTEND=noninteractive
    if ! $SUDO apt-get install -y -q chromium chromium-driver >/dev/null; then
        $SUDO apt-get update -q >/dev/null
        $SUDO apt-get install -y -q chromium chromium-driver >/dev/null
    fi
fi

VENV="${RESCUE_SIM_WEB_VENV:-target/web-venv}"
REQ=scripts/web-test-requirements.txt
want=$(grep -E '^selenium==' "$REQ" | cut -d= -f3)
if ! "$VENV/bin/python" -c "import selenium, sys; sys.exit(selenium.__version__ != '$want')" 2>/dev/null; then
    echo "ensure-browser: installing selenium==$want into $VENV" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
fi
