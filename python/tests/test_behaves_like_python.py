"""The package behaves like a Python library: exceptions naming the argument, the GIL released
while Rust works, progress through a callback, Ctrl-C as KeyboardInterrupt, the FMUs for fmpy."""

from __future__ import annotations

import _thread
import math
import threading
import time

import pytest
from fmpy import read_model_description, simulate_fmu

import landing_autotuner as lt
from conftest import run_cli


def test_version_is_the_binarys(cli):
    assert run_cli(cli, "--version").stdout.split() == ["autotuner", lt.__version__]


@pytest.mark.parametrize("version", lt.FMI_VERSIONS)
@pytest.mark.parametrize("model", lt.MODELS)
def test_the_wheels_fmus_open_in_fmpy(model, version):
    md = read_model_description(str(lt.fmu_path(model, fmi_version=version)))
    assert md.modelName == model and md.fmiVersion == version


def test_an_fmu_of_the_wheel_simulates_in_fmpy():
    result = simulate_fmu(str(lt.fmu_path("LandingReference")), stop_time=3.0, output_interval=0.005,
                          output=["z_ref"])
    z = result["z_ref"]
    # Its default experiment: a landing from 2 m to the ground, never climbing.
    assert z[0] == 2.0 and z[-1] == 0.0 and all(b <= a for a, b in zip(z, z[1:]))


@pytest.mark.parametrize("call, error, words", [
    (lambda: lt.tune(hend=0), TypeError, ["unexpected keyword argument 'hend'", "h_end"]),
    (lambda: lt.tune(h_end=True), TypeError, ["h_end", "bool"]),
    (lambda: lt.tune(robust="yes"), TypeError, ["robust", "True or False"]),
    (lambda: lt.tune(kp_bounds={1, 2}), TypeError, ["kp_bounds", "set"]),
    (lambda: lt.tune(h_end="low"), ValueError, ["'low'", "--h-end"]),
    (lambda: lt.tune(profile="fastest"), ValueError, ["'fastest'", "minimum_time", "energy_optimal"]),
    (lambda: lt.tune(h_end=-1), ValueError, ["h_end", "-1"]),
    (lambda: lt.tune(kp_bounds=(5, 1)), ValueError, ["--kp-bounds", "LO < HI"]),
    (lambda: lt.simulate(dt=float("nan")), ValueError, ["dt", "NaN"]),
    (lambda: lt.evaluate(kp=3.0), ValueError, ["--kp and --kd"]),
    (lambda: lt.tune(plant_fmu="/no/such/plant.fmu"), ValueError, ["--plant-fmu", "/no/such/plant.fmu"]),
    (lambda: lt.tune(fmu_dir="/no/such/dir"), ValueError, ["--fmu-dir", "/no/such/dir"]),
    (lambda: lt.tune(fmu_timeout=-1, isolate=True), ValueError, ["--fmu-timeout", "(0, 86400]"]),
    (lambda: lt.fmu_path("Plant"), ValueError, ["model", "QuadrotorPlant"]),
    (lambda: lt.fmu_path("QuadrotorPlant", fmi_version="1.0"), ValueError, ["fmi_version", "3.0"]),
    (lambda: lt.tune(progress=42), TypeError, ["progress", "callable"]),
    (lambda: lt.energy_optimal(profile="minimum_time"), TypeError, ["profile"]),
])
def test_bad_input_raises_a_python_exception_naming_it(call, error, words):
    with pytest.raises(error) as e:
        call()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the runs' reports: test_warnings_of_the_command_...
def test_a_failing_fmu_raises_fmu_error():
    # Every call of the isolated plant times out: every run fails, in the FMU's worker.
    with pytest.raises(lt.FmuError, match="every run of the tuned gains failed") as e:
        lt.tune(profile="minimum_time", plant_fmu=lt.fmu_path("QuadrotorPlant"), fmu_timeout=1e-6, starts=1,
                max_iters=4, noise_seeds=1)
    assert isinstance(e.value, lt.TunerError) and "--fmu-timeout" in str(e.value)


def test_progress_reaches_the_callback_in_order():
    seen: list[lt.Progress] = []
    lt.tune(profile=["minimum_time", "minimum_energy"], starts=3, max_iters=40, progress=seen.append)
    labels = list(dict.fromkeys(p.label for p in seen))
    assert labels == ["[1/2] minimum_time (nominal)", "[2/2] minimum_energy (nominal)"], labels
    for label in labels:
        mine = [p for p in seen if p.label == label]
        assert [p.done for p in mine] == sorted(p.done for p in mine)
        assert mine[-1].done == mine[-1].total == 3 and mine[-1].unit == "starts" and mine[-1].runs > 0


def test_a_tqdm_bar_works_as_the_callback(capsys):
    lt.tune(profile="minimum_time", starts=2, max_iters=20, progress=lt.tqdm_progress())
    assert "minimum_time (nominal)" in capsys.readouterr().err


def test_an_exception_of_the_callback_stops_the_work_and_is_raised():
    def fail(p):
        raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        lt.tune(starts=3, max_iters=40, progress=fail)


def test_the_gil_is_released_while_rust_works():
    ticks: list[float] = []
    done = threading.Event()

    def work():
        lt.tune(profile=["minimum_time", "minimum_energy"], starts=4, max_iters=60)
        done.set()

    worker = threading.Thread(target=work)
    start = time.perf_counter()
    worker.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    worker.join()
    took = time.perf_counter() - start
    gaps = [b - a for a, b in zip(ticks, ticks[1:])]
    # The main thread kept running Python the whole time: no gap near the tune's length.
    assert took > 0.2 and len(ticks) > 50 and max(gaps) < took / 4, (took, len(ticks), max(gaps))


def test_ctrl_c_stops_a_tune_and_raises_keyboard_interrupt():
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        lt.tune(starts=40, max_iters=400)
    # The default tune at this budget takes minutes; the stop comes at the next run.
    assert time.perf_counter() - start < 5.0
    timer.join()


def test_warnings_of_the_command_are_python_warnings(capfd):
    with pytest.warns(RuntimeWarning) as caught:
        with pytest.raises(lt.FmuError) as e:
            lt.tune(profile="minimum_time", plant_fmu=lt.fmu_path("QuadrotorPlant"), fmu_timeout=1e-6, starts=1,
                    max_iters=4, noise_seeds=1)
    texts = [str(w.message) for w in caught]
    # Each failed run's report (from the workers' threads), then the count at the end.
    runs = [t for t in texts if "did not answer within 0.000001 s (--fmu-timeout) and was killed" in t]
    assert runs and all("the run is scored as failed" in t for t in runs), texts
    assert texts[-1].endswith("failed in the plant's worker processes (each reported above) and were scored as failed")
    assert len(runs) == int(texts[-1].split()[0])
    assert [m for m in e.value.messages if m.startswith("warning: ")] == ["warning: " + t for t in texts]
    # They point at the caller's line, not into the package.
    assert {w.filename for w in caught} == {__file__}
    # Nothing of it went to the process's stderr.
    assert "did not answer" not in capfd.readouterr().err


def test_loaded_fmus_are_kept_between_calls_until_an_archive_changes(tmp_path):
    import shutil

    folder = tmp_path / "fmus"
    shutil.copytree(lt.fmu_path("QuadrotorPlant").parent, folder)

    def plant_version() -> str:
        backend = lt.tune(profile="minimum_time", starts=1, max_iters=3, fmu_dir=folder).raw["backend"]
        return next(f["fmi_version"] for f in backend["fmus"] if f["role"] == "plant")

    assert plant_version() == "2.0"
    assert plant_version() == "2.0"
    # The same path, another archive (the FMI 3.0 plant): loaded anew, not the kept set.
    shutil.copyfile(lt.fmu_path("QuadrotorPlant", fmi_version="3.0"), folder / "QuadrotorPlant.fmu")
    assert plant_version() == "3.0"


def test_ctrl_c_keeps_and_writes_the_profiles_a_tune_finished(tmp_path):
    out = tmp_path / "gains"

    def interrupt_on_the_second(p: lt.Progress) -> None:
        if p.label.startswith("[2/2]") and p.done == 0:
            _thread.interrupt_main()  # what Ctrl-C does

    with pytest.raises(KeyboardInterrupt):
        lt.tune(profile=["minimum_time", "minimum_energy"], starts=2, max_iters=20, heatmap_grid=0, out=out,
                progress=interrupt_on_the_second)
    import json

    table = json.loads((out / "gains.json").read_text())
    assert [p["profile"] for p in table["profiles"]] == ["minimum_time"]


@pytest.mark.parametrize("command", ["tune", "evaluate", "simulate", "schedule", "profiles", "reference-trace"])
def test_no_numeric_option_takes_nan_infinity_or_a_huge_negative(command):
    """Every numeric option of the command, given NaN, infinity or -1e300 (a pair for a range),
    is refused before any work, naming itself; none is ignored because another flag is absent
    (--ki without --kp/--kd, the scenario set's flags without --robust, --flare in a hover)."""
    from landing_autotuner import _options

    call = {"tune": lt.tune, "evaluate": lt.evaluate, "simulate": lt.simulate, "schedule": lt.schedule,
            "profiles": lt.profiles, "reference-trace": lt.reference_trace}[command]
    base = {"profile": "minimum_time"} if command in ("reference-trace", "tune", "schedule") else {}
    tried = 0
    for name, (kind, _help, default) in _options.options(command).items():
        if kind != "value" or default is None or name in base:
            continue
        try:
            float(default.split(",")[0])
        except ValueError:
            continue  # not a number (a path, a profile, a mode)
        for bad in (math.nan, math.inf, -1e300):
            value = (bad, bad) if "," in default else bad
            with pytest.raises(ValueError) as e:
                call(**{name: value}, **base)
            flag = name.replace("_", "-")
            assert any(w in str(e.value) for w in (flag, name, name.removesuffix("_range"))), (name, str(e.value))
            tried += 1
    assert tried >= 9
