"""The FMUs reproduce the native `landing` crate, as printed by `autotuner plant-trace` and
`autotuner reference-trace`: reals to 1e-12 (absolute below magnitude 1, relative above),
booleans exactly. After a doStep from t to t + h the outputs are the values at t + h."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import (
    DT,
    PLANT_OUTPUTS,
    PROFILES,
    REFERENCE_OUTPUTS,
    VERSIONS,
    Sim,
    assert_trace_matches,
    concat,
    plant_trace,
    reference_trace,
    run_plant,
    run_reference,
    sample,
    thrust_table,
    unit,
)

# --------------------------------------------------------------------------------------------
# QuadrotorPlant
# --------------------------------------------------------------------------------------------


def check_scenario_covers_the_regimes(trace, t_max):
    """The thrust table is only useful if it descends, saturates, lands and lifts off again."""
    assert min(trace["vz"]) < -1.0, "the drone never descends"
    assert max(trace["thrust"]) > 0.999 * t_max, "the thrust never saturates at T_max"
    assert max(trace["thrust"]) <= t_max, "the thrust exceeds T_max"
    assert min(trace["thrust"]) < 1e-6 * t_max, "the thrust never saturates at 0"
    ground = trace["on_ground"]
    first = ground.index(True)
    assert first > 0 and False in ground[first:], "no touchdown followed by a lift-off"
    assert trace["touchdown_speed"][-1] > 1.0, "no touchdown speed recorded"


@pytest.mark.parametrize("tau_motor", [0.0, 0.02])
@pytest.mark.parametrize("version", VERSIONS)
def test_plant_low_level_api_matches_cli(version, tau_motor, cli, tmp_path):
    thrust = thrust_table()
    want = plant_trace(cli, thrust, tmp_path, tau_motor=tau_motor)
    with Sim("QuadrotorPlant", version) as sim:
        sim.init(z0=2.0, vz0=0.0, tau_motor=tau_motor)
        t_max = sim.get("T_max")
        got = concat(sample(sim, PLANT_OUTPUTS), run_plant(sim, thrust))
        assert sim.get("time") == pytest.approx(len(thrust) * DT, abs=1e-12)
        sim.terminate()
        assert sim.log == [], sim.log_text()
    check_scenario_covers_the_regimes(want, t_max)
    assert_trace_matches(got, want, PLANT_OUTPUTS, f"QuadrotorPlant FMI {version}, tau_motor {tau_motor}")


def step_signal(values, dt=DT):
    """An fmpy input table holding values[k] over [k dt, (k+1) dt] (duplicated time points make
    fmpy switch exactly at the step boundaries instead of interpolating)."""
    rows = []
    for k, u in enumerate(values):
        rows += [(k * dt, u), ((k + 1) * dt, u)]
    return np.array(rows, dtype=[("time", np.double), ("thrust_cmd", np.double)])


@pytest.mark.parametrize("version", VERSIONS)
def test_plant_simulate_fmu_matches_cli(version, cli, tmp_path):
    thrust = thrust_table()
    want = plant_trace(cli, thrust, tmp_path, tau_motor=0.02)
    result = simulate_fmu(
        str(unit("QuadrotorPlant", version).path),
        fmi_type="CoSimulation",
        start_time=0.0,
        stop_time=len(thrust) * DT,
        step_size=DT,
        output_interval=DT,
        start_values={"tau_motor": 0.02},
        input=step_signal(thrust),
        output=list(PLANT_OUTPUTS),
    )
    assert len(result) == len(thrust) + 1, f"simulate_fmu returned {len(result)} samples"
    assert np.allclose(result["time"], np.arange(len(thrust) + 1) * DT, rtol=0, atol=1e-9)
    got = {name: list(result[name]) for name in PLANT_OUTPUTS}
    assert_trace_matches(got, want, PLANT_OUTPUTS, f"QuadrotorPlant FMI {version} via simulate_fmu")


# --------------------------------------------------------------------------------------------
# LandingReference
# --------------------------------------------------------------------------------------------

REFERENCE_CASES = (
    [dict(profile=p) for p in PROFILES]
    + [dict(profile=p, h_end=0.5, t_start=1.0) for p in PROFILES]
    + [
        dict(profile="minimum_energy", beta=1e-12),
        dict(profile="minimum_energy", h_start=1.5, beta=1e-9, t_start=0.25),
        dict(profile="velocity_penalized", beta=0.1),
        dict(profile="velocity_penalized", t_land=2.5),
        dict(profile="velocity_penalized", beta=0.1, t_land=3.0),
        dict(profile="velocity_penalized_paper", beta=2e-6),
        dict(profile="energy_optimal", t_land=1.5),
        dict(profile="energy_optimal", v_touchdown=0.3),
        dict(profile="energy_optimal", h_start=4.0, h_end=0.5, t_start=0.5, t_land=2.0, v_touchdown=0.5),
    ]
)


def case_id(case):
    return ",".join(f"{k}={v}" for k, v in case.items())


def fmu_parameters(case):
    params = dict(case)
    params["profile"] = PROFILES.index(case["profile"]) + 1  # the enumeration's value
    return params


def check_calculated(case, duration, beta_used, want):
    """duration and beta_used are sane and consistent with the native trace."""
    what = f"{case_id(case)}: duration {duration!r}, beta_used {beta_used!r}"
    assert math.isfinite(duration) and 0.0 < duration < 60.0, what
    if case["profile"] in ("minimum_time", "energy_optimal"):
        assert beta_used == 0.0, what
    else:
        assert math.isfinite(beta_used) and 0.0 < beta_used <= 1.0, what
    if "beta" in case:
        assert beta_used == case["beta"], what
    if case["profile"] in ("velocity_penalized", "energy_optimal") and "t_land" in case:
        assert duration == case["t_land"], what
    t_start = case.get("t_start", 0.0)
    h_start, h_end = case.get("h_start", 2.0), case.get("h_end", 0.0)
    for t, z, landed in zip(want["t"], want["z_ref"], want["landed"]):
        if t < t_start:
            assert z == h_start and not landed, f"{what}: before t_start at t = {t}: z_ref {z}, landed {landed}"
        if t < t_start + duration - 1e-9:
            assert not landed, f"{what}: landed at t = {t}, before t_start + duration"
        elif t > t_start + duration + 1e-9:
            assert landed and z == h_end, f"{what}: at t = {t} after the descent: z_ref {z}, landed {landed}"


@pytest.mark.parametrize("case", REFERENCE_CASES, ids=case_id)
@pytest.mark.parametrize("version", VERSIONS)
def test_reference_matches_cli(version, case, cli):
    with Sim("LandingReference", version) as sim:
        sim.enter_init()
        sim.set(**fmu_parameters(case))
        during_init = sim.get("duration", "beta_used")  # initial unknowns, computed in init mode
        sim.exit_init()
        duration, beta_used = sim.get("duration", "beta_used")
        assert during_init == [duration, beta_used], "calculated parameters differ in and after init mode"
        # 5 s, or past the end of the descent if it is longer (the paper's profile: ~15 s)
        stop = max(5.0, math.ceil(case.get("t_start", 0.0) + duration) + 1.0)
        got = concat(sample(sim, REFERENCE_OUTPUTS), run_reference(sim, round(stop / DT)))
        sim.terminate()
        assert sim.log == [], sim.log_text()
    want = reference_trace(cli, stop=stop, **case)
    assert_trace_matches(got, want, REFERENCE_OUTPUTS, f"LandingReference FMI {version} {case_id(case)}")
    check_calculated(case, duration, beta_used, want)


@pytest.mark.parametrize("version", VERSIONS)
def test_reference_simulate_fmu_matches_cli(version, cli):
    case = dict(profile="velocity_penalized", h_end=0.5, t_start=1.0)
    want = reference_trace(cli, stop=5.0, **case)
    result = simulate_fmu(
        str(unit("LandingReference", version).path),
        fmi_type="CoSimulation",
        start_time=0.0,
        stop_time=5.0,
        step_size=DT,
        output_interval=DT,
        start_values=fmu_parameters(case),
        output=list(REFERENCE_OUTPUTS),
    )
    assert len(result) == len(want["t"])
    got = {name: list(result[name]) for name in REFERENCE_OUTPUTS}
    assert_trace_matches(got, want, REFERENCE_OUTPUTS, f"LandingReference FMI {version} via simulate_fmu")


def test_fmi3_do_step_reports_a_complete_step():
    with Sim("QuadrotorPlant", "3.0") as sim:
        sim.init()
        for k in range(3):
            event, terminate, early_return, last_time = sim.fmu.doStep(k * DT, DT)
            assert (event, terminate, early_return) == (False, False, False)
            assert last_time == pytest.approx((k + 1) * DT, abs=1e-15)
