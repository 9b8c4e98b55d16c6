"""Misuse through fmpy's low-level API: every call returns Error (or NULL from instantiate;
Discard for a min/max violation), logs a message that names the problem, and the process
survives (the test going on is the proof; `test_nasty_sequence_survives_in_a_subprocess` also
checks the exit code). The instances log their non-OK statuses (conftest's ERRORS_ONLY); with
loggingOn = false they log nothing at all."""

import math
import pathlib
import subprocess
import sys

import pytest

from conftest import DISCARD, DT, ERROR, MODELS, OK, VERSIONS, assert_logged, expect_error, status_of

HERE = pathlib.Path(__file__).resolve().parent
NAN, INF = math.nan, math.inf


def api(version):
    return "fmi2" if version == "2.0" else "fmi3"


# --------------------------------------------------------------------------------------------
# doStep
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["Instantiated", "InitializationMode", "Terminated"])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_do_step_outside_step_mode(version, model, where, new_sim):
    sim = new_sim(model, version)
    if where == "InitializationMode":
        sim.enter_init()
    elif where == "Terminated":
        sim.init()
        sim.step()
        sim.terminate()
    t = sim.time
    expect_error(sim, f"doStep in state {where}", sim.fmu.doStep, t, DT,
                 words=[f"{api(version)}DoStep", "illegal call sequence", where])


@pytest.mark.parametrize("h", [0.0, -0.0, -DT, NAN, INF], ids=["0", "-0", "negative", "nan", "inf"])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_do_step_rejects_bad_step_size(version, model, h, new_sim):
    sim = new_sim(model, version).init()
    sim.step()
    expect_error(sim, f"doStep(h={h})", sim.fmu.doStep, sim.time, h,
                 words=[f"{api(version)}DoStep", "communicationStepSize", "must be finite and > 0"])


@pytest.mark.parametrize("t", [NAN, 1.0, -DT], ids=["nan", "ahead", "behind"])
@pytest.mark.parametrize("version", VERSIONS)
def test_do_step_rejects_wrong_communication_point(version, t, new_sim):
    sim = new_sim("QuadrotorPlant", version).init()
    expect_error(sim, f"doStep(t={t}) at t = 0", sim.fmu.doStep, t, DT, words=["currentCommunicationPoint"])


@pytest.mark.parametrize("version", VERSIONS)
def test_null_instance_pointer_returns_error(version, new_sim):
    """No instance, so no logger to report through: only the status can be checked."""
    sim = new_sim("QuadrotorPlant", version)
    f = sim.fmu
    if version == "2.0":
        assert status_of(f.fmi2DoStep, None, 0.0, DT, 1) == ERROR
        assert status_of(f.fmi2ExitInitializationMode, None) == ERROR
    else:
        assert status_of(f.fmi3DoStep, None, 0.0, DT, True, None, None, None, None) == ERROR
        assert status_of(f.fmi3ExitInitializationMode, None) == ERROR
    # the real instance is untouched
    sim.init()
    sim.step()
    assert sim.log == [], sim.log_text()


# --------------------------------------------------------------------------------------------
# Values
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("version", VERSIONS)
def test_non_finite_input_rejected(version, value, new_sim):
    sim = new_sim("QuadrotorPlant", version).init()
    sim.set(thrust_cmd=0.5)
    sim.step()
    expect_error(sim, f"set thrust_cmd = {value}", lambda: sim.set(thrust_cmd=value),
                 words=["thrust_cmd", "not finite"])
    assert sim.get("thrust_cmd") == 0.5, "a rejected value was stored"


@pytest.mark.parametrize("value", [NAN, INF], ids=["nan", "inf"])
@pytest.mark.parametrize("version", VERSIONS)
def test_non_finite_parameter_rejected(version, value, new_sim):
    sim = new_sim("LandingReference", version)
    sim.enter_init()
    expect_error(sim, f"set t_start = {value}", lambda: sim.set(t_start=value), words=["t_start", "not finite"])


@pytest.mark.parametrize("access", ["get real", "set real", "get boolean", "get integer"])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_unknown_value_reference(version, model, access, new_sim):
    sim = new_sim(model, version).init()
    kind = {"real": "Float64", "boolean": "Boolean", "integer": "Int32"}[access.split()[1]]
    if access.startswith("get"):
        call = (sim.get_vr, kind, 4242)
    else:
        call = (sim.set_vr, kind, 4242, 1.0)
    expect_error(sim, f"{access} of vr 4242", *call, words=["unknown value reference 4242"])


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_variable_type(version, new_sim):
    sim = new_sim("QuadrotorPlant", version).init()
    expect_error(sim, "getBoolean of z (a Real)", sim.get_vr, "Boolean", 2, words=["z", "not of type Boolean"])


@pytest.mark.parametrize(
    "model,name,value",
    [("QuadrotorPlant", "m", 0.1), ("QuadrotorPlant", "z0", 1.0), ("QuadrotorPlant", "n_rotors", 6),
     ("LandingReference", "h_start", 3.0), ("LandingReference", "profile", 2)],
)
@pytest.mark.parametrize("version", VERSIONS)
def test_fixed_parameter_after_initialization(version, model, name, value, new_sim):
    sim = new_sim(model, version).init()
    sim.step()
    before = sim.get(name)
    expect_error(sim, f"set {name} in step mode", lambda: sim.set(**{name: value}),
                 words=[name, "cannot be set", "StepMode"])
    assert sim.get(name) == before


@pytest.mark.parametrize(
    "model,name",
    [("QuadrotorPlant", "T_max"), ("QuadrotorPlant", "z"), ("QuadrotorPlant", "on_ground"),
     ("LandingReference", "duration"), ("LandingReference", "z_ref")],
)
@pytest.mark.parametrize("version", VERSIONS)
def test_calculated_parameters_and_outputs_cannot_be_set(version, model, name, new_sim):
    sim = new_sim(model, version)
    sim.enter_init()
    value = True if name == "on_ground" else 1.0
    expect_error(sim, f"set {name}", lambda: sim.set(**{name: value}), words=[name, "cannot be set"])


@pytest.mark.parametrize(
    "model,name,value",
    [("QuadrotorPlant", "eta", 2.0), ("QuadrotorPlant", "m", -1.0), ("QuadrotorPlant", "z0", -0.1),
     ("QuadrotorPlant", "n_rotors", 0), ("QuadrotorPlant", "n_rotors", 17),
     ("LandingReference", "v_touchdown", -0.1), ("LandingReference", "v_touchdown", 101.0),
     ("LandingReference", "beta", 1.5), ("LandingReference", "h_start", -1.0)],
)
@pytest.mark.parametrize("version", VERSIONS)
def test_value_outside_min_max(version, model, name, value, new_sim):
    """Discard (FMI 3.0 names min/max violations as its example for Discard; FMI 2.0 TypeDefinitions:
    Discard on a parameter): nothing is stored and the instance goes on."""
    sim = new_sim(model, version)  # parameters may be set right after instantiation
    expect_error(sim, f"set {name} = {value}", lambda: sim.set(**{name: value}), words=[name, "outside the range"],
                 status=DISCARD)
    sim.init()  # still Instantiated, not in an error state
    sim.step()
    assert sim.get(name) == new_sim(model, version).init().get(name), "a discarded value was stored"


@pytest.mark.parametrize("value", [6, 0])
@pytest.mark.parametrize("version", VERSIONS)
def test_enumeration_value_that_is_no_item(version, value, new_sim):
    sim = new_sim("LandingReference", version)
    expect_error(sim, f"set profile = {value}", lambda: sim.set(profile=value),
                 words=["profile", "not an item of the enumeration"])


@pytest.mark.parametrize("version", VERSIONS)
def test_logging_off_means_no_log_messages(version, new_sim):
    """loggingOn = false: not even the errors are logged (FMI 3.0 2.3.1: "the logMessage
    callback function must not be called by the FMU"; FMI 2.0: only enabled categories)."""
    sim = new_sim("QuadrotorPlant", version, logging_on=False)
    assert status_of(sim.fmu.doStep, 0.0, DT) == ERROR
    bad = new_sim("QuadrotorPlant", version, token="{nope}", instantiate=False)
    assert not bad.try_instantiate(logging_on=False)
    assert sim.log == [] and bad.log == [], sim.log_text() + bad.log_text()


# --------------------------------------------------------------------------------------------
# Instantiation and freeing
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_token_gives_null(version, model, new_sim):
    bad = "{00000000-0000-0000-0000-000000000000}"
    sim = new_sim(model, version, token=bad, instantiate=False)
    assert not sim.try_instantiate(), "instantiate accepted a wrong GUID / instantiationToken"
    what = "GUID" if version == "2.0" else "instantiationToken"
    assert_logged(sim, f"instantiate with a wrong {what}", sim.log, [f"wrong {what}", bad])


@pytest.mark.parametrize("name", [b"", b"   ", None], ids=["empty", "blank", "NULL"])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_empty_or_null_instance_name_gives_null(version, model, name, new_sim):
    sim = new_sim(model, version, instantiate=False)
    assert not sim.try_instantiate(name=name), f"instantiate accepted the instance name {name!r}"
    assert_logged(sim, f"instantiate with the name {name!r}", sim.log, ["missing or empty instance name"])


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("version", VERSIONS)
def test_free_right_after_instantiate(version, model, new_sim):
    sim = new_sim(model, version)
    sim.free_instance()
    free = sim.fmu.fmi2FreeInstance if version == "2.0" else sim.fmu.fmi3FreeInstance
    free(None)  # NULL is ignored
    sim.instantiate()  # the library is still usable
    sim.init()
    sim.step()
    assert sim.log == [], sim.log_text()


# --------------------------------------------------------------------------------------------
# Configurations rejected at exitInitializationMode
# --------------------------------------------------------------------------------------------

INFEASIBLE = [
    ("LandingReference", dict(profile=2, beta=1e-14), ["minimum_energy", "beta", "feasibility edge"]),
    ("LandingReference", dict(h_end=2.0), ["h_start", "h_end"]),
    ("LandingReference", dict(h_end=3.0), ["h_start", "h_end"]),
    ("LandingReference", dict(profile=1, beta=0.1), ["beta", "does not apply to minimum_time"]),
    ("LandingReference", dict(profile=4, t_land=3.0), ["t_land", "applies only to velocity_penalized"]),
    ("LandingReference", dict(profile=4, beta=0.2), ["velocity_penalized_paper", "beta", "feasibility edge"]),
    ("LandingReference", dict(profile=3, t_land=0.01), ["velocity_penalized", "t_land", "too short"]),
    ("LandingReference", dict(profile=5, v_touchdown=7.0), ["energy_optimal", "v_touchdown", "fall at minimum thrust"]),
    ("LandingReference", dict(profile=5, t_land=0.9), ["energy_optimal", "t_land", "minimum time"]),
    ("LandingReference", dict(profile=5, t_land=20.0, v_touchdown=0.2), ["t_land", "2 h / v_touchdown"]),
    ("LandingReference", dict(profile=5, beta=0.1), ["beta", "does not apply to energy_optimal"]),
    ("LandingReference", dict(profile=1, v_touchdown=0.5), ["v_touchdown", "applies only to energy_optimal"]),
    ("QuadrotorPlant", dict(omega_min=3000.0), ["omega_min", "omega_max"]),
]


@pytest.mark.parametrize("model,params,words", INFEASIBLE,
                         ids=[",".join(f"{k}={v}" for k, v in p.items()) for _, p, _ in INFEASIBLE])
@pytest.mark.parametrize("version", VERSIONS)
def test_infeasible_configuration_rejected_at_exit_initialization(version, model, params, words, new_sim):
    sim = new_sim(model, version)
    sim.enter_init()
    sim.set(**params)  # each value is within its min/max: only the combination is infeasible
    expect_error(sim, f"exitInitializationMode with {params}", sim.exit_init,
                 words=[f"{api(version)}ExitInitializationMode", *words])


# --------------------------------------------------------------------------------------------
# Serialized states and the Error state
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("corruption", ["truncated", "empty", "garbage", "other model"])
@pytest.mark.parametrize("version", VERSIONS)
def test_corrupt_serialized_state_rejected(version, corruption, new_sim):
    sim = new_sim("LandingReference", version).init()
    state = sim.get_state()
    data = sim.serialize(state)
    sim.free_state(state)
    if corruption == "truncated":
        data = data[:-3]
    elif corruption == "empty":
        data = b""
    elif corruption == "garbage":
        data = bytes(range(200))
    else:
        plant = new_sim("QuadrotorPlant", version).init()
        s = plant.get_state()
        data = plant.serialize(s)
        plant.free_state(s)
    expect_error(sim, f"deserialize a {corruption} state", sim.deserialize, data, words=["serialized state"])


@pytest.mark.parametrize("version", VERSIONS)
def test_error_state_then_reset_recovers(version, new_sim):
    """After an Error the instance refuses to step, still answers getters, and reset brings it
    back: it then simulates exactly like a fresh instance."""
    sim = new_sim("QuadrotorPlant", version).init()
    sim.set(thrust_cmd=0.4)
    expect_error(sim, "set thrust_cmd = nan", lambda: sim.set(thrust_cmd=NAN), words=["thrust_cmd"])
    # FMI 3.0 2.3.1: after an Error the FMU is in Terminated (FMI 2.0 has an Error state)
    where = "Error" if version == "2.0" else "Terminated"
    expect_error(sim, "doStep after an error", sim.fmu.doStep, 0.0, DT, words=["illegal call sequence", where])
    assert sim.get("thrust_cmd") == 0.4
    assert status_of(sim.fmu.reset) == OK, sim.log_text()
    sim.init(z0=1.0)
    fresh = new_sim("QuadrotorPlant", version).init(z0=1.0)
    for s in (sim, fresh):
        s.set(thrust_cmd=0.4)
        for _ in range(10):
            s.step()
    assert sim.get("z", "vz", "energy") == fresh.get("z", "vz", "energy")


# --------------------------------------------------------------------------------------------
# The process survives a long nasty sequence
# --------------------------------------------------------------------------------------------


def test_nasty_sequence_survives_in_a_subprocess():
    p = subprocess.run([sys.executable, str(HERE / "nasty_sequence.py")], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, f"the child died with exit code {p.returncode}\nstdout:\n{p.stdout[-3000:]}\n" \
                              f"stderr:\n{p.stderr[-3000:]}"
    assert "survived" in p.stdout, p.stdout[-3000:]
    print(p.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------------------------
# Log messages
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_log_text_is_not_a_format_string(version, new_sim):
    """User text inside a message ('%s' in a token or a category name) arrives verbatim (the
    FMI 2.0 logger is printf-like, fmpy formats it with vsnprintf)."""
    token = "{%s%d%x%%}"
    sim = new_sim("LandingReference", version, token=token, instantiate=False)
    assert not sim.try_instantiate()
    assert_logged(sim, "wrong token with % signs", sim.log, [f"received {token}"])
    sim = new_sim("LandingReference", version, name="name%s%d")
    expect_error(sim, "setDebugLogging with an unknown category", sim.fmu.setDebugLogging, True, ["%s%s%d"],
                 words=['unknown log category "%s%s%d"'])


@pytest.mark.parametrize("version", VERSIONS)
def test_debug_logging_categories(version, new_sim):
    """Quiet by default; logCalls reports each call, logEvents the state transitions."""
    sim = new_sim("QuadrotorPlant", version).init()
    sim.step()
    assert sim.log == [], sim.log_text()
    sim.fmu.setDebugLogging(True, ["logCalls", "logEvents"])
    sim.step()
    sim.terminate()
    assert_logged(sim, "logCalls", sim.log, [f"{api(version)}DoStep"], status=OK)
    assert_logged(sim, "logEvents", sim.log, ["Terminated"], status=OK)
