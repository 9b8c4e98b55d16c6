"""The package's tests run on the installed wheel (scripts/run test installs it into a fresh
venv and runs them from this folder, so `import landing_autotuner` is the installed package).
The command line they compare with is AUTOTUNER_BIN (default: the source tree's release
binary), flown over the wheel's own FMUs."""

from __future__ import annotations

import os
import pathlib
import subprocess

import pytest

import landing_autotuner as lt

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("AUTOTUNER_BIN", REPO / "target" / "release" / "autotuner"))
    assert path.is_file(), f"{path}: build it with cargo build --release -p autotuner"
    return path


@pytest.fixture(scope="session")
def wheel_fmus() -> pathlib.Path:
    """The wheel's FMI 2.0 folder (the functions' default)."""
    return lt.fmu_path("QuadrotorPlant", "2.0").parent


def run_cli(cli: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    p = subprocess.run([str(cli), *args], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p
