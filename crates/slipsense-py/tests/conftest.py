"""Fixtures of the Python tests: a small simulated campaign (seed 7) and the `slipsense` CLI
built by `cargo test` / `cargo build` (SLIPSENSE_BIN, else the target folder's debug binary)."""

import os
import subprocess
from pathlib import Path

import pytest

import slipsense as ss

REPO = Path(__file__).resolve().parents[3]
SEED = 7

#: Three short runs, one per data set of the paper's programmes (100 revolutions in all).
PLAN = {
    "dataset": [
        {"id": 1, "speeds_kmh": [60.0], "loads_n": [4020.0], "revolutions_per_run": 40,
         "programme": {"kind": "steps", "levels": [-0.04, -0.02, 0.02, 0.04]}},
        {"id": 2, "speeds_kmh": [60.0], "loads_n": [4020.0], "revolutions_per_run": 30,
         "programme": {"kind": "triangle", "amplitude": 0.03, "periods": 2.0}},
        {"id": 3, "speeds_kmh": [30.0], "loads_n": [2680.0], "revolutions_per_run": 30,
         "programme": {"kind": "triangle", "amplitude": 0.3, "periods": 1.0}},
    ]
}


def _cli_path():
    if os.environ.get("SLIPSENSE_BIN"):
        return Path(os.environ["SLIPSENSE_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug" / "slipsense"


@pytest.fixture(scope="session")
def cli():
    """Run the CLI; returns (status, stdout, stderr)."""
    path = _cli_path()
    if not path.exists():
        pytest.fail(f"no slipsense binary at {path}: build it (cargo build) or set SLIPSENSE_BIN")

    def run(*args, check=True):
        p = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"slipsense {' '.join(map(str, args))}: {p.stderr}")
        return p.returncode, p.stdout, p.stderr

    return run


@pytest.fixture(scope="session")
def campaign(tmp_path_factory):
    """The small campaign's folder (simulated from Python)."""
    out = tmp_path_factory.mktemp("campaign") / "sim"
    sim = ss.simulate(PLAN, out=out, seed=SEED)
    assert len(sim.manifest) == 3
    return out


@pytest.fixture(scope="session")
def samples(campaign):
    """The campaign pre-processed from Python."""
    return ss.preprocess(campaign)
