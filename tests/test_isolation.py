"""A foreign plant cannot take the tuner down: `--plant-fmu` runs the plant in worker processes.

The plants are `vertical_plant.py` (pythonfmu) with one fault each, built here:

- CrashingPlant reads address 0 in `do_step` from t = 1.5 s: SIGSEGV, every run.
- HangingPlant sleeps an hour in `do_step` from t = 1.5 s, every run.
- CrashesWhenPushed reads address 0 when the thrust command exceeds 1.4 m g: a fault at some
  gains only (Kp about 10 and above; Table 2's and the tuned gains peak at 1.22-1.27 m g), as a
  plant with a numerical blow-up in its own code has.
- NaNPlant answers z = NaN from t = 1.5 s.
- ChattyPlant prints a line to its stdout every step (in-process that line would land in the
  tuner's --json on stdout).

What is asserted: every failed run is reported with the FMU, how the worker ended (the
signal, or the timeout), the call in flight and its simulation time, the run (profile, noise
seed, gains) and a count at the end; a tune whose every run failed exits 1 saying so, one that
failed at some gains completes with exit 0 around them; no worker outlives the tuner; the
isolated plant gives the in-process numbers, on one worker or two. Bad flags are in
`autotuner/tests/cli.rs`; the wire format and the timeout path without Python in
`autotuner/tests/isolated_plant.rs`.

Budget: each tune here is `--starts 1 --max-iters 8 --noise-seeds 2` (Nelder-Mead stops at
once on a cost that is the failure cost everywhere); the module takes about a minute.
"""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess

import pytest

from conftest import fmu_dir
from test_own_plant import HERE, autotuner, build

SMALL = ("--profile", "minimum_energy", "--starts", "1", "--max-iters", "8", "--noise-seeds", "2")

FAULTS = {
    "crash": ("CrashingPlant", "import ctypes", "if current_time >= 1.5:\n            ctypes.string_at(0)"),
    "hang": ("HangingPlant", "import time", "if current_time >= 1.5:\n            time.sleep(3600)"),
    "pushed": ("CrashesWhenPushed", "import ctypes",
               "if self.thrust_cmd > 1.4 * self.m * self.g:\n            ctypes.string_at(0)"),
    "nan": ("NaNPlant", "import math",
            "if current_time >= 1.5:\n            super().do_step(current_time, step_size)\n"
            "            self.z = math.nan\n            return True"),
    "chatty": ("ChattyPlant", "import sys", "print('step', current_time, file=sys.stdout, flush=True)"),
}


# Counts its runs in the file $RUN_LOG (one byte each, appended: the workers share it) and sends
# its tuner (the worker's parent) a SIGINT, as a Ctrl-C would, at run $INTERRUPT_AT.
INTERRUPTING = """import os
import signal
from vertical_plant import VerticalPlant


class InterruptingPlant(VerticalPlant):
    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        log = os.environ.get("RUN_LOG")
        if log:
            fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
            os.write(fd, b"r")
            # This run's number: where its own append ended (the file's size may already be
            # past it, with two workers appending).
            run = os.lseek(fd, 0, os.SEEK_CUR)
            os.close(fd)
            if run == int(os.environ.get("INTERRUPT_AT", "0")):
                os.kill(os.getppid(), signal.SIGINT)
"""


@pytest.fixture(scope="module")
def plants(tmp_path_factory) -> dict[str, pathlib.Path]:
    src = tmp_path_factory.mktemp("faulty_src")
    shutil.copy(HERE / "vertical_plant.py", src)
    built = {"plant": build(src, "vertical_plant.py", tmp_path_factory.mktemp("plant"))}
    for key, (name, imports, fault) in FAULTS.items():
        (src / f"{key}.py").write_text(
            f"{imports}\nfrom vertical_plant import VerticalPlant\n\n\n"
            f"class {name}(VerticalPlant):\n"
            f"    def do_step(self, current_time, step_size):\n"
            f"        {fault}\n"
            f"        return super().do_step(current_time, step_size)\n"
        )
        built[key] = build(src, f"{key}.py", tmp_path_factory.mktemp(key))
    (src / "interrupting.py").write_text(INTERRUPTING)
    built["interrupting"] = build(src, "interrupting.py", tmp_path_factory.mktemp("interrupting"))
    return built


def workers_of(fmu: pathlib.Path) -> list[str]:
    """Live (not zombie) plant-worker processes serving `fmu`."""
    ps = subprocess.run(["ps", "-eo", "stat=,args="], capture_output=True, text=True, check=True).stdout
    return [line for line in ps.splitlines()
            if "plant-worker" in line and str(fmu) in line and not line.lstrip().startswith("Z")]


def tune(cli, plant, *extra, threads=None):
    return autotuner(cli, "tune", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plant, *SMALL, "--json",
                     *extra, threads=threads)


def reports(stderr: str, model: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith(f"warning: FMU {model} (")]


def counted(stderr: str) -> int:
    """The N of the closing 'N runs failed in the plant's worker processes'."""
    lines = [line for line in stderr.splitlines() if "failed in the plant's worker processes" in line]
    assert len(lines) == 1, stderr[-2000:]
    return int(lines[0].split()[1])


def assert_full_report(line: str, *how: str):
    for part in (*how, "plant worker (pid", "in do step t = 1.50", "s, h = 0.005 s", "calls in flight:",
                 "run: profile minimum_energy from 2 m to 0.5 m", "noise seed", "gains Kp = ",
                 "the run is scored as failed and the next run starts a new worker"):
        assert part in line, f"{part!r} missing from: {line}"


def test_a_crashing_plant_fails_every_run_reported_and_the_tune_says_so(cli, plants):
    p = tune(cli, plants["crash"])
    assert p.returncode == 1, p.stderr[-3000:]
    lines = reports(p.stderr, "CrashingPlant")
    assert lines, p.stderr[-3000:]
    for line in lines:
        assert_full_report(line, "died (killed by signal 11 (SIGSEGV))")
    assert counted(p.stderr) == len(lines)
    assert "error: every run of the tuned gains failed, so they are no result" in p.stderr
    assert json.loads(p.stdout)["profiles"][0]["evaluation"]["error"], "the JSON says so too"
    assert workers_of(plants["crash"]) == []


def test_a_hanging_plant_is_killed_at_the_timeout_and_the_tune_ends(cli, plants):
    p = tune(cli, plants["hang"], "--fmu-timeout", "0.2")
    assert p.returncode == 1, p.stderr[-3000:]
    lines = reports(p.stderr, "HangingPlant")
    assert lines, p.stderr[-3000:]
    for line in lines:
        assert_full_report(line, "did not answer within 0.2 s (--fmu-timeout) and was killed")
    assert counted(p.stderr) == len(lines)
    assert workers_of(plants["hang"]) == []


def test_a_plant_that_crashes_at_some_gains_is_tuned_around_them(cli, plants):
    p = tune(cli, plants["pushed"], threads=2)
    assert p.returncode == 0, p.stderr[-3000:]
    lines = reports(p.stderr, "CrashesWhenPushed")
    assert lines, "the budget must reach gains that push the plant past 1.4 m g"
    for line in lines:
        assert "died (killed by signal 11 (SIGSEGV))" in line and "gains Kp = " in line, line
    assert counted(p.stderr) == len(lines)
    row = json.loads(p.stdout)["profiles"][0]
    assert row["evaluation"]["error"] is None and row["evaluation"]["cost"] < 1e6
    assert workers_of(plants["pushed"]) == []


def test_a_plant_answering_nan_is_named_with_the_output_and_the_call(cli, plants):
    p = autotuner(cli, "simulate", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["nan"],
                  "--profile", "minimum_energy", "--kp", "6.467", "--kd", "0.376")
    assert p.returncode == 1, p.stderr[-2000:]
    error = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(error) == 1, p.stderr
    for part in ("FMU NaNPlant (", "do step t = 1.50", "the output z = NaN is not finite"):
        assert part in error[0], error[0]


def test_the_isolated_plant_flies_the_in_process_numbers_on_one_worker_or_two(cli, plants):
    base = ("evaluate", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["plant"], "--json")
    there = json.loads(autotuner(cli, *base).stdout)
    here = json.loads(autotuner(cli, *base, "--in-process").stdout)
    assert there == here and there[0]["evaluation"]["error"] is None
    one, two = (tune(cli, plants["plant"], "--quiet", threads=n) for n in (1, 2))
    assert one.returncode == 0 and two.returncode == 0, (one.stderr, two.stderr)
    a, b = (json.loads(x.stdout)["profiles"][0] for x in (one, two))
    assert a["gains"] == b["gains"] and a["evaluation"]["cost"] == b["evaluation"]["cost"]
    assert a["evaluations"] == b["evaluations"]


def test_a_plant_printing_to_its_stdout_cannot_corrupt_the_results(cli, plants):
    base = ("evaluate", "--fmu-dir", fmu_dir() / "2.0", "--json")
    chatty = autotuner(cli, *base, "--plant-fmu", plants["chatty"])
    assert chatty.returncode == 0, chatty.stderr[-2000:]
    quiet = autotuner(cli, *base, "--plant-fmu", plants["plant"])
    assert json.loads(chatty.stdout) == json.loads(quiet.stdout)


def test_a_stopped_tune_keeps_and_writes_the_profiles_it_finished(cli, plants, tmp_path, monkeypatch):
    budget = ("--starts", "1", "--max-iters", "8", "--noise-seeds", "2", "--heatmap-grid", "0", "--json", "--quiet")
    base = ("tune", "--fmu-dir", fmu_dir() / "2.0", "--plant-fmu", plants["interrupting"], *budget)
    log = tmp_path / "runs"
    monkeypatch.setenv("RUN_LOG", str(log))
    alone = autotuner(cli, *base, "--profile", "minimum_time")
    assert alone.returncode == 0, alone.stderr[-2000:]
    first = json.loads(alone.stdout)["profiles"][0]
    # The first profile's runs: its search, then Table 2's gains and the Simulink defaults (two
    # noise seeds each). The SIGINT comes three runs into the second profile.
    runs = first["evaluations"] + 2 * 2
    assert log.stat().st_size == runs, (log.stat().st_size, runs)
    log.unlink()
    out = tmp_path / "out"
    monkeypatch.setenv("INTERRUPT_AT", str(runs + 3))
    p = autotuner(cli, *base, "--profile", "minimum_time", "--profile", "minimum_energy", "--out", out)
    assert p.returncode == 130, p.stderr[-3000:]
    assert "stopping: the profile in progress is dropped, the finished ones are kept and written" in p.stderr
    assert (f"stopped: Ctrl-C: finished minimum_time; missing minimum_energy; wrote the gain tables of the "
            f"finished profiles to {out} (not written, the stop came before them: gains_parrot.m") in p.stderr
    kept = json.loads((out / "gains.json").read_text())["profiles"]
    assert [r["profile"] for r in kept] == ["minimum_time"]
    assert kept[0]["gains"] == first["gains"] and kept[0]["evaluation"] == first["evaluation"]
    assert (out / "gains_minimum_time.params").is_file()
    assert not (out / "gains_parrot.m").exists() and not list(out.glob("*.ssp"))
    assert not list(out.glob(".*.tmp-*")), "no temporary file left"
    assert json.loads(p.stdout)["profiles"][0]["gains"] == first["gains"], "stdout has the finished profile"
    assert workers_of(plants["interrupting"]) == []
