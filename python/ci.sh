#!/usr/bin/env bash
# The Python package in CI: install it into a fresh virtual environment (`pip install ./python`,
# built by maturin from pyproject.toml), run its tests against the installed package, and run
# the quickstart with its figures written to a temporary folder. `.ci/run` calls this.
#   GRIDMAP_BIN   the command-line binary the tests compare with (default: a build in target/)
#   GRIDMAP_VENV  where to make the environment (default: a temporary folder)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
venv="${GRIDMAP_VENV:-$tmp/venv}"
python3 -m venv "$venv"
"$venv/bin/pip" install -q maturin pytest numpy scipy pandas matplotlib
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}" "$venv/bin/pip" install -q "$here"
cd "$root"
"$venv/bin/pytest" -q python/tests
MPLBACKEND=Agg "$venv/bin/python" examples/python_quickstart.py --out "$tmp/figures"
ls "$tmp/figures"
