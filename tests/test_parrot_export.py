"""`gains_parrot.m` is tuned in the Simulink Parrot model's own altitude loop, and flies there what
the tuner reports: its gains, put into a Python transcription of the model's law
(thrust = P_z e + I_z int(e) - D_z vz + m g: hover feedforward, derivative on the measured
velocity, the reference as given) over our plant, sensing and reference FMUs in fmpy, cost what
the file says, no more than Table 2's gains there, and less than the default loop's gains
(reference feedforward, derivative on the error, replanning guidance), which the file used to
carry."""

import json
import re
import subprocess

import pytest

from fmpy_loop import PAPER_GAINS, Loop, autotuner_bin, fmu_root

ROW = re.compile(
    r"^autotuner_gains\.(\w+) = struct\('P_z', ([^,]+), 'I_z', ([^,]+), 'D_z', ([^,]+), 'cost', ([^,]+), "
    r"'table2_cost', ([^)]+)\);$", re.M)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("parrot") / "gains"
    args = [str(autotuner_bin()), "tune", "--quiet", "--heatmap-grid", "0", "--fmu-dir", str(fmu_root() / "2.0"),
            "--out", str(out)]
    for p in sorted(PAPER_GAINS):
        args += ["--profile", p]
    subprocess.run(args, check=True, capture_output=True)
    text = (out / "gains_parrot.m").read_text()
    rows = {m[1]: tuple(float(x) for x in m.groups()[1:]) for m in ROW.finditer(text)}
    default = {r["profile"]: r["gains"] for r in json.loads((out / "gains.json").read_text())["profiles"]}
    return text, rows, default


def test_the_file_states_the_loop_it_was_tuned_in(exported):
    text, rows, _ = exported
    assert "%   thrust = P_z e + I_z int(e) - D_z vz + m g\n" in text
    assert ("autotuner_loop = struct('feedforward', 'hover', 'derivative', 'measurement', 'reference', "
            "'open_loop');") in text
    assert sorted(rows) == sorted(PAPER_GAINS)


@pytest.fixture(scope="module")
def loop():
    loop = Loop(fmu_root() / "2.0")
    yield loop
    loop.close()


@pytest.mark.parametrize("profile", sorted(PAPER_GAINS))
def test_the_exported_gains_fly_the_reported_cost_in_the_parrot_loop(exported, loop, profile):
    _, rows, default = exported
    p_z, i_z, d_z, cost, table2_cost = rows[profile]
    flown = loop.evaluate(profile, p_z, d_z, ki=i_z, controller="python", parrot=True)
    # The target is 10 %; an exact transcription of the loop gives the same runs.
    assert flown == pytest.approx(cost, rel=1e-9), f"{profile}: flown {flown}, file {cost}"
    kp, kd = PAPER_GAINS[profile]
    table2 = loop.evaluate(profile, kp, kd, controller="python", parrot=True)
    assert table2 == pytest.approx(table2_cost, rel=1e-9)
    assert cost <= table2, f"{profile}: tuned {cost} vs Table 2 {table2} in the Parrot loop"
    # The default loop's gains are tuned for the reference's feedforward: in the Parrot loop
    # they track worse than the gains tuned there.
    g = default[profile]
    other = loop.evaluate(profile, g["kp"], g["kd"], ki=g["ki"], controller="python", parrot=True)
    assert other > cost, f"{profile}: default-loop gains {g} cost {other} vs {cost}"
