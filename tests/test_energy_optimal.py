"""The energy-optimal profile checked from outside: an independent solve with scipy's SLSQP.

The problem (minimum rotor energy, P = c omega^3, thrust n K_a omega^2, free landing time, from
rest at h to rest on the ground) is transcribed here on its own, with nothing of our closed
form or of the clarabel transcription: thrust piecewise *linear* between N + 1 nodes, the
dynamics integrated exactly for it, the energy by Simpson's rule on each interval, the landing
time a decision variable. Its optimum must cost what the LandingReference FMU's thrust_ff costs
(integrated here from fmpy samples at the step midpoints) to 0.1 %, and land at the FMU's duration.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

M, G, N_ROTORS = 0.068, 9.81, 4
CT, RHO, R, OMEGA_MAX = 0.0107, 1.184, 0.033, 2630.67
AREA = math.pi * R * R
K_THRUST = N_ROTORS * CT * RHO * AREA * R * R  # total thrust per omega^2 (eqs 9, 14)
C_POWER = N_ROTORS * CT * math.sqrt(CT / 2) * RHO * AREA * R**3  # power per omega^3
T_MAX = K_THRUST * OMEGA_MAX**2
P_MAX = C_POWER * OMEGA_MAX**3


def power(u):
    """Rotor power [W] at thrust u T_max (u >= 0)."""
    return P_MAX * np.maximum(u, 0.0) ** 1.5


def slsqp_landing(h, v_touchdown=0.0, n=60):
    """Minimum energy over piecewise-linear thrust u_0..u_n (fractions of T_max) and t_f."""

    def unpack(x):
        return x[:-1], x[-1]

    def states(x):
        u, t_f = unpack(x)
        d = t_f / n
        a = u * T_MAX / M - G
        v = np.concatenate([[0.0], d * np.cumsum(0.5 * (a[:-1] + a[1:]))])
        z = h + np.concatenate([[0.0], np.cumsum(v[:-1] * d + d * d * (2 * a[:-1] + a[1:]) / 6)])
        return z, v

    def energy(x):
        u, t_f = unpack(x)
        d = t_f / n
        return d / 6 * np.sum(power(u[:-1]) + 4 * power(0.5 * (u[:-1] + u[1:])) + power(u[1:]))

    t0 = math.sqrt(2 * h / G) * 1.3
    x0 = np.concatenate([np.linspace(0.2, 0.9, n + 1), [t0]])
    cons = [
        {"type": "eq", "fun": lambda x: states(x)[0][-1:]},
        {"type": "eq", "fun": lambda x: states(x)[1][-1:] + v_touchdown},
        {"type": "ineq", "fun": lambda x: states(x)[0][1:-1]},
    ]
    bounds = [(0.0, 1.0)] * (n + 1) + [(0.3 * t0, 5 * t0)]
    res = minimize(energy, x0, method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": 1000, "ftol": 1e-12})
    assert res.success, res.message
    return res.fun, res.x[-1]


def fmu_energy(new_sim, version, **params):
    """The FMU's duration and the energy of its thrust_ff by the midpoint rule on 2e-4 s steps
    (sampled at the step midpoints: the first step is half a step)."""
    sim = new_sim("LandingReference", version).init(profile=5, **params)
    duration = sim.get("duration")
    n = math.ceil(duration / 2e-4)
    dt = duration / n
    sim.step(dt / 2)
    thrust = [sim.get("thrust_ff")]
    for _ in range(n - 1):
        sim.step(dt)
        thrust.append(sim.get("thrust_ff"))
    p = C_POWER * (np.maximum(np.array(thrust), 0.0) / K_THRUST) ** 1.5
    return duration, dt * p.sum()


@pytest.mark.parametrize("h", [0.5, 2.0, 5.0])
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_energy_optimal_matches_an_independent_slsqp_solve(new_sim, version, h):
    duration, e_fmu = fmu_energy(new_sim, version, h_start=h)
    e_slsqp, t_slsqp = slsqp_landing(h)
    assert abs(e_fmu - e_slsqp) <= 1e-3 * e_slsqp, (e_fmu, e_slsqp)
    assert abs(duration - t_slsqp) <= 0.01 * duration, (duration, t_slsqp)
    if h == 2.0:
        # NOTES.md: about 3.63 J in about 0.97 s.
        assert abs(e_fmu - 3.627) < 0.001 and abs(duration - 0.9729) < 1e-3


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_energy_optimal_with_a_touchdown_speed(new_sim, version):
    duration, e_fmu = fmu_energy(new_sim, version, h_start=2.0, v_touchdown=0.5)
    e_slsqp, t_slsqp = slsqp_landing(2.0, v_touchdown=0.5)
    assert abs(e_fmu - e_slsqp) <= 1e-3 * e_slsqp, (e_fmu, e_slsqp)
    assert abs(duration - t_slsqp) <= 0.01 * duration, (duration, t_slsqp)
