"""AltitudeSensing in fmpy against independent computations: its Kalman filter against a direct
numpy transcription of the equations (fed the FMU's own delayed readings, noise off and on), the
noise statistics over 10^5 samples, exactly one sample of delay, the 0.44 m floor, outlier
rejection; and the FMU against `landing::sensing` (through `autotuner sensing-trace`) bit for
bit in both FMI versions."""

import math
import struct

import numpy as np
import pytest

from conftest import DT, SENSING_OUTPUTS, VERSIONS, run_cli, run_sensing, sensing_inputs

TS = DT
Q, R, GATE = 0.0005, 0.1, 0.3  # the support package's Estimator.alt.kf and outlier threshold
R_BARO, GATE_BARO, TAU_BARO = 50.0, 1.0, 1.5  # the barometer's R (chosen by measurement), gate and offset time constant
A = np.array([[1.0, TS], [0.0, 1.0]])
B = np.array([0.5 * TS * TS, TS])
G = np.array([0.0, 1.0])
H = np.array([1.0, 0.0])


def numpy_kalman(z0, vz0, az0, readings):
    """The filter as estimatorVars.m states it, in matrix form: predict with the previous
    acceleration (x = A x + B a, P = A P A' + G Q G'), update with the sonar unless it is further
    than GATE from the prediction (K = P H' / (H P H' + R)). A sonar reading on its 0.44 m floor
    is not an altitude: the update then measures the barometer minus its offset estimate b
    (R_BARO, GATE_BARO), and b follows z_baro - z_est through a first-order low-pass of time
    constant TAU_BARO after every update with the sonar. `readings` are (sonar, accelerometer,
    barometer); returns the estimates after each reading."""
    x, P, a_prev, b = np.array([z0, vz0]), np.zeros((2, 2)), az0, 0.0
    alpha = 1.0 - math.exp(-TS / TAU_BARO)
    out = []
    for y_sonar, a, z_baro in readings:
        x = A @ x + B * a_prev
        P = A @ P @ A.T + np.outer(G, G) * Q
        a_prev = a
        on_sonar = y_sonar > 0.44
        y, r, gate = (y_sonar, R, GATE) if on_sonar else (z_baro - b, R_BARO, GATE_BARO)
        innovation = y - H @ x
        if abs(innovation) <= gate:
            S = H @ P @ H + r
            K = P @ H / S
            x = x + K * innovation
            P = (np.eye(2) - np.outer(K, H)) @ P
            if on_sonar:
                b += alpha * (z_baro - x[0] - b)
        out.append((x[0], x[1]))
    return out


def drive(sim, inputs):
    return run_sensing(sim, inputs)


@pytest.mark.parametrize("noise", [False, True], ids=["noise-off", "noise-on"])
@pytest.mark.parametrize("version", VERSIONS)
def test_kalman_filter_matches_a_numpy_transcription(version, noise, new_sim):
    inputs = sensing_inputs(600)
    z0, vz0, az0 = inputs[0]
    sim = new_sim("AltitudeSensing", version).init(z=z0, vz=vz0, az=az0, noise=noise, seed=3)
    rec = run_sensing(sim, inputs, outputs=SENSING_OUTPUTS + ("z_baro", "sonar_used", "baro_used"))
    readings = list(zip(rec["z_sonar"], rec["az_imu"], rec["z_baro"]))
    want = numpy_kalman(z0, vz0, az0, readings)
    worst = max(max(abs(a - c), abs(b - d)) for (a, b), c, d in zip(want, rec["z_est"], rec["vz_est"]))
    assert worst < 1e-12, f"largest difference from numpy: {worst}"
    # The descent goes through the floor to rest at 0.3 m: on the floor the barometer is fused
    # instead of the sonar, and the estimate comes down to the truth, not to 0.44 m.
    assert min(rec["z_sonar"]) >= 0.44
    assert all(y > 0.44 for used, y in zip(rec["sonar_used"], rec["z_sonar"]) if used)
    assert all(y == 0.44 for used, y in zip(rec["baro_used"], rec["z_sonar"]) if used)
    assert sum(map(bool, rec["baro_used"])) > 100
    # (noise off: the piecewise-constant acceleration of the prediction misses the cosine by 5e-4 m
    # per reading on the way down; the barometer, weighted with R = 50 m^2, takes that back slowly:
    # 3.7 mm are left at the end)
    assert abs(rec["z_est"][-1] - 0.3) < (5e-3 if not noise else 0.15), rec["z_est"][-1]


@pytest.mark.parametrize("version", VERSIONS)
def test_noise_statistics_over_1e5_samples(version, new_sim):
    sim = new_sim("AltitudeSensing", version).init(seed=11)
    n = 100_000
    zs = np.empty(n)
    az = np.empty(n)
    put = sim.fmu.setReal if version == "2.0" else sim.fmu.setFloat64
    get = sim.fmu.getReal if version == "2.0" else sim.fmu.getFloat64
    vr = {v.name: v.valueReference for v in sim.unit.md.modelVariables}
    inputs, outputs = [vr["z"], vr["vz"], vr["az"]], [vr["z_sonar"], vr["az_imu"]]
    for k in range(n):
        put(inputs, [2.0, 0.0, 0.0])
        sim.fmu.doStep(k * DT, DT)
        zs[k], az[k] = get(outputs)
    sonar, accel = zs - 2.0, az
    assert abs(sonar.mean()) < 0.02 * 0.02, sonar.mean()
    assert abs(sonar.std() / 0.02 - 1.0) < 0.02, sonar.std()
    assert abs(accel.mean()) < 0.02 * 0.273, accel.mean()
    assert abs(accel.std() / 0.273 - 1.0) < 0.02, accel.std()
    assert abs(np.corrcoef(sonar, accel)[0, 1]) < 0.02
    # White: no correlation from one sample to the next.
    assert abs(np.corrcoef(accel[1:], accel[:-1])[0, 1]) < 0.02


@pytest.mark.parametrize("delay", [1, 4])
@pytest.mark.parametrize("version", VERSIONS)
def test_readings_are_exactly_delay_samples_late(version, delay, new_sim):
    inputs = sensing_inputs(300)
    z0, vz0, az0 = inputs[0]
    sim = new_sim("AltitudeSensing", version).init(z=z0, vz=vz0, az=az0, noise=False, delay=delay)
    rec = drive(sim, inputs)
    for k in range(len(inputs)):
        # After step k (ending at t_{k+1}) the reading is of the input at t_{k+1-delay}.
        src = k + 1 - delay
        z, _, a = inputs[src] if src >= 0 else inputs[0]
        assert rec["z_sonar"][k] == max(z, 0.44), k
        assert rec["az_imu"][k] == a, k


@pytest.mark.parametrize("version", VERSIONS)
def test_sonar_floor_and_outlier_rejection(version, new_sim):
    sim = new_sim("AltitudeSensing", version).init(z=1.0, vz=0.0, az=0.0, noise=False)
    rec = drive(sim, [(1.0, 0.0, 0.0)] * 200)
    assert rec["z_est"][-1] == 1.0
    # A jump of 0.5 m: beyond the 0.3 m gate, the estimate stays exactly where it was.
    rec = run_sensing(sim, [(1.5, 0.0, 0.0)] * 50, k0=200)
    assert set(rec["z_est"]) == {1.0}, rec["z_est"][:5]
    assert rec["z_sonar"][-1] == 1.5
    # Below the floor the sonar reads 0.44 exactly.
    sim2 = new_sim("AltitudeSensing", version).init(z=0.3, vz=0.0, az=0.0, noise=False)
    rec = drive(sim2, [(0.2, 0.0, 0.0), (0.44, 0.0, 0.0), (0.5, 0.0, 0.0)])
    # (each reading is of the input held over the step, delivered at its end)
    assert rec["z_sonar"] == [0.44, 0.44, 0.5]


def bits(x):
    return struct.pack("<d", x)


@pytest.mark.parametrize("noise", [False, True], ids=["noise-off", "noise-on"])
@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_equals_landing_bit_for_bit(version, noise, cli, tmp_path, new_sim):
    inputs = sensing_inputs(800)
    table = tmp_path / "states.csv"
    table.write_text("z,vz,az\n" + "".join(f"{z!r},{v!r},{a!r}\n" for z, v, a in inputs))
    args = ["sensing-trace", "--states", table, "--seed", "5", "--sensor-delay", "2"]
    want = run_cli(cli, *args, *([] if noise else ["--no-noise"]))
    z0, vz0, az0 = inputs[0]
    sim = new_sim("AltitudeSensing", version).init(z=z0, vz=vz0, az=az0, noise=noise, seed=5, delay=2)
    first = dict(zip(SENSING_OUTPUTS, ([v] for v in sim.get(*SENSING_OUTPUTS))))
    rec = drive(sim, inputs)
    got = {n: first[n] + rec[n] for n in SENSING_OUTPUTS}
    for name in SENSING_OUTPUTS:
        assert len(got[name]) == len(want[name])
        for k, (a, b) in enumerate(zip(got[name], want[name])):
            assert bits(a) == bits(b), f"{name} at row {k}: FMU {a!r}, landing {b!r}"


@pytest.mark.parametrize("version", VERSIONS)
def test_same_seed_same_noise_other_seed_other_noise(version, new_sim):
    def readings(seed):
        sim = new_sim("AltitudeSensing", version).init(seed=seed)
        return drive(sim, [(2.0, 0.0, 0.0)] * 100)["z_sonar"]

    assert readings(1) == readings(1)
    assert readings(1) != readings(2)
    assert not any(math.isnan(x) for x in readings(3))


@pytest.mark.parametrize("version", VERSIONS)
def test_step_size_must_be_the_sample_time(version, new_sim):
    from conftest import ERROR, expect_error

    sim = new_sim("AltitudeSensing", version).init()
    expect_error(sim, "doStep(h = 2 Ts)", sim.fmu.doStep, 0.0, 2 * DT, words=["sample_time"], status=ERROR)
