"""landing_autotuner: optimal landing profiles and altitude-controller tuning for the Parrot
Rolling Spider, from Python.

The wheel carries the eight co-simulation FMUs (``fmu_path``) and the autotuner. Each function
runs one of the ``autotuner`` binary's commands in this process, with the same code, and takes
its options as keyword arguments: ``tune(profile="minimum_energy", h_end=0, robust=True)`` is
``autotuner tune --profile minimum_energy --h-end 0 --robust``. The numbers are the binary's,
bit for bit.

Errors: bad arguments raise TypeError (an unknown option, a wrong type) or ValueError (a value
the command refuses, with the command line's message); a failure of the work raises
TunerError, and FmuError (a TunerError) when an FMU failed. The work runs with the GIL
released; Ctrl-C stops a tune at the next closed-loop run and raises KeyboardInterrupt (with
``out=`` the finished profiles' gain tables are written first, as on the command line).
"""

from __future__ import annotations

import json
import pathlib
import warnings
from typing import Any, Callable, Dict, List, Optional, Tuple

from . import _core, _options
from ._core import FmuError, TunerError
from .results import (
    Evaluation,
    EvaluateResult,
    Gains,
    JsonResult,
    Reference,
    Trace,
    TunedProfile,
    TuneResult,
    columns,
)

__version__: str = _core.__version__

__all__ = [
    "FMI_VERSIONS",
    "MODELS",
    "Evaluation",
    "EvaluateResult",
    "FmuError",
    "Gains",
    "JsonResult",
    "Progress",
    "Reference",
    "Trace",
    "TunedProfile",
    "TuneResult",
    "TunerError",
    "energy_optimal",
    "evaluate",
    "fmu_path",
    "profiles",
    "reference_trace",
    "schedule",
    "simulate",
    "ssp",
    "tqdm_progress",
    "tune",
    "tune_robust",
    "__version__",
]

#: The FMI versions of the bundled FMUs.
FMI_VERSIONS = ("2.0", "3.0")
#: The bundled models.
MODELS = ("QuadrotorPlant", "LandingReference", "AltitudeSensing", "AltitudeController")

_HERE = pathlib.Path(__file__).resolve().parent
_BUNDLE = _HERE / "fmus"
_WORKER = _HERE / "bin" / "autotuner"


class Progress:
    """What a long job reports to a ``progress`` callback: ``label`` (e.g. "[1/5] minimum_time
    (nominal)"), ``done`` of ``total`` ``unit`` (optimiser starts, swarm generations, grid
    points) and ``runs``, the closed-loop runs so far."""

    __slots__ = ("label", "unit", "done", "total", "runs")

    def __init__(self, label: str, unit: str, done: int, total: int, runs: int) -> None:
        self.label, self.unit, self.done, self.total, self.runs = label, unit, done, total, runs

    def __repr__(self) -> str:
        return f"Progress({self.label!r}, {self.done}/{self.total} {self.unit}, {self.runs} runs)"


ProgressCallback = Callable[[Progress], Any]


def fmu_path(model: str, fmi_version: str = "2.0") -> pathlib.Path:
    """The path of a bundled FMU, for fmpy, libcosim or any FMI host.

    model: one of MODELS; fmi_version: "2.0" or "3.0".
    """
    if model not in MODELS:
        raise ValueError(f"model = {model!r}: must be one of {', '.join(MODELS)}")
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version = {fmi_version!r}: must be one of {', '.join(FMI_VERSIONS)}")
    path = _BUNDLE / fmi_version / f"{model}.fmu"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: this installation has no bundled FMUs (install the wheel)")
    return path


def _call(
    command: str, kwargs: Dict[str, Any], progress: Optional[ProgressCallback], extra: List[str]
) -> Tuple[str, List[str]]:
    argv = _options.argv(command, kwargs, extra)
    shown = None
    if progress is not None:
        if not callable(progress):
            raise TypeError(f"progress: expected a callable taking a Progress, got {type(progress).__name__}")
        cb = progress

        def shown(label: str, unit: str, done: int, total: int, runs: int) -> None:
            cb(Progress(label, unit, done, total, runs))

    try:
        out, messages = _core.run(argv, str(_BUNDLE), str(_WORKER), shown)
    except BaseException as e:
        # A failed command's notes and warnings ride on its exception.
        _warn(getattr(e, "messages", []), 3)
        raise
    _warn(messages, 3)
    return out, messages


def _warn(messages: List[str], stacklevel: int) -> None:
    """The command's warnings as RuntimeWarnings, pointing `stacklevel` frames up (the user's
    call of the public function)."""
    for m in messages:
        if m.startswith("warning: "):
            warnings.warn(m[len("warning: "):], RuntimeWarning, stacklevel=stacklevel + 1)


def tune(*, progress: Optional[ProgressCallback] = None, **options: Any) -> TuneResult:
    out, messages = _call("tune", options, progress, ["--json"])
    return TuneResult.parse(out, messages)


def tune_robust(*, progress: Optional[ProgressCallback] = None, **options: Any) -> TuneResult:
    """``tune(robust=True, ...)``: the gains tuned over the scenario set (heavier, weaker,
    slower-motored, noisier vehicles), validated on held-out draws (``result.validation``)."""
    return tune(progress=progress, robust=True, **options)


def evaluate(**options: Any) -> EvaluateResult:
    out, messages = _call("evaluate", options, None, ["--json"])
    return EvaluateResult.parse(out, messages)


def schedule(*, progress: Optional[ProgressCallback] = None, **options: Any) -> JsonResult:
    out, messages = _call("schedule", options, progress, ["--json"])
    return JsonResult.parse(out, messages)


def profiles(**options: Any) -> JsonResult:
    out, messages = _call("profiles", options, None, ["--json"])
    return JsonResult.parse(out, messages)


def simulate(**options: Any) -> Trace:
    argv = _options.argv("simulate", options)
    try:
        pairs, metrics, (kp, ki, kd), messages = _core.simulate(argv, str(_BUNDLE), str(_WORKER))
    except BaseException as e:
        _warn(getattr(e, "messages", []), 2)
        raise
    _warn(messages, 2)
    profile = options.get("profile") or _options.options("simulate")["profile"][2] or ""
    return Trace(str(profile), Gains(kp, ki, kd), json.loads(metrics), columns(pairs), messages)


def ssp(**options: Any) -> pathlib.Path:
    out = options.get("out")
    if out is None:
        raise TypeError("ssp() needs out=, the package to write (e.g. out='minimum_energy.ssp')")
    _call("ssp", options, None, [])
    return pathlib.Path(out)


def reference_trace(**options: Any) -> Reference:
    out, _ = _call("reference-trace", options, None, [])
    return Reference(str(options.get("profile", "")), columns(_core.csv_columns(out)))


def energy_optimal(**options: Any) -> Reference:
    """The energy-optimal landing profile sampled on a time grid (``reference_trace`` with
    ``profile="energy_optimal"``): the least rotor energy for its landing time, by default the
    energy-optimal one."""
    if "profile" in options:
        raise TypeError("energy_optimal() got an unexpected keyword argument 'profile'")
    return reference_trace(profile="energy_optimal", **options)


def tqdm_progress(**tqdm_options: Any) -> ProgressCallback:
    """A ``progress`` callback that draws tqdm bars (one per stage; tqdm must be installed)."""
    from tqdm.auto import tqdm  # type: ignore[import-untyped]

    state: Dict[str, Any] = {}

    def show(p: Progress) -> None:
        bar = state.get("bar")
        if bar is None or state.get("label") != p.label:
            if bar is not None:
                bar.close()
            bar = tqdm(total=p.total, desc=p.label, unit=f" {p.unit}", **tqdm_options)
            state.update(bar=bar, label=p.label)
        bar.n = p.done
        bar.set_postfix_str(f"{p.runs} runs", refresh=False)
        bar.refresh()
        if p.done >= p.total:
            bar.close()
            state.pop("bar")

    return show


tune.__doc__ = _options.doc(
    "tune",
    """Tunes the altitude controller for each profile through the FMUs (``autotuner tune``).

    progress: a callable taking a Progress, called as the search advances (``tqdm_progress()``
    draws tqdm bars). Returns a TuneResult (``result.gains["minimum_energy"].kp``, ...).""",
)
evaluate.__doc__ = _options.doc(
    "evaluate", "The metrics of given gains on each profile (``autotuner evaluate``): an EvaluateResult."
)
schedule.__doc__ = _options.doc(
    "schedule",
    """Gains tuned at a grid of start altitudes (``autotuner schedule``): the schedule.json
    document. progress: as for tune.""",
)
profiles.__doc__ = _options.doc("profiles", "Table 1 of the paper recomputed (``autotuner profiles``).")
simulate.__doc__ = _options.doc(
    "simulate", "One closed-loop run (``autotuner simulate``): a Trace of numpy arrays and the metrics."
)
ssp.__doc__ = _options.doc(
    "ssp",
    """An SSP 1.0 package of the closed loop with given gains over the wheel's FMI 2.0 FMUs
    (``autotuner ssp``), for fmpy, libcosim or any SSP host. Returns the path written (out=).""",
)
reference_trace.__doc__ = _options.doc(
    "reference-trace", "A landing profile sampled on a time grid (``autotuner reference-trace``): a Reference."
)
