"""Bring your own plant: a plant FMU that is not ours, tuned through `autotuner --plant-fmu`.

`vertical_plant.py` is a vertical multirotor plant written with pythonfmu: semi-implicit Euler
with 10 substeps per 5 ms step, thrust saturated to [0, T_max], ground contact, only the plant
contract's required variables and a few optional ones (no energy, no motor lag, no units). It is
built here with `pythonfmu build` and flown by the same loop as QuadrotorPlant (commands::backend
-> FmuSet::load -> FmuBackend), with LandingReference, AltitudeSensing and AltitudeController
from the bundle, on the same vehicle (the Rolling Spider: the tuner sets m, g, omega_max).

What the physics says, and what is asserted:

- Both plants have the same dynamics; they differ in the integration scheme. QuadrotorPlant
  integrates each step in closed form; with the thrust held over a step, the acceleration is
  constant, so semi-implicit Euler gets vz exactly and z ahead of the parabola by a dt h / 2 per
  step (dt = h / 10), which sums to z_py - z_ours = (dt / 2) vz = 0.25 ms x vz for the same
  thrust history. Open loop (ideal loop, zero gains, the reference's feedforward: the same
  commands for both) this holds to rounding: |vz_py - vz_ours| <= 1e-9 m/s and
  |z_py - z_ours - (dt/2) vz| <= 1e-9 m (measured 1e-14 and 1e-13; max |dz| = 0.43 mm).
- Closed loop (the realistic loop, the same noise seeds), the feedback reacts to the shift but
  cannot amplify it at these gains: max |dz| is within [0.5, 1.2] x (dt/2) max |vz| (measured 0.35
  mm against 0.44 mm). A plant integrated with one Euler step per 5 ms would be 10x off; one with
  0.1 % more gravity would be 4 cm off after 3 s of open loop.
- Tuning both plants with the same budget and seeds lands on the same gains and cost. The 0.4 mm
  shift against tracking errors of about 7 mm RMS could move the ISE by 2 x 0.44 / 7 = 13 % if it
  were always at its peak and along the error; it peaks only in the fastest part of the descent,
  and the costs differ by 0.7 % (Kp by 0.004 %, Kd by 0.17 %). The test allows 2 % on Kp, Kd
  and the cost: 3x that, and far below what a plant with other dynamics gives (0.1 % more
  gravity in the Python plant doubles the tuned Kp).

Budget: a pythonfmu plant runs Python (about 25 ms per 5 s closed-loop run against 0.5 ms for
QuadrotorPlant), so the tuning here is `--starts 2 --noise-seeds 2` (Nelder-Mead converges well
within `--max-iters 40`): about 250 evaluations of 2 runs. `--plant-fmu` runs the plant in
worker processes, one interpreter per tuning thread (tests/test_isolation.py), so it tunes on
both cores: about 11 s here against 11-14 s in-process on one thread.

pythonfmu 0.7's binary leaves the Python C API to the host process, so the autotuner runs with
LD_PRELOAD = the shared libpython of this interpreter (`libpython()`; `scripts/run` installs it
when missing). Without it the tuner refuses the plant with a hint that says so (tested).
"""

from __future__ import annotations

import csv
import ctypes.util
import io
import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from conftest import DT, fmu_dir

HERE = pathlib.Path(__file__).resolve().parent
SUBSTEPS = 10  # VerticalPlant's default
SHIFT = DT / SUBSTEPS / 2  # z_py - z_ours per unit of vz [s]
TUNE_BUDGET = ("--profile", "minimum_energy", "--starts", "2", "--max-iters", "40", "--noise-seeds", "2")


def libpython() -> str:
    """The shared libpython of this interpreter, else the system's of its major.minor (a soname
    the loader finds)."""
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    own = pathlib.Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("INSTSONAME") or "")
    if sysconfig.get_config_var("Py_ENABLE_SHARED") and own.is_file():
        return str(own)
    system = ctypes.util.find_library(f"python{version}")
    if system:
        return system
    pytest.fail(
        f"no shared libpython{version} for the pythonfmu plant (this Python is linked statically); "
        f"on Debian/Ubuntu: apt-get install libpython{version}",
        pytrace=False,
    )


def build(src_dir: pathlib.Path, script: str, out: pathlib.Path) -> pathlib.Path:
    """`pythonfmu build -f script` in `src_dir` (vertical_plant.py goes along as a project file)."""
    args = [sys.executable, "-m", "pythonfmu", "build", "-f", script, "-d", str(out)]
    if script != "vertical_plant.py":
        args.append("vertical_plant.py")
    p = subprocess.run(args, cwd=src_dir, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"pythonfmu build {script}:\n{p.stdout}\n{p.stderr}"
    fmus = list(out.glob("*.fmu"))
    assert len(fmus) == 1, fmus
    return fmus[0]


VARIANTS = {
    # The contract's required `az` dropped.
    "no_az": 'omitted = ("az",)',
    # `z` declared in feet.
    "z_in_feet": 'units = {"z": "ft"}',
}


@pytest.fixture(scope="module")
def plants(tmp_path_factory) -> dict[str, pathlib.Path]:
    """VerticalPlant.fmu and the broken variants, built once."""
    src = tmp_path_factory.mktemp("plant_src")
    shutil.copy(HERE / "vertical_plant.py", src)
    built = {"plant": build(src, "vertical_plant.py", tmp_path_factory.mktemp("plant"))}
    for name, body in VARIANTS.items():
        (src / f"{name}.py").write_text(
            "from vertical_plant import VerticalPlant\n\n\n"
            f"class Plant_{name}(VerticalPlant):\n    {body}\n"
        )
        built[name] = build(src, f"{name}.py", tmp_path_factory.mktemp(name))
    return built


def autotuner(cli, *args, python=True, threads=None) -> subprocess.CompletedProcess:
    """The CLI with the bundle's FMUs; `python`: with libpython preloaded for a pythonfmu plant."""
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    if python:
        env["LD_PRELOAD"] = libpython()
    if threads is not None:
        env["RAYON_NUM_THREADS"] = str(threads)
    return subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, env=env, timeout=600)


def ok(p: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert p.returncode == 0, f"exit {p.returncode}:\n{p.stderr}"
    return p


def refused(p: subprocess.CompletedProcess, *words) -> str:
    """Exit 2 (bad usage) with an error line holding every one of `words`."""
    assert p.returncode == 2, f"exit {p.returncode} (want 2):\n{p.stderr}"
    errors = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, p.stderr
    for w in words:
        assert w in errors[0], f"{w!r} not in {errors[0]!r}"
    return errors[0]


def simulate(cli, plant, version="2.0", *args) -> str:
    """`autotuner simulate` with `plant` (None: the bundle's QuadrotorPlant): its CSV."""
    extra = ("--plant-fmu", plant) if plant else ()
    return ok(autotuner(cli, "simulate", "--fmu-dir", fmu_dir() / version, *extra, *args, python=bool(plant))).stdout


def columns(text: str) -> dict[str, list[float]]:
    rows = list(csv.DictReader(io.StringIO(text)))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def test_pythonfmu_plant_flies_the_open_loop_like_ours_up_to_its_euler_shift(cli, plants):
    args = ("--sensing", "ideal", "--kp", "0", "--kd", "0", "--ki", "0", "--feedforward", "reference",
            "--guidance", "open-loop")
    ours = columns(simulate(cli, None, "2.0", *args))
    text = simulate(cli, plants["plant"], "2.0", *args)
    py = columns(text)
    assert py["t_s"] == ours["t_s"]
    assert py["thrust_cmd_n"] == ours["thrust_cmd_n"], "zero gains: the commands are the feedforward"
    dv = max(abs(a - b) for a, b in zip(py["vz_m_s"], ours["vz_m_s"]))
    assert dv <= 1e-9, dv
    residual = max(abs(a - b - SHIFT * v) for a, b, v in zip(py["z_m"], ours["z_m"], ours["vz_m_s"]))
    assert residual <= 1e-9, residual
    dz = max(abs(a - b) for a, b in zip(py["z_m"], ours["z_m"]))
    assert dz > 1e-4, f"{dz}: the plants should differ by their integration"
    # The thrust the plant reports is its own (saturated) one, the same here.
    assert max(abs(a - b) for a, b in zip(py["thrust_n"], ours["thrust_n"])) <= 1e-12
    # Without an `energy` output the trace's energy is NaN (ours: the rotor energy).
    assert all(e != e for e in py["energy_j"]) and ours["energy_j"][-1] > 1
    # The FMI version of the other three does not matter: 3.0 gives the same run.
    assert simulate(cli, plants["plant"], "3.0", *args) == text


def tuned(p: subprocess.CompletedProcess) -> dict:
    table = json.loads(p.stdout)
    (row,) = table["profiles"]
    plant = next(f for f in table["backend"]["fmus"] if f["role"] == "plant")
    return {"gains": row["gains"], "evaluation": row["evaluation"], "plant": plant}


def test_pythonfmu_plant_tunes_like_ours(cli, plants):
    py = tuned(ok(autotuner(cli, "tune", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["plant"],
                            *TUNE_BUDGET, "--json", "--quiet")))
    ours = tuned(ok(autotuner(cli, "tune", "--fmu-dir", fmu_dir() / "2.0", *TUNE_BUDGET, "--json", "--quiet",
                              python=False)))
    assert py["plant"]["model_name"] == "VerticalPlant" and py["plant"]["path"] == str(plants["plant"])
    assert ours["plant"]["model_name"] == "QuadrotorPlant"
    print(f"\nVerticalPlant:  {py['gains']}  cost {py['evaluation']['cost']:.6e}")
    print(f"QuadrotorPlant: {ours['gains']}  cost {ours['evaluation']['cost']:.6e}")
    for k in ("kp", "kd"):
        a, b = py["gains"][k], ours["gains"][k]
        assert abs(a - b) <= 0.02 * b, f"{k}: {a} vs {b}"
    a, b = py["evaluation"]["cost"], ours["evaluation"]["cost"]
    assert abs(a - b) <= 0.02 * b, f"cost {a} vs {b}"
    assert py["evaluation"]["metrics"]["energy"] is None, "no energy output: NaN, null in JSON"
    assert ours["evaluation"]["metrics"]["energy"] > 1

    # The tuned gains in the realistic loop on both plants, the same noise: with the open-loop
    # reference the trace difference is the Euler shift, neither amplified nor cancelled by the
    # feedback; the replanning guidance replans from the shifted state, which amplifies it a
    # little (about 1.5x), but within 2x.
    gains = ("--kp", py["gains"]["kp"], "--kd", py["gains"]["kd"])
    for guidance, factor in (("open-loop", 1.2), ("replan", 2.0)):
        a = columns(simulate(cli, plants["plant"], "2.0", *gains, "--guidance", guidance))
        b = columns(simulate(cli, None, "2.0", *gains, "--guidance", guidance))
        dz = max(abs(x - y) for x, y in zip(a["z_m"], b["z_m"]))
        bound = SHIFT * max(abs(v) for v in b["vz_m_s"])
        print(f"closed loop, {guidance}: max |dz| = {dz * 1e3:.3f} mm, (dt/2) max|vz| = {bound * 1e3:.3f} mm")
        assert 0.5 * bound <= dz <= factor * bound, (guidance, dz, bound)


def test_plant_without_a_required_variable_is_refused(cli, plants):
    for command in (("simulate", "--kp", "1", "--kd", "0.3"), ("tune", "--starts", "1"), ("evaluate",)):
        p = autotuner(cli, *command, "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["no_az"])
        refused(p, f"--plant-fmu {plants['no_az']}", "variable 'az'", "missing")
        assert p.stdout == ""


def test_plant_declaring_a_wrong_unit_is_refused(cli, plants):
    p = autotuner(cli, "simulate", "--kp", "1", "--kd", "0.3", "--fmu-dir", fmu_dir() / "2.0",
                  "--plant-fmu", plants["z_in_feet"])
    refused(p, "--plant-fmu", "variable 'z'", "unit is 'ft', expected 'm'")


def test_run_that_needs_a_parameter_the_plant_lacks_is_refused(cli, plants):
    # VerticalPlant has no motor lag: a scenario with one cannot be flown on it.
    base = ("--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["plant"])
    p = autotuner(cli, "simulate", *base, "--kp", "1", "--kd", "0.3", "--tau-motor", "0.02")
    refused(p, "VerticalPlant", "variable 'tau_motor'", "tau_motor = 0.02 s", "no such parameter")
    # The robust scenario set draws motor lags too; without them its mass and battery sag are fine.
    p = autotuner(cli, "tune", *base, "--robust", "--starts", "1", "--max-iters", "1", "--quiet")
    refused(p, "variable 'tau_motor'")
    assert p.stdout == ""


def test_pythonfmu_plant_without_libpython_is_refused_with_a_hint(cli, plants):
    p = autotuner(cli, "simulate", "--kp", "1", "--kd", "0.3", "--fmu-dir", fmu_dir() / "2.0",
                  "--plant-fmu", plants["plant"], python=False)
    refused(p, f"--plant-fmu {plants['plant']}", "instantiate", "libpython", "LD_PRELOAD")


def test_notes_say_what_the_plant_lacks(cli, plants):
    p = ok(autotuner(cli, "simulate", "--kp", "1", "--kd", "0.3", "--fmu-dir", fmu_dir() / "2.0",
                     "--plant-fmu", plants["plant"], "--csv", os.devnull))
    notes = [line for line in p.stderr.splitlines() if line.startswith("note: plant ")]
    for words in ("no unit declared on thrust_cmd, z, vz, az", "no output 'energy'",
                  "no output 'touchdown_speed'", "no parameter 'vz0'", "tau_motor"):
        assert any(words in n for n in notes), f"{words!r} not in {notes}"
    # Our plant meets the whole contract: no notes.
    p = ok(autotuner(cli, "simulate", "--kp", "1", "--kd", "0.3", "--fmu-dir", fmu_dir() / "2.0",
                     "--plant-fmu", fmu_dir() / "3.0" / "QuadrotorPlant.fmu", "--csv", os.devnull, python=False))
    assert "note:" not in p.stderr, p.stderr


def test_the_ssp_package_of_a_plant_without_energy_names_only_its_variables(cli, plants, tmp_path):
    """`autotuner ssp --plant-fmu` with VerticalPlant (no `energy` output): the package passes
    the SSP 1.0 schema (fmpy's read_ssd validates against it), and every connector of every
    component names a variable of the FMU the package carries for it."""
    from fmpy import read_model_description
    from fmpy.ssp.ssd import read_ssd

    out = tmp_path / "own.ssp"
    ok(autotuner(cli, "ssp", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["plant"], "--profile",
                 "minimum_energy", "--kp", "1.67", "--kd", "0.22", "--out", out))
    ssd = read_ssd(str(out))
    extracted = tmp_path / "own"
    with zipfile.ZipFile(out) as z:
        z.extractall(extracted)
    for component in ssd.system.elements:
        md = read_model_description(str(extracted / component.source))
        declared = {v.name for v in md.modelVariables}
        names = [c.name for c in component.connectors]
        assert set(names) <= declared, f"{component.name}: {set(names) - declared} are no variables"
        if component.name == "plant":
            assert "energy" not in names and {"thrust_cmd", "z", "vz", "az", "thrust"} <= set(names)
