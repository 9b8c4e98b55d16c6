"""AltitudeController in fmpy against an independent transcription of eq 60: the sampled PID
with one period of computation delay (the command after the step [t, t + h] comes from the
inputs held over it), for each derivative and feedforward mode, with anti-windup on and off,
through saturation; its start value, its step-size and parameter checks. (The FMU equals
`landing::control` inside the tuner's loop bit for bit: test_fmpy_loop.py and
autotuner/tests/fmu_backend.rs.)"""

import struct

import pytest

from conftest import DT, ERROR, OK, VERSIONS, controller_inputs, run_controller, status_of

M, G = 0.068, 9.81
T_MAX = 1.3065735071096325  # the Rolling Spider's n K_a omega_max^2 (the FMU's default thrust_max)


def python_pid(inputs, kp, ki, kd, derivative=1, feedforward=1, anti_windup=True, t_max=T_MAX, dt=DT):
    """thrust = ff + Kp e + Ki I + Kd de, clamped to [0, t_max], with conditional integration;
    one command per input sample (landing/src/control.rs, written again)."""
    integral, out = 0.0, []
    for z_ref, vz_ref, thrust_ff, z, vz in inputs:
        e = z_ref - z
        de = vz_ref - vz if derivative == 1 else -vz
        ff = M * G if feedforward == 1 else thrust_ff
        base = ff + kp * e + kd * de
        candidate = integral + e * dt
        with_i = base + ki * candidate
        winds_up = (with_i > t_max and ki * e > 0.0) or (with_i < 0.0 and ki * e < 0.0)
        if not (anti_windup and winds_up):
            integral = candidate
        out.append(min(max(base + ki * integral, 0.0), t_max))
    return out


def bits(xs):
    return [struct.pack("<d", x) for x in xs]


CASES = {
    "simulink-defaults": dict(Kp=0.8, Ki=0.01, Kd=0.3),
    "table2-min-energy": dict(Kp=6.467, Ki=0.01, Kd=0.376),
    "reference-ff": dict(Kp=2.0, Ki=0.3, Kd=0.7, feedforward=2),
    "derivative-on-measurement": dict(Kp=2.0, Ki=0.3, Kd=0.7, derivative=2),
    "stiff-windup": dict(Kp=20.0, Ki=5.0, Kd=0.2, feedforward=2),
    "stiff-no-anti-windup": dict(Kp=20.0, Ki=5.0, Kd=0.2, feedforward=2, anti_windup=False),
    "lower-limit": dict(Kp=1.5, Ki=0.1, Kd=0.4, thrust_max=0.9),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("version", VERSIONS)
def test_commands_match_a_python_transcription_bit_for_bit(version, case, new_sim):
    params = CASES[case]
    inputs = controller_inputs(800)
    sim = new_sim("AltitudeController", version).init(**params)
    assert sim.get("thrust_cmd") == M * G, "before the first step the command is m g"
    got = run_controller(sim, inputs)["thrust_cmd"]
    names = {"Kp": "kp", "Ki": "ki", "Kd": "kd", "thrust_max": "t_max"}
    kw = {names.get(k, k): v for k, v in params.items()}
    want = python_pid(inputs, **kw)
    assert bits(got) == bits(want), next(
        f"step {i}: FMU {a!r}, Python {b!r}" for i, (a, b) in enumerate(zip(got, want)) if a != b
    )
    t_max = params.get("thrust_max", T_MAX)
    if case.startswith("stiff"):
        assert t_max in got and 0.0 in got, "the stiff cases must saturate both ways"
    assert all(0.0 <= u <= t_max for u in got)
    assert sim.log == [], sim.log_text()


@pytest.mark.parametrize("version", VERSIONS)
def test_anti_windup_changes_the_recovery(version, new_sim):
    # Saturated for a second: with conditional integration the command leaves T_max as soon as
    # the error turns; without it the wound-up integral holds it there.
    inputs = [(2.0, 0.0, M * G, 1.0, 0.0)] * 200 + [(1.0, 0.0, M * G, 1.2, 0.0)] * 20
    on = run_controller(new_sim("AltitudeController", version, name="on").init(Kp=5.0, Ki=2.0, Kd=0.0),
                        inputs)["thrust_cmd"]
    off = run_controller(new_sim("AltitudeController", version, name="off").init(Kp=5.0, Ki=2.0, Kd=0.0,
                                                                                 anti_windup=False),
                         inputs)["thrust_cmd"]
    assert on[199] == off[199] == T_MAX
    assert on[200] < M * G
    assert off[200] == T_MAX


@pytest.mark.parametrize("version", VERSIONS)
def test_hover_start_value_follows_mass_and_gravity(version, new_sim):
    sim = new_sim("AltitudeController", version).init(m=0.08, g=9.7)
    assert sim.get("thrust_cmd") == pytest.approx(0.08 * 9.7, abs=1e-15)


@pytest.mark.parametrize("version", VERSIONS)
def test_step_size_must_equal_the_sample_time(version, new_sim):
    sim = new_sim("AltitudeController", version).init(sample_time=0.01)
    assert status_of(sim.fmu.doStep, 0.0, DT) == ERROR
    assert "sample_time" in sim.log_text(), sim.log_text()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_thrust_limit_below_hover_is_refused_at_initialization(version, new_sim):
    sim = new_sim("AltitudeController", version)
    sim.enter_init()
    sim.set(thrust_max=0.5)  # < m g = 0.667 N
    assert status_of(sim.fmu.exitInitializationMode) == ERROR
    assert "t_max" in sim.log_text() and "m g" in sim.log_text(), sim.log_text()


@pytest.mark.parametrize("version", VERSIONS)
def test_enumeration_values_outside_their_items_are_refused(version, new_sim):
    sim = new_sim("AltitudeController", version)
    sim.enter_init()
    kind, vr = sim._kind("feedforward")
    for bad in (0, 3):
        status = status_of(sim.set_vr, kind, vr, bad)
        assert status != OK, f"feedforward = {bad} accepted"
    assert "feedforward" in sim.log_text(), sim.log_text()
