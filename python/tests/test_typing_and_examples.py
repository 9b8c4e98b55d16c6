"""The type stubs hold (mypy, and stubtest against the native module), and the examples run
as a user runs them: the tune-plot-fly script, and the Dask fleet sweep on a LocalCluster."""

from __future__ import annotations

import csv
import os
import pathlib
import subprocess
import sys

import landing_autotuner as lt
from conftest import REPO

EXAMPLES = REPO / "examples"


def mypy(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", *args], capture_output=True, text=True)


def test_the_package_type_checks_strictly_and_its_stub_matches_the_native_module():
    p = mypy("--strict", "-p", "landing_autotuner")
    assert p.returncode == 0, p.stdout
    p = subprocess.run([sys.executable, "-m", "mypy.stubtest", "landing_autotuner._core"], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stdout


def test_the_examples_type_check_and_a_misuse_does_not(tmp_path):
    p = mypy("--ignore-missing-imports", *map(str, sorted(EXAMPLES.glob("*.py"))))
    assert p.returncode == 0, p.stdout
    wrong = tmp_path / "wrong.py"
    wrong.write_text("import landing_autotuner as lt\n"
                     "path: str = lt.fmu_path(3)\n"
                     "lt.tune().gains['minimum_time'].kq\n")
    p = mypy(str(wrong))
    assert p.returncode == 1
    for w in ('Argument 1 to "fmu_path" has incompatible type "int"', 'Incompatible types in assignment',
              '"Gains" has no attribute "kq"'):
        assert w in p.stdout, p.stdout


def test_the_tune_and_fly_example_runs(tmp_path):
    out = tmp_path / "figure13.png"
    p = subprocess.run([sys.executable, str(EXAMPLES / "tune_and_fly.py"), "--starts", "2", "--out", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "largest altitude difference 0.0e+00 m" in p.stdout, p.stdout


def test_the_dask_sweep_gathers_the_table_the_tuner_gives_directly(tmp_path):
    table = tmp_path / "fleet.csv"
    budget = ["--starts", "1", "--max-iters", "15"]
    p = subprocess.run([sys.executable, str(EXAMPLES / "fleet_sweep.py"), "--workers", "2", "--variant", "nominal",
                        "--variant", "payload_10g", "--profile", "minimum_time", "--profile", "minimum_energy",
                        *budget, "--csv", str(table)], capture_output=True, text=True,
                       env={**os.environ, "RAYON_NUM_THREADS": "1"})
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(table.open()))
    assert [(r["variant"], r["profile"]) for r in rows] == [
        ("nominal", "minimum_time"), ("nominal", "minimum_energy"),
        ("payload_10g", "minimum_time"), ("payload_10g", "minimum_energy")]
    # The same gains as a tune in this process, bit for bit (CSV holds repr()s).
    direct = lt.tune(profile="minimum_energy", plant_mass=0.078, starts=1, max_iters=15)["minimum_energy"]
    assert float(rows[3]["kp"]) == direct.gains.kp and float(rows[3]["kd"]) == direct.gains.kd
    assert pathlib.Path(table).stat().st_size > 0
