"""The functions give the command line's numbers, bit for bit: each is run beside
`autotuner <command>` over the same FMUs (the wheel's) and the outputs are compared whole
(JSON parsed; floats compared exactly), except `wall_time_s`, which is a measurement."""

from __future__ import annotations

import csv
import io
import json
import struct

import numpy as np
import pytest

import landing_autotuner as lt
from conftest import run_cli

SMALL = {"starts": 2, "max_iters": 30}
SMALL_ARGS = ["--starts", "2", "--max-iters", "30"]


def without_wall_time(doc):
    if isinstance(doc, dict):
        return {k: without_wall_time(v) for k, v in doc.items() if k != "wall_time_s"}
    if isinstance(doc, list):
        return [without_wall_time(v) for v in doc]
    return doc


def bits(values) -> list[bytes]:
    return [struct.pack("<d", float(v)) for v in values]


def test_tune_gives_the_command_lines_gain_table(cli, wheel_fmus):
    got = lt.tune(profile=["minimum_time", "energy_optimal"], **SMALL)
    want = run_cli(cli, "tune", "--profile", "minimum_time", "--profile", "energy_optimal", *SMALL_ARGS,
                   "--json", "--fmu-dir", str(wheel_fmus)).stdout
    assert without_wall_time(json.loads(got.to_json())) == without_wall_time(json.loads(want))
    assert got.raw == json.loads(got.to_json())
    assert [p.profile for p in got.profiles] == ["minimum_time", "energy_optimal"]
    g = got.gains["minimum_time"]
    assert (g.kp, g.ki, g.kd) == tuple(json.loads(want)["profiles"][0]["gains"][k] for k in ("kp", "ki", "kd"))
    assert got["energy_optimal"].evaluation.metrics is not None


def test_tune_robust_gives_the_command_lines_table_and_validation(cli, wheel_fmus):
    options = {"profile": "minimum_energy", "starts": 1, "max_iters": 15, "scenarios": 4}
    got = lt.tune_robust(**options)
    want = run_cli(cli, "tune", "--robust", "--profile", "minimum_energy", "--starts", "1", "--max-iters", "15",
                   "--scenarios", "4", "--json", "--fmu-dir", str(wheel_fmus)).stdout
    assert without_wall_time(got.raw) == without_wall_time(json.loads(want))
    assert got.validation is not None and got.validation["held_out_runs"] > 0


def test_evaluate_gives_the_command_lines_metrics(cli, wheel_fmus):
    got = lt.evaluate(profile=["minimum_time", "velocity_penalized"], kp=3.5, kd=0.4, h_end=0)
    want = run_cli(cli, "evaluate", "--profile", "minimum_time", "--profile", "velocity_penalized", "--kp", "3.5",
                   "--kd", "0.4", "--h-end", "0", "--json", "--fmu-dir", str(wheel_fmus)).stdout
    assert got.raw == json.loads(want)
    assert got.evaluations["minimum_time"].gains == lt.Gains(3.5, 0.01, 0.4)


def test_simulate_gives_the_command_lines_trace_as_arrays(cli, wheel_fmus, tmp_path):
    options = {"profile": "minimum_energy", "kp": 6.467, "kd": 0.376, "h_end": 0, "noise_seed": 7}
    written = tmp_path / "python.csv"
    got = lt.simulate(csv=written, **options)
    text = run_cli(cli, "simulate", "--profile", "minimum_energy", "--kp", "6.467", "--kd", "0.376", "--h-end", "0",
                   "--noise-seed", "7", "--fmu-dir", str(wheel_fmus)).stdout
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(got.columns) == list(rows[0])
    for name, values in got.columns.items():
        assert isinstance(values, np.ndarray) and values.dtype == np.float64
        assert bits(values) == bits(float(r[name]) for r in rows), name
    # The named signals, and the file the command writes, byte for byte.
    assert got.z is got.columns["z_m"] and got.estimate is got.columns["z_meas_m"]
    assert written.read_text() == text
    assert got.gains == lt.Gains(6.467, 0.01, 0.376)
    assert got.metrics["landing_time"] is not None and got.metrics["ise"] > 0
    assert json.loads(got.to_json())["trace"]["z_m"][-1] == got.z[-1]


def test_profiles_and_the_energy_optimal_profile_are_the_command_lines(cli):
    assert lt.profiles(h_start=3.0).raw == json.loads(run_cli(cli, "profiles", "--h-start", "3", "--json").stdout)
    got = lt.energy_optimal(h_start=2.0, t_land=1.5, stop=2.0)
    text = run_cli(cli, "reference-trace", "--profile", "energy_optimal", "--h-start", "2", "--t-land", "1.5",
                   "--stop", "2").stdout
    rows = list(csv.DictReader(io.StringIO(text)))
    for name in rows[0]:
        assert bits(got.columns[name]) == bits(float(r[name]) for r in rows), name
    assert got.z_ref[0] == 2.0 and got.landed[-1] == 1.0


def test_schedule_gives_the_command_lines_schedule(cli, wheel_fmus):
    options = ["--profile", "minimum_time", "--altitudes", "1,2", "--alt-step", "1", "--starts", "1",
               "--max-iters", "15"]
    got = lt.schedule(profile="minimum_time", altitudes=(1, 2), alt_step=1, starts=1, max_iters=15)
    want = run_cli(cli, "schedule", *options, "--json", "--fmu-dir", str(wheel_fmus)).stdout
    assert got.raw == json.loads(want)
    assert got.to_json() == want.rstrip("\n")
