"""AltitudeController's land detector through fmpy: on the ground it walks its stages in the
times its parameters give and cuts the command for good; a state saved mid-ramp replays
bit-identically; thresholds outside their ranges are refused at initialization.

The expected times are computed here from the parameters (the PID's command is its eq 60
formula, transcribed), independently of landing::land_detector."""

import struct

import pytest

from conftest import DISCARD, DT, ERROR, OK, VERSIONS, Sim, status_of

M, G = 0.068, 9.81
HOVER = M * G
KP, KD = 4.0, 0.3


def bits(x):
    return struct.pack("<d", x)


def on_the_ground(sim, steps, k0=0):
    """The controller of a vehicle resting on the ground (z = vz = az = 0) under a final
    descent at 0.15 m/s from 0.1 m; returns per step (t at its end, thrust_cmd, stage, landed,
    landed_time, the z_ref it was given)."""
    out = []
    for k in range(k0, k0 + steps):
        t = k * DT
        z_ref = 0.1 - 0.15 * t
        sim.set(z_ref=z_ref, vz_ref=-0.15, thrust_ff=HOVER, z=0.0, vz=0.0, az_meas=0.0)
        sim.do_step(t, DT)
        out.append((sim.time, *sim.get("thrust_cmd", "detector_stage", "landed", "landed_time"), z_ref))
    return out


def controller(version, **extra):
    sim = Sim("AltitudeController", version)
    sim.init(Kp=KP, Ki=0.0, Kd=KD, feedforward=2, **extra)
    return sim


@pytest.mark.parametrize("version", VERSIONS)
def test_on_the_ground_the_stages_take_their_hold_times_and_the_cut_stays(version):
    sim = controller(version)
    try:
        t_contact, t_ramp, t_maybe, low = sim.get("t_contact", "t_ramp", "t_maybe", "low_thrust")
        rows = on_the_ground(sim, 400)
    finally:
        sim.close()
    # The PID alone (Ki = 0, feedforward = the reference's): m g + Kp (z_ref - 0) + Kd (vz_ref - 0)
    # (+ Ki I = 0). Armed below 0.2 m: from t = 0 here.
    def pid(z_ref):
        return HOVER + KP * z_ref + KD * -0.15 + 0.0

    first_low = next(r[0] for r in rows if pid(r[5]) < low * HOVER)
    contact = next(r[0] for r in rows if r[2] == 1)
    maybe = next(r[0] for r in rows if r[2] == 2)
    landed_at = next(r[0] for r in rows if r[2] == 3)
    # The contact is taken after the conditions held for t_contact (the first low period counts).
    assert abs(contact - (first_low + t_contact - DT)) < 1e-9, (contact, first_low)
    assert abs(maybe - (contact + t_ramp)) < 1e-9
    assert abs(landed_at - (maybe + t_maybe)) < 1e-9
    for t, u, stage, landed, landed_time, z_ref in rows:
        if stage == 0:
            assert bits(u) == bits(max(pid(z_ref), 0.0)), t
        elif stage == 1:
            assert 0.0 <= u <= pid(z_ref) + 1e-12
        else:
            assert u == 0.0, t
        assert landed == (stage == 3)
        assert landed_time == (landed_at if landed else -1.0)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_state_saved_mid_ramp_replays_bit_identically(version):
    sim = controller(version)
    try:
        head = on_the_ground(sim, 400)
        k_ramp = next(i for i, r in enumerate(head) if r[2] == 1) + 2
        sim.close()
        sim = controller(version)
        on_the_ground(sim, k_ramp)
        assert sim.get("detector_stage") == 1, "saved in the ramp"
        state = sim.get_state()
        blob = sim.serialize(state)
        first = on_the_ground(sim, 100, k_ramp)
        sim.set_state(state)
        again = on_the_ground(sim, 100, k_ramp)
        sim.set_state(sim.deserialize(blob))
        third = on_the_ground(sim, 100, k_ramp)
    finally:
        sim.close()
    assert first == again == third == head[k_ramp : k_ramp + 100]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name, value", [("t_maybe", -1.0), ("low_thrust", 1.5), ("land_vz_max", float("nan")),
                                         ("t_contact", 1e3)])
def test_thresholds_out_of_range_are_refused(version, name, value):
    # The layer discards a value outside the declared range (the variable keeps its value), or
    # the detector refuses it at exitInitializationMode; either way the log names it.
    sim = Sim("AltitudeController", version)
    try:
        sim.enter_init()
        before = sim.get(name)
        status = status_of(sim.set, **{name: value})
        if status == OK:
            assert status_of(sim.exit_init) >= ERROR, f"{name} = {value} accepted"
        elif status == DISCARD:
            sim.exit_init()
            assert bits(sim.get(name)) == bits(before)
        else:
            assert status == ERROR, status  # a NaN: the instance is in its error state
        assert name in sim.log_text(), sim.log_text()
    finally:
        sim.close()
