"""The FMUs in DNV's libcosim (libcosimpy, FMI 2.0, built on the FMI Library that OpenModelica
and PyFMI also use): every parameter is visible and settable, the FMI 2.0 `profile` parameter
included (written as an Integer: the FMI Library ignores FMI 2.0 Enumeration variables), and the
reference it flies there is the one `landing` computes."""

import pytest
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from conftest import MODELS, PROFILES, fmu_path, reference_trace, unit


def execution(model):
    ex = CosimExecution.from_step_size(step_size=5_000_000)  # 5 ms in ns
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path(model, "2.0")), instance_name=model))
    return ex, idx, {v.name.decode(): v.reference for v in ex.slave_variables(idx)}


@pytest.mark.parametrize("model", MODELS)
def test_every_variable_is_visible(model):
    _, _, names = execution(model)
    declared = {v.name for v in unit(model, "2.0").md.modelVariables}
    assert declared <= set(names), f"libcosim lost {sorted(declared - set(names))}"


@pytest.mark.parametrize("profile", PROFILES[:3])
def test_profile_can_be_set_and_flies_the_landing_reference(profile, cli):
    ex, idx, names = execution("LandingReference")
    assert ex.integer_initial_value(idx, names["profile"], PROFILES.index(profile) + 1)
    assert ex.real_initial_value(idx, names["h_end"], 0.0)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.simulate_until(target_time=500_000_000)  # 0.5 s
    assert obs.last_integer_values(idx, [names["profile"]]) == [PROFILES.index(profile) + 1]
    want = reference_trace(cli, profile, stop=0.5)
    got = obs.last_real_values(idx, [names["z_ref"], names["vz_ref"]])
    assert got[0] == pytest.approx(want["z_ref"][-1], abs=1e-12)
    assert got[1] == pytest.approx(want["vz_ref"][-1], abs=1e-12)
