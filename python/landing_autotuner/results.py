"""What the functions return: the command line's JSON as Python objects, traces as numpy arrays.

Every result keeps the command's JSON text: ``to_json()`` gives it back exactly as
``autotuner <command> --json`` prints it, and ``raw`` holds it parsed. ``messages`` holds the
notes and warnings the command printed beside its output (stderr on the command line).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, ClassVar, Dict, List, Mapping, Optional, Type, TypeVar

import numpy as np


@dataclass(frozen=True)
class Gains:
    """Gains of eq 60: thrust = Kp e + Ki int(e) + Kd de/dt (+ feedforward)."""

    kp: float
    """Proportional gain [N/m]."""
    ki: float
    """Integral gain [N/(m s)]."""
    kd: float
    """Derivative gain [N s/m]."""

    @classmethod
    def of(cls, d: Mapping[str, Any]) -> "Gains":
        return cls(kp=d["kp"], ki=d["ki"], kd=d["kd"])


@dataclass(frozen=True)
class Evaluation:
    """The cost and metrics of gains on a scenario (or a scenario set)."""

    gains: Gains
    cost: float
    metrics: Optional[Dict[str, Any]]
    """ISE [m^2 s], peak_error [m], undershoot [m], landing_time [s], touchdown_speed [m/s],
    energy [J], ... (docs/guide.md lists them); None when the run failed."""
    error: Optional[str]
    """Why the run failed, or None."""

    @classmethod
    def of(cls, d: Mapping[str, Any]) -> "Evaluation":
        return cls(Gains.of(d["gains"]), d["cost"], d.get("metrics"), d.get("error"))


@dataclass(frozen=True)
class TunedProfile:
    """One profile of a tune: the tuned gains and what they fly, beside Table 2's."""

    profile: str
    gains: Gains
    evaluation: Evaluation
    paper: Optional[Evaluation]
    """The paper's Table 2 gains in the same loop (None where Table 2 has none)."""
    simulink: Evaluation
    """The Simulink model's default gains in the same loop."""
    scenario: Dict[str, Any]
    evaluations: int
    """Closed-loop runs the search spent."""
    wall_time_s: float

    @classmethod
    def of(cls, d: Mapping[str, Any]) -> "TunedProfile":
        paper = d.get("paper")
        return cls(
            profile=d["profile"],
            gains=Gains.of(d["gains"]),
            evaluation=Evaluation.of(d["evaluation"]),
            paper=Evaluation.of(paper) if paper is not None else None,
            simulink=Evaluation.of(d["simulink"]),
            scenario=d["scenario"],
            evaluations=d["evaluations"],
            wall_time_s=d["wall_time_s"],
        )


R = TypeVar("R", bound="JsonResult")


@dataclass
class JsonResult:
    """A command's JSON output."""

    raw: Any
    """The JSON parsed."""
    messages: List[str]
    """Notes and warnings of the command (its stderr on the command line)."""
    _text: str = field(repr=False)

    def to_json(self) -> str:
        """The JSON exactly as the command line prints it."""
        return self._text

    @classmethod
    def parse(cls: Type[R], text: str, messages: List[str]) -> R:
        return cls(json.loads(text), messages, text.rstrip("\n"))


@dataclass
class TuneResult(JsonResult):
    """``tune``: a gain table (``gains.json`` of ``tune --out``)."""

    @property
    def profiles(self) -> List[TunedProfile]:
        return [TunedProfile.of(p) for p in self.raw["profiles"]]

    @property
    def gains(self) -> Dict[str, Gains]:
        """The tuned gains by profile."""
        return {p.profile: p.gains for p in self.profiles}

    @property
    def validation(self) -> Optional[Dict[str, Any]]:
        """With ``robust=True``: nominal vs robust gains on the held-out draws."""
        v = self.raw.get("validation")
        return v if isinstance(v, dict) else None

    def __getitem__(self, profile: str) -> TunedProfile:
        for p in self.profiles:
            if p.profile == profile:
                return p
        raise KeyError(f"{profile}: tuned {', '.join(self.gains)}")


@dataclass
class EvaluateResult(JsonResult):
    """``evaluate``: per profile, the evaluation and (``validate=True``) the validation."""

    @property
    def evaluations(self) -> Dict[str, Evaluation]:
        return {r["profile"]: Evaluation.of(r["evaluation"]) for r in self.raw}


@dataclass
class Trace:
    """One closed-loop run (``simulate``): numpy arrays of every signal, the gains, the metrics.

    The arrays carry the CSV's columns of ``autotuner simulate`` (``columns``, by CSV name), and
    as attributes: ``t`` [s], ``z_ref``, ``z`` [m], ``vz_ref``, ``vz`` [m/s], ``estimate`` (the
    altitude the controller saw: the Kalman estimate in the realistic loop) [m],
    ``vz_estimate`` [m/s], ``sonar`` [m], ``thrust_cmd``, ``thrust`` [N], ``energy`` [J].
    """

    profile: str
    gains: Gains
    metrics: Dict[str, Any]
    columns: Dict[str, np.ndarray]
    messages: List[str]

    _NAMES: ClassVar[Dict[str, str]] = {
        "t": "t_s",
        "z_ref": "z_ref_m",
        "z": "z_m",
        "vz_ref": "vz_ref_m_s",
        "vz": "vz_m_s",
        "estimate": "z_meas_m",
        "vz_estimate": "vz_meas_m_s",
        "sonar": "z_sonar_m",
        "thrust_cmd": "thrust_cmd_n",
        "thrust": "thrust_n",
        "energy": "energy_j",
    }

    def __getattr__(self, name: str) -> np.ndarray:
        columns: Dict[str, np.ndarray] = self.__dict__.get("columns", {})
        if name in Trace._NAMES and Trace._NAMES[name] in columns:
            return columns[Trace._NAMES[name]]
        raise AttributeError(name)

    def to_json(self) -> str:
        """The run as JSON: profile, gains, metrics and every column as a list."""
        return json.dumps(
            {
                "profile": self.profile,
                "gains": {"kp": self.gains.kp, "ki": self.gains.ki, "kd": self.gains.kd},
                "metrics": self.metrics,
                "trace": {k: v.tolist() for k, v in self.columns.items()},
            }
        )


@dataclass
class Reference:
    """A landing profile sampled on a time grid (``reference-trace``): ``t`` [s], ``z_ref`` [m],
    ``vz_ref`` [m/s], ``az_ref`` [m/s^2], ``thrust_ff`` [N], ``landed`` (1 after touchdown)."""

    profile: str
    columns: Dict[str, np.ndarray]

    def __getattr__(self, name: str) -> np.ndarray:
        columns: Dict[str, np.ndarray] = self.__dict__.get("columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(name)

    def to_json(self) -> str:
        return json.dumps({"profile": self.profile, **{k: v.tolist() for k, v in self.columns.items()}})


def columns(pairs: List[Any]) -> Dict[str, np.ndarray]:
    """(name, little-endian f64 bytes) pairs as read-only numpy arrays (no copy, no Python loop)."""
    return {name: np.frombuffer(data, dtype="<f8") for name, data in pairs}
