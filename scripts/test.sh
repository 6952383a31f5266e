#!/usr/bin/env bash
# All of illum's tests: the Rust workspace, then the Python package (built into a virtual
# environment under target/, as `pip install ./crates/py` does for a user) and its pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo test --workspace --locked

if ! command -v python3 >/dev/null 2>&1 || ! python3 -c 'import venv' >/dev/null 2>&1; then
  echo "SKIP Python tests: python3 with the venv module is not available"
  exit 0
fi
venv="target/py-venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
"$venv/bin/python" -m pip install -q ./crates/py pytest matplotlib
MPLBACKEND=Agg "$venv/bin/python" -m pytest -q crates/py/tests
