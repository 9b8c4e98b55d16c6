"""LandingReference with `guidance = replan`, driven from fmpy with a controller of our own
(Python): it lands plants the open-loop reference crashes, reports an impossible landing once,
refuses inconsistent parameters naming them, restores its state mid-landing bit for bit, and
with `guidance = open_loop` ignores its inputs."""

import math

import pytest

from conftest import DT, ERROR, VERSIONS, Sim, bits, expect_error

NOMINAL_MASS, G, OMEGA_MAX = 0.068, 9.81, 2630.67
T_MAX = 1.306569  # the Rolling Spider's 4 K_a omega_max^2 [N]
LIMIT = 0.92 * T_MAX
MIN_TIME, ENERGY_OPTIMAL = 1, 5


def reference(version, guidance, **params):
    sim = Sim("LandingReference", version, logging_on=True)
    sim.init(profile=params.pop("profile", ENERGY_OPTIMAL), h_start=2.0, h_end=0.5, t_start=1.0, guidance=guidance,
             thrust_max=LIMIT, delay=0, **params)
    return sim


def plant(version, mass=NOMINAL_MASS, omega_max=OMEGA_MAX):
    sim = Sim("QuadrotorPlant", version)
    sim.init(z0=2.0, m=mass, omega_max=omega_max, thrust_cmd=NOMINAL_MASS * G)
    return sim


def fly(ref, pl, steps, guided, kp=2.0, kd=0.5, record=None):
    """The loop of the tuner's ideal sensing: exact z, vz, az to the reference (when guided),
    a PD on its reference plus its feedforward, one period late. Returns the lowest altitude."""
    u = NOMINAL_MASS * G
    lowest = math.inf
    for _ in range(steps):
        z, vz, az = pl.get("z", "vz", "az")
        if guided:
            ref.set(z_est=z, vz_est=vz, az_meas=az, thrust_cmd=u)
        t = ref.time
        ref.do_step(t, DT)
        pl.set(thrust_cmd=u)
        pl.do_step(t, DT)
        z_ref, vz_ref, ff = ref.get("z_ref", "vz_ref", "thrust_ff")
        if record is not None:
            record.append((z_ref, vz_ref, ff, *pl.get("z", "vz")))
        z, vz = pl.get("z", "vz")
        u = min(max(ff + kp * (z_ref - z) + kd * (vz_ref - vz), 0.0), LIMIT)
        lowest = min(lowest, z)
    return lowest


@pytest.mark.parametrize("version", VERSIONS)
def test_the_guided_reference_lands_a_heavy_weak_plant_the_open_loop_one_crashes(version):
    # 10 % payload, battery sag to 90 % of the rotor speed: the open-loop energy-optimal landing
    # (planned for the nominal vehicle) cannot brake in time; the guidance learns the weight
    # and replans.
    heavy = dict(mass=1.1 * NOMINAL_MASS, omega_max=0.9 * OMEGA_MAX)
    steps = round(5.0 / DT)
    open_loop = fly(reference(version, 1, omega_max=OMEGA_MAX * math.sqrt(0.92)), plant(version, **heavy), steps,
                    guided=False)
    ref = reference(version, 2)
    guided = fly(ref, plant(version, **heavy), steps, guided=True)
    assert open_loop < 0.5 - 0.1, f"open loop: down to {open_loop} m"
    assert guided > 0.5 - 0.02, f"guided: down to {guided} m"
    hover = ref.get("hover_thrust")
    assert abs(hover / (1.1 * NOMINAL_MASS * G) - 1.0) < 0.01, f"learned hover thrust {hover} N"
    assert ref.get("landed") and not ref.get("infeasible")


@pytest.mark.parametrize("version", VERSIONS)
def test_an_impossible_landing_is_flagged_and_logged_once(version):
    # No reserve, and a battery at 75 % of the rotor speed: the minimum-time switch comes too
    # late for this vehicle, and the guidance only learns it when it brakes.
    ref = reference(version, 2, profile=MIN_TIME, thrust_reserve=1.0)
    pl = plant(version, mass=1.1 * NOMINAL_MASS, omega_max=0.75 * OMEGA_MAX)
    flagged = 0
    u = NOMINAL_MASS * G
    for _ in range(round(3.0 / DT)):
        z, vz, az = pl.get("z", "vz", "az")
        ref.set(z_est=z, vz_est=vz, az_meas=az, thrust_cmd=u)
        t = ref.time
        ref.do_step(t, DT)
        pl.set(thrust_cmd=u)
        pl.do_step(t, DT)
        z_ref, vz_ref, ff = ref.get("z_ref", "vz_ref", "thrust_ff")
        assert all(math.isfinite(x) for x in (z_ref, vz_ref, ff))
        flagged += ref.get("infeasible")
        if ref.get("infeasible"):
            assert ff == LIMIT, "maximum braking: the most the loop may command"
        z, vz = pl.get("z", "vz")
        u = min(max(ff + 2.0 * (z_ref - z) + 0.5 * (vz_ref - vz), 0.0), LIMIT)
    assert flagged > 1
    said = [r for r in ref.log if "no landing is possible" in r.message]
    assert len(said) == 1, ref.log_text()
    assert said[0].status == 0 and said[0].category in ("logModel", "")


@pytest.mark.parametrize("version", VERSIONS)
def test_inconsistent_guidance_parameters_are_refused_naming_them(version):
    for params, words in (
        (dict(thrust_max=0.5), ["thrust_max"]),  # below the hover thrust
        (dict(h_end=2.5), ["h_start"]),  # h_end above h_start
        (dict(accel_noise=0.273, delay=0, tau_max=-1.0), ["tau_max"]),
    ):
        sim = Sim("LandingReference", version)
        sim.enter_init()
        sim.set(profile=ENERGY_OPTIMAL, guidance=2, h_start=2.0, h_end=0.5, thrust_max=LIMIT)
        try:
            sim.set(**params)
        except Exception:
            # Out of the variable's declared range: the layer refuses the set itself.
            assert any(w in r.message for r in sim.log for w in words), sim.log_text()
            continue
        expect_error(sim, f"exitInitializationMode with {params}", sim.exit_init, words=words, status=ERROR)
    # A reserve beyond 1 is refused by the set (its declared range is [0, 1]).
    sim = Sim("LandingReference", version)
    sim.enter_init()
    with pytest.raises(Exception):
        sim.set(thrust_reserve=1.5)
    assert any("thrust_reserve" in r.message for r in sim.log), sim.log_text()


@pytest.mark.parametrize("version", VERSIONS)
def test_the_guided_state_mid_landing_replays_bit_for_bit(version):
    ref = reference(version, 2)
    pl = plant(version, mass=1.05 * NOMINAL_MASS)
    fly(ref, pl, round(1.4 / DT), guided=True)  # mid descent
    saved = ref.serialize(ref.get_state()), pl.serialize(pl.get_state())
    t0 = ref.time
    first = []
    fly(ref, pl, 200, guided=True, record=first)
    ref.set_state(ref.deserialize(saved[0]))
    pl.set_state(pl.deserialize(saved[1]))
    ref.time = pl.time = t0
    again = []
    fly(ref, pl, 200, guided=True, record=again)
    assert [tuple(map(bits, r)) for r in first] == [tuple(map(bits, r)) for r in again]
    assert first[0][0] > 0.5 and first[-1][0] == 0.5, "the replay spans the end of the descent"


@pytest.mark.parametrize("version", VERSIONS)
def test_the_open_loop_reference_ignores_its_inputs(version):
    quiet, noisy = reference(version, 1), reference(version, 1)
    for k in range(round(3.0 / DT)):
        noisy.set(z_est=-5.0 + k, vz_est=3.0, az_meas=-9.0, thrust_cmd=0.1 * k)
        for sim in (quiet, noisy):
            sim.do_step(sim.time, DT)
        assert bits(quiet.get("z_ref")) == bits(noisy.get("z_ref"))
        assert bits(quiet.get("thrust_ff")) == bits(noisy.get("thrust_ff"))
    assert quiet.get("hover_thrust") == NOMINAL_MASS * G and not quiet.get("infeasible")
