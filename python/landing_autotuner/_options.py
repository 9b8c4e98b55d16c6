"""Keyword arguments to the command line: ``h_end=0`` is ``--h-end 0``.

The options each command takes, their kinds and their help come from the binary's own
definitions (``_core.arguments``), so a new option of the command line is an argument here
without a change, and the help of every function lists them.
"""

from __future__ import annotations

import numbers
import os
from functools import lru_cache
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from . import _core

#: The options the functions set themselves (their output format).
RESERVED = ("json",)


@lru_cache(maxsize=None)
def options(command: str) -> Dict[str, Tuple[str, str, Optional[str]]]:
    """The options of ``command`` by Python name: (kind, help, default)."""
    return {
        long.replace("-", "_"): (kind, help, default)
        for long, kind, help, default in _core.arguments(command)
        if long not in RESERVED
    }


def _text(name: str, value: Any) -> str:
    """One option value as the command line spells it (floats as their shortest round-trip
    repr, so the binary reads back the same double)."""
    if isinstance(value, bool):
        raise TypeError(f"{name}: expected a number, a string or a path, got the bool {value!r}")
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        return value
    if isinstance(value, os.PathLike):
        return str(os.fspath(value))
    if isinstance(value, (tuple, list)) and len(value) == 2:
        # An interval such as kp_bounds=(0.5, 8): LO,HI.
        return ",".join(_text(name, v) for v in value)
    raise TypeError(
        f"{name}: expected a number, a string, a path or a (low, high) pair, got {type(value).__name__}"
    )


def argv(command: str, kwargs: Mapping[str, Any], extra: Sequence[str] = ()) -> List[str]:
    """The command line of ``command`` with ``kwargs`` as its options (None: the default).

    Raises TypeError for an option the command does not have or a value of the wrong type;
    the binary's parser then checks the values themselves (ValueError with its message).
    """
    known = options(command)
    out = [command]
    for name, value in kwargs.items():
        if name not in known:
            raise TypeError(
                f"{command.replace('-', '_')}() got an unexpected keyword argument '{name}'; "
                f"its options: {', '.join(sorted(known))}"
            )
        if value is None:
            continue
        kind = known[name][0]
        flag = "--" + name.replace("_", "-")
        if kind == "flag":
            if not isinstance(value, bool):
                raise TypeError(f"{name}: expected True or False, got {type(value).__name__}")
            if value:
                out.append(flag)
        elif kind == "multiple":
            values = value if isinstance(value, (list, tuple)) else [value]
            # --flag=value: a value such as -1 is not read as an option.
            out += [f"{flag}={_text(name, v)}" for v in values]
        else:
            out.append(f"{flag}={_text(name, value)}")
    return out + list(extra)


def doc(command: str, summary: str) -> str:
    """``summary`` followed by every option of ``command`` with the command line's help."""
    lines = [summary.strip(), "", "Options (keyword arguments; None keeps the default):", ""]
    for name, (kind, help, default) in sorted(options(command).items()):
        what = {"flag": "bool", "multiple": "value or list of values", "value": "value"}[kind]
        shown = f", default {default}" if default is not None else ""
        lines.append(f"{name} ({what}{shown})")
        for line in help.replace("\\[", "[").replace("\\]", "]").strip().splitlines():
            lines.append(f"    {line.strip()}")
    return "\n".join(lines)
