"""The SSP packages `autotuner tune --out` and `autotuner ssp` write, run unmodified by two SSP
hosts: DNV's libcosim (libcosimpy, `CosimExecution.from_ssp_file`) and fmpy
(`fmpy.ssp.simulation.simulate_ssp`).

- libcosim applies the SSD's parameter sets, exchanges values during initialisation and then
  Jacobi-style at every step, which is the tuner's loop: its plant altitude must equal
  `autotuner simulate`'s within 1e-9 m (libcosim counts time in integer nanoseconds, so its
  step sizes can differ from 0.005 in the last bit).
- fmpy 0.3's `simulate_ssp` does not apply the SSD's parameter bindings itself (we pass them
  as its `parameter_set`, the only way it takes parameters) and starts every connector at 0,
  so every FMU's first step runs on zero inputs: its trace must equal
  `autotuner simulate --initial-inputs zero` bit for bit, and it differs from the tuner's run
  by the first step's zero thrust (measured below).

The true-altitude trace in each host is scored as the tuner scores it (trapezoidal ISE,
undershoot) and must reproduce the tuner's metrics for those gains.
"""

import csv
import json
import struct
import subprocess
import zipfile
from xml.etree import ElementTree

import pytest
from fmpy.ssp.ssd import ParameterSet, read_ssd
from fmpy.ssp.simulation import simulate_ssp
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from conftest import DT, fmu_dir

NS = 5_000_000  # 5 ms in libcosim's nanoseconds
TUNED = ("minimum_time", "minimum_energy", "velocity_penalized", "energy_optimal")


def experiment(path):
    """(stop time [s], steps) of the package's default experiment (fmpy's read_ssd skips it)."""
    with zipfile.ZipFile(path) as z:
        root = ElementTree.fromstring(z.read("SystemStructure.ssd"))
    e = root.find("{http://ssp-standard.org/SSP1/SystemStructureDescription}DefaultExperiment")
    stop = float(e.get("stopTime"))
    return stop, round(stop / DT)


def parameter_set(path):
    """The SSD's parameter bindings as one fmpy ParameterSet with the names fmpy expects
    (component.variable)."""
    ssd = read_ssd(str(path))
    out = ParameterSet(name="ssd")
    for c in ssd.system.elements:
        for binding in c.parameterBindings:
            for values in binding.parameterValues:
                for p in values.parameters:
                    p.name = f"{c.name}.{p.name}"
                    out.parameters.append(p)
    return out


def run_fmpy(path):
    """The plant's altitude after each step, the connectors' values as fmpy records them."""
    _, steps = experiment(path)
    # fmpy steps while time < stop_time: stop half a step early for exactly `steps` steps
    result = simulate_ssp(str(path), stop_time=(steps - 0.5) * DT, step_size=DT, parameter_set=parameter_set(path))
    assert len(result) == steps
    return list(result["plant.z"])


def run_libcosim(path):
    """The plant's altitude after each step in libcosim."""
    _, steps = experiment(path)
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(path), step_size=NS)
    plant = ex.slave_index_from_instance_name("plant")
    z = next(v.reference for v in ex.slave_variables(plant) if v.name.decode() == "z")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    out = []
    for _ in range(steps):
        assert ex.step(), "libcosim failed a step"
        out.append(obs.last_real_values(plant, [z])[0])
    return out


def autotuner_trace(cli, tmp_path, profile, gains, *extra):
    out = tmp_path / f"{profile}.csv"
    subprocess.run([str(cli), "simulate", "--profile", profile, "--kp", repr(gains["kp"]), "--kd", repr(gains["kd"]),
                    "--ki", repr(gains["ki"]), "--noise-seeds", "1", "--fmu-dir", str(fmu_dir() / "2.0"),
                    "--csv", str(out), *extra], check=True, capture_output=True)
    with open(out) as f:
        rows = list(csv.DictReader(f))
    return [float(r["t_s"]) for r in rows], [float(r["z_ref_m"]) for r in rows], [float(r["z_m"]) for r in rows]


def ise(t, z_ref, z):
    return sum(0.5 * (t[i] - t[i - 1]) * ((z_ref[i - 1] - z[i - 1]) ** 2 + (z_ref[i] - z[i]) ** 2)
               for i in range(1, len(t)))


def bits(xs):
    return [struct.pack("<d", x) for x in xs]


@pytest.fixture(scope="module")
def tuned(cli, tmp_path_factory):
    """`autotuner tune --out` with a small search budget: the packages and the gains table."""
    out = tmp_path_factory.mktemp("tuned")
    subprocess.run([str(cli), "tune", "--quiet", "--starts", "2", "--max-iters", "40", "--heatmap-grid", "0", "--fmu-dir",
                    str(fmu_dir() / "2.0"), "--out", str(out)], check=True, capture_output=True)
    table = json.loads((out / "gains.json").read_text())
    return out, {r["profile"]: r for r in table["profiles"]}


def test_tune_writes_one_complete_package_per_profile(tuned):
    out, rows = tuned
    assert sorted(rows) == sorted(TUNED)
    for profile in TUNED:
        with zipfile.ZipFile(out / f"{profile}.ssp") as z:
            names = set(z.namelist())
        assert names == {"SystemStructure.ssd"} | {f"resources/{m}.fmu" for m in
                                                   ("QuadrotorPlant", "LandingReference", "AltitudeSensing",
                                                    "AltitudeController")}
        ssd = read_ssd(str(out / f"{profile}.ssp"))  # validates against the SSP 1.0 schema
        # The loop's ten (the accelerometer to the land detector included), and the replanning
        # guidance's four inputs.
        links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
        assert len(links) == 14
        assert ("sensing", "az_imu", "controller", "az_meas") in links
        assert {("sensing", "z_est", "reference", "z_est"), ("sensing", "vz_est", "reference", "vz_est"),
                ("sensing", "az_imu", "reference", "az_meas"),
                ("controller", "thrust_cmd", "reference", "thrust_cmd")} <= links
        sets = {c.name: {p.name: p.value for b in c.parameterBindings for s in b.parameterValues for p in s.parameters}
                for c in ssd.system.elements}
        g = rows[profile]["gains"]
        assert float(sets["controller"]["Kp"]) == g["kp"] and float(sets["controller"]["Kd"]) == g["kd"]
        assert float(sets["controller"]["Ki"]) == g["ki"]


@pytest.mark.parametrize("profile", TUNED)
def test_libcosim_runs_the_tuners_loop(profile, tuned, cli, tmp_path):
    out, rows = tuned
    gains = rows[profile]["gains"]
    got = run_libcosim(out / f"{profile}.ssp")
    t, z_ref, want = autotuner_trace(cli, tmp_path, profile, gains)
    assert len(got) == len(want) - 1
    worst = max(abs(a - b) for a, b in zip(got, want[1:]))
    assert worst <= 1e-9, f"libcosim's altitude differs from the tuner's by {worst} m"
    # the tuner's metrics from libcosim's trace
    mine = ise(t, z_ref, [want[0]] + got)
    assert mine == pytest.approx(ise(t, z_ref, want), rel=1e-6)


@pytest.mark.parametrize("profile", TUNED)
def test_fmpy_runs_the_loop_with_zero_first_inputs(profile, tuned, cli, tmp_path):
    out, rows = tuned
    gains = rows[profile]["gains"]
    got = run_fmpy(out / f"{profile}.ssp")
    t, z_ref, want = autotuner_trace(cli, tmp_path, profile, gains, "--initial-inputs", "zero")
    assert bits(got) == bits(want[1:]), "fmpy's plant altitude differs from the tuner's zero-first-step run"
    _, _, nominal = autotuner_trace(cli, tmp_path, profile, gains)
    # The zero first step is a real difference: 10 ms without thrust sink the drone by about
    # 0.5 mm and start it falling at 0.1 m/s; the loop recovers, how fast depends on its gains
    # (docs/guide.md: the measured differences).
    apart = max(abs(a - b) for a, b in zip(got, nominal[1:]))
    print(f"{profile}: fmpy vs the tuner: largest altitude difference {apart:.3e} m")
    assert apart > 1e-5, f"fmpy vs the tuner's own run: {apart} m"


def test_ideal_loop_package_runs_in_both_hosts(cli, tmp_path):
    path = tmp_path / "ideal.ssp"
    gains = {"kp": 6.467, "kd": 0.376, "ki": 0.01}
    subprocess.run([str(cli), "ssp", "--profile", "minimum_energy", "--sensing", "ideal", "--kp", "6.467", "--kd",
                    "0.376", "--fmu-dir", str(fmu_dir() / "2.0"), "--out", str(path)], check=True,
                   capture_output=True)
    ssd = read_ssd(str(path))
    assert {c.name for c in ssd.system.elements} == {"reference", "controller", "plant"}
    _, _, want = autotuner_trace(cli, tmp_path, "minimum_energy", gains, "--sensing", "ideal")
    got = run_libcosim(path)
    assert max(abs(a - b) for a, b in zip(got, want[1:])) <= 1e-9
    _, _, zero = autotuner_trace(cli, tmp_path, "minimum_energy", gains, "--sensing", "ideal", "--initial-inputs",
                                 "zero")
    assert bits(run_fmpy(path)) == bits(zero[1:])


def test_a_delay_line_cannot_be_packaged(cli, tmp_path):
    p = subprocess.run([str(cli), "ssp", "--sensing", "ideal", "--measurement-delay", "2", "--fmu-dir",
                        str(fmu_dir() / "2.0"), "--out", str(tmp_path / "x.ssp")], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "measurement_delay" in p.stderr, p.stderr
    assert not (tmp_path / "x.ssp").exists()


def test_fmi3_archives_are_refused(cli, tmp_path):
    p = subprocess.run([str(cli), "ssp", "--fmu-dir", str(fmu_dir() / "3.0"), "--out", str(tmp_path / "x.ssp")],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "FMI 3.0" in p.stderr and "--fmu-dir" in p.stderr, p.stderr
    assert not (tmp_path / "x.ssp").exists()
