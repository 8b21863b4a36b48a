"""Shared fixtures: the command-line binary the tests compare with, run on the same inputs."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def find_cli():
    """The gridmap binary: $GRIDMAP_BIN, a build in the checkout, or one built now."""
    given = os.environ.get("GRIDMAP_BIN")
    if given:
        return Path(given)
    for p in (ROOT / "target/release/gridmap", ROOT / "target/debug/gridmap",
              ROOT / "python/target/release/gridmap"):
        if p.is_file() and os.access(p, os.X_OK):
            return p
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("no gridmap binary and no cargo to build one")
    subprocess.run([cargo, "build", "--bin", "gridmap"], cwd=ROOT, check=True)
    return ROOT / "target/debug/gridmap"


@pytest.fixture(scope="session")
def cli():
    path = find_cli()

    def run(*args, stdin=None):
        out = subprocess.run([str(path), *map(str, args)], input=stdin, capture_output=True,
                             text=True, check=True)
        return out.stdout

    def run_json(*args):
        return json.loads(run(*args, "--json"))

    run.json = run_json
    run.path = path
    return run
