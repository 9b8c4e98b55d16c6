"""The native half of landing_autotuner (Rust, pyo3): the autotuner's commands on a host that
collects their output for Python."""

from typing import Callable, List, Optional, Sequence, Tuple

__all__ = ["__version__", "TunerError", "FmuError", "run", "simulate", "csv_columns", "arguments"]

__version__: str

class TunerError(RuntimeError):
    """The tuner's work failed (a command that exits 1 on the command line)."""

class FmuError(TunerError):
    """An FMU failed: it would not load, instantiate or step, or every run of it failed."""

def run(
    argv: Sequence[str],
    bundle: str,
    worker: str,
    progress: Optional[Callable[[str, str, int, int, int], object]] = None,
) -> Tuple[str, List[str]]:
    """Runs a command line (without the program name): (its output, its messages)."""

def simulate(
    argv: Sequence[str], bundle: str, worker: str
) -> Tuple[List[Tuple[str, bytes]], str, Tuple[float, float, float], List[str]]:
    """A `simulate` run: (columns as little-endian f64 bytes, metrics JSON, (kp, ki, kd), messages)."""

def csv_columns(text: str) -> List[Tuple[str, bytes]]:
    """A CSV table of numbers as (name, little-endian f64 bytes) columns."""

def arguments(command: str) -> List[Tuple[str, str, str, Optional[str]]]:
    """The options of a command: (long name, kind, help, default)."""
