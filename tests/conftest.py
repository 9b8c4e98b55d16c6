"""Shared fixtures and helpers for the fmpy tests of the four co-simulation FMUs.

The FMUs are located through AUTOTUNER_FMU_DIR (default <repo>/target/fmu, laid out as
{2.0,3.0}/{QuadrotorPlant,LandingReference,AltitudeSensing,AltitudeController}.fmu) and the native reference numbers come from
the CLI at AUTOTUNER_BIN (default <repo>/target/release/autotuner). Both are produced by
`cargo run --release -p autotuner -- bundle`; if either is missing the tests FAIL (they never
skip), because CI always bundles first.

`Sim` hides the differences between fmpy's FMU2Slave and FMU3Slave: variables are set and
read by name, every log message of the instance is captured in `Sim.log`, and FMI calls that
fail are turned into status codes by `status_of` so that the misuse tests can assert on them.

Numbers are compared with `assert_trace_matches`: |got - want| <= TOL * max(1, |want|), i.e.
absolute 1e-12 for magnitudes below 1 and relative 1e-12 above; booleans exactly.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import os
import pathlib
import struct
import subprocess
import threading
from dataclasses import dataclass
from functools import lru_cache

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CoSimulation,
)
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3InstanceEnvironment,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3ValueReference,
)
from fmpy.logging import addLoggerProxy

REPO = pathlib.Path(__file__).resolve().parents[1]
VERSIONS = ("2.0", "3.0")
MODELS = ("QuadrotorPlant", "LandingReference", "AltitudeSensing", "AltitudeController")
PROFILES = ("minimum_time", "minimum_energy", "velocity_penalized", "velocity_penalized_paper", "energy_optimal")

DT = 0.005  # the default experiment's step [s]
TOL = 1e-12  # absolute below magnitude 1, relative above

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
# The FMUs log only enabled categories, so the misuse tests enable those of the non-OK statuses.
ERRORS_ONLY = "errors only"
STATUS_CATEGORIES = ("logStatusDiscard", "logStatusError", "logStatusFatal")
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

PLANT_OUTPUTS = ("z", "vz", "az", "thrust", "omega", "power", "energy", "on_ground", "touchdown_speed")
REFERENCE_OUTPUTS = ("z_ref", "vz_ref", "az_ref", "thrust_ff", "landed")
SENSING_OUTPUTS = ("z_sonar", "az_imu", "z_est", "vz_est")
CONTROLLER_OUTPUTS = ("thrust_cmd",)
BOOLEAN_OUTPUTS = {"on_ground", "landed"}

# --------------------------------------------------------------------------------------------
# Locations (fail loudly, never skip)
# --------------------------------------------------------------------------------------------


def fmu_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("AUTOTUNER_FMU_DIR", REPO / "target" / "fmu"))


def autotuner_bin() -> pathlib.Path:
    return pathlib.Path(os.environ.get("AUTOTUNER_BIN", REPO / "target" / "release" / "autotuner"))


def fmu_path(model: str, version: str) -> pathlib.Path:
    path = fmu_dir() / version / f"{model}.fmu"
    if not path.is_file():
        pytest.fail(
            f"FMU not found: {path} (set AUTOTUNER_FMU_DIR or run "
            "`cargo run --release -q -p autotuner -- bundle` first)",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session", autouse=True)
def required_artifacts():
    """Every test needs the six FMUs; the trace tests also need the CLI. Fail, don't skip."""
    missing = [str(fmu_dir() / v / f"{m}.fmu") for v in VERSIONS for m in MODELS]
    missing = [p for p in missing if not pathlib.Path(p).is_file()]
    if missing:
        pytest.fail(
            "missing FMUs: " + ", ".join(missing) + " (set AUTOTUNER_FMU_DIR or run "
            "`cargo run --release -q -p autotuner -- bundle` first)",
            pytrace=False,
        )


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    path = autotuner_bin()
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.fail(
            f"autotuner binary not found or not executable: {path} (set AUTOTUNER_BIN or run "
            "`cargo run --release -q -p autotuner -- bundle` first)",
            pytrace=False,
        )
    return path


# --------------------------------------------------------------------------------------------
# The FMU files: extracted once per process
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Unit:
    """An extracted FMU and its model description."""

    model: str
    version: str
    path: pathlib.Path
    unzipdir: str
    md: object  # fmpy.model_description.ModelDescription

    @property
    def token(self) -> str:
        return self.md.guid  # fmpy keeps the FMI 3.0 instantiationToken in `guid` too

    @property
    def identifier(self) -> str:
        return self.md.coSimulation.modelIdentifier

    def variable(self, name: str):
        for v in self.md.modelVariables:
            if v.name == name:
                return v
        raise KeyError(f"{self.model} {self.version} has no variable {name!r}")


_unit_lock = threading.Lock()


@lru_cache(maxsize=None)
def _unit(model: str, version: str) -> Unit:
    path = fmu_path(model, version)
    return Unit(model, version, path, extract(str(path)), read_model_description(str(path)))


def unit(model: str, version: str) -> Unit:
    with _unit_lock:
        return _unit(model, version)


# --------------------------------------------------------------------------------------------
# Log capture
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LogRecord:
    status: int
    category: str
    message: str

    def __str__(self):
        return f"[{STATUS_NAMES[self.status] if 0 <= self.status < 6 else self.status}/{self.category}] {self.message}"


def _text(b) -> str:
    return b.decode("utf-8", "replace") if b else ""


# FMI 2.0 loggers are variadic; fmpy's native proxy (fmpy.logging.addLoggerProxy) formats the
# message and forwards it to one process-wide Python logger. That logger dispatches on the
# componentEnvironment pointer, which every Sim sets to its own key.
_fmi2_sinks: dict[int, list] = {}
_fmi2_keys = itertools.count(1)


def _fmi2_logger(env, instance_name, status, category, message):
    sink = _fmi2_sinks.get(env or 0)
    record = LogRecord(status, _text(category), _text(message))
    if sink is None:
        print(f"(unrouted FMI 2.0 log from {_text(instance_name)!r}) {record}")
    else:
        sink.append(record)


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_logger)
_FMI2_CALLOC = fmi2CallbackAllocateMemoryTYPE(calloc)
_FMI2_FREE = fmi2CallbackFreeMemoryTYPE(free)


def status_of(fn, *args, **kwargs) -> int:
    """Calls an fmpy method and returns the FMI status (fmpy raises FMICallException above Warning)."""
    try:
        fn(*args, **kwargs)
    except FMICallException as e:
        return e.status
    return OK


# --------------------------------------------------------------------------------------------
# The version-neutral instance
# --------------------------------------------------------------------------------------------


_OWN_NAME = object()
_construct_lock = threading.Lock()


class Sim:
    """One co-simulation instance of `model` through fmpy's FMI `version` API.

    `token` overrides the GUID / instantiationToken and `name` the instance name (to test
    their checks). The instance is created at once unless `instantiate=False`.
    """

    def __init__(self, model, version, *, name="instance", token=None, logging_on=ERRORS_ONLY, instantiate=True):
        self.unit = unit(model, version)
        self.model, self.version = model, version
        self.v2 = version == "2.0"
        self.log: list[LogRecord] = []
        cls = FMU2Slave if self.v2 else FMU3Slave
        # fmpy's constructor chdir()s to the binaries and back: not thread-safe, so serialize it
        with _construct_lock:
            self.fmu = cls(
                guid=self.unit.token if token is None else token,
                unzipDirectory=self.unit.unzipdir,
                modelIdentifier=self.unit.identifier,
                instanceName=name,
            )
        self._library_loaded = True
        self._key = None
        if self.v2:
            self._key = next(_fmi2_keys)
            _fmi2_sinks[self._key] = self.log
            cb = fmi2CallbackFunctions()
            cb.logger = _FMI2_LOGGER
            cb.allocateMemory = _FMI2_CALLOC
            cb.freeMemory = _FMI2_FREE
            cb.componentEnvironment = self._key
            addLoggerProxy(ctypes.byref(cb))
            self._callbacks = cb
        else:
            self._log3 = fmi3LogMessageCallback(self._on_log3)
            self._no_update = fmi3IntermediateUpdateCallback()  # NULL: no intermediate updates
        self.time = 0.0
        if instantiate:
            self.instantiate(logging_on=logging_on)

    # -- logging ------------------------------------------------------------------------------

    def _on_log3(self, env, status, category, message):
        self.log.append(LogRecord(status, _text(category), _text(message)))

    def log_text(self) -> str:
        return "\n".join(map(str, self.log)) or "(no log messages)"

    # -- life cycle ---------------------------------------------------------------------------

    @property
    def component(self):
        return self.fmu.component

    def instantiate(self, logging_on=ERRORS_ONLY):
        """Creates the instance; raises if the FMU returns NULL (see `try_instantiate`)."""
        if not self.try_instantiate(logging_on):
            raise RuntimeError(f"{self.model} {self.version}: instantiate returned NULL\n{self.log_text()}")

    def try_instantiate(self, logging_on=ERRORS_ONLY, name=_OWN_NAME) -> bool:
        """Calls fmi2Instantiate / fmi3InstantiateCoSimulation itself (so that the instance
        name can be a NULL pointer: `name=None`; bytes override it); False for NULL.

        `logging_on`: True (every category), False (loggingOn = false: the FMU must not log
        at all, FMI 3.0 2.3.1) or ERRORS_ONLY (loggingOn = true, then only the categories of
        the non-OK statuses, as FMI 3.0's own example: all off, then those on; the set-up's
        log lines are dropped)."""
        f = self.fmu
        instance_name = f.instanceName.encode("utf-8") if name is _OWN_NAME else name
        if self.v2:
            location = pathlib.Path(self.unit.unzipdir, "resources").as_uri().encode("utf-8")
            f.callbacks = self._callbacks
            c = f.fmi2Instantiate(
                instance_name,
                fmi2CoSimulation,
                f.guid.encode("utf-8"),
                location,
                ctypes.byref(self._callbacks),
                0,
                1 if logging_on else 0,
            )
        else:
            location = (os.path.join(self.unit.unzipdir, "resources") + os.path.sep).encode("utf-8")
            f.logMessage = self._log3
            c = f.fmi3InstantiateCoSimulation(
                instance_name,
                f.guid.encode("utf-8"),
                location,
                fmi3Boolean(False),
                fmi3Boolean(logging_on),
                fmi3Boolean(False),
                fmi3Boolean(False),
                (fmi3ValueReference * 0)(),
                0,
                fmi3InstanceEnvironment(),
                self._log3,
                self._no_update,
            )
        f.component = c or None
        self.time = 0.0
        if c and logging_on is ERRORS_ONLY:
            f.setDebugLogging(False, [])
            f.setDebugLogging(True, list(STATUS_CATEGORIES))
            self.log.clear()
        return bool(c)

    def free_instance(self):
        """fmi2FreeInstance / fmi3FreeInstance (the library stays loaded)."""
        if self.fmu.component is not None:
            if self.v2:
                self.fmu.fmi2FreeInstance(self.fmu.component)
            else:
                self.fmu.fmi3FreeInstance(self.fmu.component)
            self.fmu.component = None

    def close(self):
        """Frees the instance (if any) and unloads the library; idempotent."""
        self.free_instance()
        if self._library_loaded:
            self.fmu.freeLibrary()
            self._library_loaded = False
        if self._key is not None:
            _fmi2_sinks.pop(self._key, None)
            self._key = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def enter_init(self, start_time=0.0):
        if self.v2:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time)
        self.time = start_time

    def exit_init(self):
        self.fmu.exitInitializationMode()

    def init(self, start_time=0.0, **params):
        """Initialization with the given parameters, ending in step mode."""
        self.enter_init(start_time)
        if params:
            self.set(**params)
        self.exit_init()
        return self

    def terminate(self):
        self.fmu.terminate()

    # -- values by name -----------------------------------------------------------------------

    def _kind(self, name):
        v = self.unit.variable(name)
        return v.type, v.valueReference  # type: Real/Integer/Enumeration/Boolean or Float64/Int32/...

    def set(self, **values):
        for name, value in values.items():
            self.set_vr(*self._kind(name), value)

    def set_vr(self, kind, vr, value):
        f = self.fmu
        if kind in ("Real", "Float64"):
            (f.setReal if self.v2 else f.setFloat64)([vr], [float(value)])
        elif kind in ("Integer", "Int32"):
            (f.setInteger if self.v2 else f.setInt32)([vr], [int(value)])
        elif kind == "Enumeration":
            (f.setInteger if self.v2 else f.setInt64)([vr], [int(value)])
        elif kind == "Boolean":
            f.setBoolean([vr], [bool(value)])
        else:
            raise TypeError(f"unsupported variable type {kind}")

    def get_vr(self, kind, vr):
        f = self.fmu
        if kind in ("Real", "Float64"):
            return (f.getReal if self.v2 else f.getFloat64)([vr])[0]
        if kind in ("Integer", "Int32"):
            return (f.getInteger if self.v2 else f.getInt32)([vr])[0]
        if kind == "Enumeration":
            return (f.getInteger if self.v2 else f.getInt64)([vr])[0]
        if kind == "Boolean":
            return bool(f.getBoolean([vr])[0])
        raise TypeError(f"unsupported variable type {kind}")

    def get(self, *names):
        values = [self.get_vr(*self._kind(n)) for n in names]
        return values[0] if len(names) == 1 else values

    # -- stepping -----------------------------------------------------------------------------

    def do_step(self, t, h):
        """doStep(t, h); afterwards the instance is at t + h."""
        self.fmu.doStep(t, h)
        self.time = t + h

    def step(self, h=DT):
        self.do_step(self.time, h)

    # -- FMU state ----------------------------------------------------------------------------

    def get_state(self):
        return self.fmu.getFMUstate() if self.v2 else self.fmu.getFMUState()

    def set_state(self, state):
        (self.fmu.setFMUstate if self.v2 else self.fmu.setFMUState)(state)

    def free_state(self, state):
        (self.fmu.freeFMUstate if self.v2 else self.fmu.freeFMUState)(state)

    def serialize(self, state) -> bytes:
        return (self.fmu.serializeFMUstate if self.v2 else self.fmu.serializeFMUState)(state)

    def deserialize(self, data: bytes):
        return (self.fmu.deSerializeFMUstate if self.v2 else self.fmu.deserializeFMUState)(data)


# --------------------------------------------------------------------------------------------
# Assertions on statuses and log messages
# --------------------------------------------------------------------------------------------


def expect_error(sim: Sim, what: str, fn, *args, words=(), status=ERROR):
    """Runs `fn(*args)`, asserts it returned `status` and that a new log message with that
    status contains every one of `words` (case-sensitive)."""
    before = len(sim.log)
    got = status_of(fn, *args)
    new = sim.log[before:]
    shown = "\n".join(map(str, new)) or "(none)"
    assert got == status, (
        f"{sim.model} FMI {sim.version}: {what}: expected status {STATUS_NAMES[status]}, "
        f"got {STATUS_NAMES[got] if 0 <= got < 6 else got}; new log messages:\n{shown}"
    )
    assert any(r.status == status and all(w in r.message for w in words) for r in new), (
        f"{sim.model} FMI {sim.version}: {what}: returned {STATUS_NAMES[status]} but no "
        f"{STATUS_NAMES[status]} log message contains {list(words)}; new log messages:\n{shown}"
    )
    return new


def assert_logged(sim: Sim, what: str, records, words, status=ERROR):
    shown = "\n".join(map(str, records)) or "(none)"
    assert any(r.status == status and all(w in r.message for w in words) for r in records), (
        f"{sim.model} FMI {sim.version}: {what}: no {STATUS_NAMES[status]} log message contains "
        f"{list(words)}; log messages:\n{shown}"
    )


# --------------------------------------------------------------------------------------------
# The native side: the autotuner CLI
# --------------------------------------------------------------------------------------------


def _parse_csv(text: str) -> dict[str, list]:
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    out = {}
    for i, name in enumerate(header):
        col = [r[i] for r in rows]
        out[name] = [c == "1" for c in col] if name in BOOLEAN_OUTPUTS else [float(c) for c in col]
    return out


def run_cli(cli: pathlib.Path, *args) -> dict[str, list]:
    p = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, f"{cli} {' '.join(map(str, args))} failed ({p.returncode}): {p.stderr}"
    return _parse_csv(p.stdout)


def plant_trace(cli, thrust, tmp_path, *, tau_motor=0.0, z0=2.0, vz0=0.0, dt=DT):
    table = pathlib.Path(tmp_path) / "thrust.txt"
    table.write_text("".join(f"{x!r}\n" for x in thrust))
    return run_cli(
        cli, "plant-trace", "--thrust-table", table, "--dt", repr(dt), "--z0", repr(z0),
        "--vz0", repr(vz0), "--tau-motor", repr(tau_motor),
    )


def reference_trace(cli, profile, *, h_start=2.0, h_end=0.0, t_start=0.0, beta=None, t_land=None, v_touchdown=None,
                    dt=DT, stop=5.0):
    args = ["reference-trace", "--profile", profile, "--h-start", repr(h_start), "--h-end", repr(h_end),
            "--t-start", repr(t_start), "--dt", repr(dt), "--stop", repr(stop)]
    if beta is not None:
        args += ["--beta", repr(beta)]
    if t_land is not None:
        args += ["--t-land", repr(t_land)]
    if v_touchdown is not None:
        args += ["--v-touchdown", repr(v_touchdown)]
    return run_cli(cli, *args)


# --------------------------------------------------------------------------------------------
# Scenarios run through the FMUs
# --------------------------------------------------------------------------------------------


def thrust_table() -> list[float]:
    """400 steps of 5 ms from 2 m: below hover, free fall, above T_max (saturated), below
    hover to a touchdown, resting, lift-off, far above T_max, negative, hover, zero."""
    segments = [(60, 0.3), (40, 0.0), (40, 2.0), (60, 0.5), (80, 0.2), (30, 1.0), (30, 5.0),
                (10, -1.0), (30, 0.66708), (20, 0.0)]
    return [value for n, value in segments for _ in range(n)]


def run_plant(sim: Sim, thrust, k0=0, outputs=PLANT_OUTPUTS) -> dict[str, list]:
    """Drives an initialized plant: thrust[i] held over [(k0+i) dt, (k0+i+1) dt]; returns the
    outputs after every step (not the initial ones)."""
    rec = {n: [] for n in outputs}
    for i, cmd in enumerate(thrust):
        sim.set(thrust_cmd=cmd)
        sim.do_step((k0 + i) * DT, DT)
        for n, v in zip(outputs, sim.get(*outputs)):
            rec[n].append(v)
    return rec


def run_reference(sim: Sim, n_steps, k0=0, outputs=REFERENCE_OUTPUTS) -> dict[str, list]:
    rec = {n: [] for n in outputs}
    for k in range(k0, k0 + n_steps):
        sim.do_step(k * DT, DT)
        for n, v in zip(outputs, sim.get(*outputs)):
            rec[n].append(v)
    return rec


def sensing_inputs(n: int, k0: int = 0) -> list[tuple[float, float, float]]:
    """(z, vz, az) of a descent from 2 m: a cosine from 2 m to 0.3 m over 2 s (through the sonar's
    0.44 m floor), then resting; sampled every DT from step k0."""
    out = []
    for k in range(k0, k0 + n):
        t = k * DT
        if t < 2.0:
            w = math.pi / 2.0
            out.append((1.15 + 0.85 * math.cos(w * t), -0.85 * w * math.sin(w * t), -0.85 * w * w * math.cos(w * t)))
        else:
            out.append((0.3, 0.0, 0.0))
    return out


def run_sensing(sim: Sim, inputs, k0=0, outputs=SENSING_OUTPUTS) -> dict[str, list]:
    """Drives an initialized AltitudeSensing: inputs[i] = (z, vz, az) held over step k0 + i;
    returns the outputs after every step."""
    rec = {n: [] for n in outputs}
    for i, (z, vz, az) in enumerate(inputs):
        sim.set(z=z, vz=vz, az=az)
        sim.do_step((k0 + i) * DT, DT)
        for n, v in zip(outputs, sim.get(*outputs)):
            rec[n].append(v)
    return rec


def controller_inputs(n: int, k0: int = 0) -> list[tuple[float, float, float, float, float]]:
    """(z_ref, vz_ref, thrust_ff, z, vz) of a descent from 2 m to 0.5 m over 2 s with the
    measurement lagging 0.2 s behind and 3 cm above the reference, then a 0.4 m step below it
    (deep enough to saturate a stiff controller); sampled every DT from step k0."""
    m, g = 0.068, 9.81
    w = math.pi / 2.0

    def ref(t):
        if t < 0.0:
            return 2.0, 0.0, 0.0
        if t < 2.0:
            return 1.25 + 0.75 * math.cos(w * t), -0.75 * w * math.sin(w * t), -0.75 * w * w * math.cos(w * t)
        return 0.5, 0.0, 0.0

    out = []
    for k in range(k0, k0 + n):
        t = k * DT
        z_ref, vz_ref, az_ref = ref(t)
        z, vz, _ = ref(t - 0.2)
        z = z + 0.03 if t < 3.0 else 0.1
        out.append((z_ref, vz_ref, m * (az_ref + g), z, vz))
    return out


def run_controller(sim: Sim, inputs, k0=0, outputs=CONTROLLER_OUTPUTS) -> dict[str, list]:
    """Drives an initialized AltitudeController: inputs[i] = (z_ref, vz_ref, thrust_ff, z, vz)
    held over step k0 + i; returns the outputs after every step."""
    rec = {n: [] for n in outputs}
    for i, (z_ref, vz_ref, thrust_ff, z, vz) in enumerate(inputs):
        sim.set(z_ref=z_ref, vz_ref=vz_ref, thrust_ff=thrust_ff, z=z, vz=vz)
        sim.do_step((k0 + i) * DT, DT)
        values = sim.get(*outputs)
        for n, v in zip(outputs, values if len(outputs) > 1 else [values]):
            rec[n].append(v)
    return rec


def sample(sim: Sim, outputs) -> dict[str, list]:
    return {n: [v] for n, v in zip(outputs, sim.get(*outputs))}


def concat(a: dict, b: dict) -> dict:
    return {k: a[k] + b[k] for k in a}


def assert_trace_matches(got: dict, want: dict, names, what: str, tol=TOL):
    """Every column in `names`: same length, reals within tol * max(1, |want|), booleans equal."""
    for name in names:
        g, w = got[name], want[name]
        assert len(g) == len(w), f"{what}: {name}: {len(g)} samples from the FMU, {len(w)} from the CLI"
        for i, (x, y) in enumerate(zip(g, w)):
            if name in BOOLEAN_OUTPUTS:
                ok = bool(x) == bool(y)
            else:
                ok = abs(x - y) <= tol * max(1.0, abs(y)) or (math.isnan(x) and math.isnan(y))
            if not ok:
                t = want["t"][i] if "t" in want else i
                pytest.fail(
                    f"{what}: {name} at sample {i} (t = {t!r}): FMU {x!r}, CLI {y!r}, "
                    f"difference {abs(float(x) - float(y))!r} > {tol} * max(1, |CLI|)",
                    pytrace=False,
                )


def bits(x) -> bytes | bool:
    """The exact identity of a value: the IEEE bytes of a float, booleans as they are."""
    return x if isinstance(x, bool) else struct.pack("<d", x)


def assert_bit_identical(a: dict, b: dict, what: str):
    assert a.keys() == b.keys()
    for name in a:
        assert len(a[name]) == len(b[name]), f"{what}: {name}: {len(a[name])} vs {len(b[name])} samples"
        for i, (x, y) in enumerate(zip(a[name], b[name])):
            assert bits(x) == bits(y), f"{what}: {name} at sample {i}: {x!r} != {y!r} (not bit-identical)"


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


@pytest.fixture
def new_sim():
    """A factory for Sims that are all closed at the end of the test."""
    sims = []

    def factory(model, version, **kwargs):
        sim = Sim(model, version, **kwargs)
        sims.append(sim)
        return sim

    yield factory
    for sim in sims:
        sim.close()
