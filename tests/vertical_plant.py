"""A vertical-dynamics multirotor plant that is not ours: pythonfmu, semi-implicit Euler.

`tests/test_own_plant.py` builds it with `pythonfmu build -f vertical_plant.py` and tunes it with
`autotuner tune --plant-fmu VerticalPlant.fmu`. It meets the plant contract of docs/guide.md ("Bring
your own plant") with the least it may: the required input `thrust_cmd` [N], outputs `z` [m],
`vz` [m/s], `az` [m/s2] and parameter `z0` [m]; of the optional ones only the output `thrust`
[N] and the vehicle parameters `m` [kg], `g` [m/s2] and `omega_max` [rad/s]. No rotor energy,
no ground-contact outputs, no motor lag (so no `tau_motor`: a scenario that asks for a motor lag
must be refused). pythonfmu 0.7 cannot declare units, so the model description has none (the
`units` hook below adds them, for the test of a wrong one).

Model (z up, at rest on the ground at z = 0):

    T      = clamp(thrust_cmd, 0, T_max),  T_max = k_thrust omega_max^2   (held over a step)
    m z''  = T - m g                       (airborne, or lifting off: T > m g)
    z = vz = 0 while resting (T <= m g on the ground); a step that would go below ground ends
    there at rest.

Each communication step h is integrated with `substeps` steps of semi-implicit (symplectic)
Euler, dt = h / substeps: vz += a dt, then z += vz dt. With the thrust held, a is constant over
the step, so vz is exact and z is ahead of the exact parabola by a dt h / 2 per step; summed,
z_euler - z_exact = (dt / 2) (vz(t) - vz(0)) with the same thrust history: the Euler plant is
the exact one with its altitude read dt/2 = 0.25 ms early (QuadrotorPlant integrates each step in
closed form).

Only the standard library: pythonfmu embeds itself in the FMU, and the FMU runs in whatever
interpreter the host process provides.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu import Real as _Real

# The Parrot Rolling Spider (landing::Vehicle::rolling_spider): k_thrust = n Ct rho pi r^4.
MASS = 0.068  # [kg]
GRAVITY = 9.81  # [m/s2]
OMEGA_MAX = 2630.67  # [rad/s]
K_THRUST = 4 * 0.0107 * 1.184 * 3.141592653589793 * 0.033**4  # [N s2/rad2]


class Real(_Real):
    """pythonfmu's Real with an optional `unit` attribute in the model description."""

    def __init__(self, name, unit=None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        if self.unit is not None:
            node.find("Real").set("unit", self.unit)
        return node


class VerticalPlant(Fmi2Slave):
    author = "autotuner tests"
    description = "Vertical multirotor dynamics, semi-implicit Euler, thrust saturated to [0, T_max]"

    # For the tests of plants that break the contract: variables to drop, units to declare.
    omitted: tuple = ()
    units: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.thrust_cmd = MASS * GRAVITY
        self.m = MASS
        self.g = GRAVITY
        self.omega_max = OMEGA_MAX
        self.k_thrust = K_THRUST
        self.z0 = 1.0
        self.substeps = 10
        self.z = self.z0
        self.vz = 0.0
        self.az = 0.0
        self.thrust = self.thrust_cmd
        parameter = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        variables = [
            Real("thrust_cmd", causality=Fmi2Causality.input, description="commanded total thrust [N]"),
            Real("z", causality=Fmi2Causality.output, description="altitude [m]"),
            Real("vz", causality=Fmi2Causality.output, description="vertical velocity [m/s]"),
            Real("az", causality=Fmi2Causality.output, description="vertical acceleration [m/s2]"),
            Real("thrust", causality=Fmi2Causality.output, description="actual total thrust [N]"),
            Real("z0", description="initial altitude [m]", **parameter),
            Real("m", description="mass [kg]", **parameter),
            Real("g", description="gravitational acceleration [m/s2]", **parameter),
            Real("omega_max", description="largest rotor speed [rad/s]", **parameter),
            Real("k_thrust", description="total thrust per rotor speed squared [N s2/rad2]", **parameter),
            Integer("substeps", description="Euler steps per communication step", **parameter),
        ]
        for v in variables:
            if v.name not in self.omitted:
                if isinstance(v, Real):
                    v.unit = self.units.get(v.name)
                self.register_variable(v)

    def thrust_max(self) -> float:
        return self.k_thrust * self.omega_max**2

    def exit_initialization_mode(self):
        self.z = max(self.z0, 0.0)
        self.vz = 0.0
        self._outputs(min(max(self.thrust_cmd, 0.0), self.thrust_max()))

    def _outputs(self, thrust: float):
        self.thrust = thrust
        resting = self.z <= 0.0 and thrust <= self.m * self.g
        self.az = 0.0 if resting else thrust / self.m - self.g

    def do_step(self, current_time, step_size):
        thrust = min(max(self.thrust_cmd, 0.0), self.thrust_max())
        a = thrust / self.m - self.g
        dt = step_size / self.substeps
        z, vz = self.z, self.vz
        for _ in range(self.substeps):
            if z <= 0.0 and a <= 0.0:
                z, vz = 0.0, 0.0
                continue
            vz += a * dt
            z += vz * dt
            if z < 0.0:
                z, vz = 0.0, 0.0
        self.z, self.vz = z, vz
        self._outputs(thrust)
        return True
