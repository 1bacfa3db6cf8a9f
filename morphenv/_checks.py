"""The argument checks the Python layer does itself (what does not cross into the core), one
helper per kind, so every refusal reads alike and carries ``name`` and ``valid``.

Types follow one rule everywhere (as in the core's schemas): ``bool`` is never a number; an
``int`` (or NumPy integer) is accepted wherever a float is; ``None`` means the default.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from morphenv.errors import ParameterError


def _range_text(lo: float | None, hi: float | None) -> str:
    return f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int in ``[lo, hi]`` (None: unbounded); refused naming ``name``."""
    valid = f"an integer in {_range_text(lo, hi)}"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}: expected an integer, got {type(value).__name__} {value!r}", name=name, valid=valid)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ParameterError(f"{name} = {value} is out of range: valid range is {valid}", name=name, valid=valid)
    return int(value)


def check_float(name: str, value: Any, lo: float | None = None, hi: float | None = None) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (None: unbounded); refused naming ``name``."""
    valid = _range_text(lo, hi)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name}: expected a float, got {type(value).__name__} {value!r}", name=name, valid=valid)
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {v} is not finite: it must be a finite number", name=name, valid="a finite number")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ParameterError(f"{name} = {v} is out of range: valid range is {valid}", name=name, valid=valid)
    return v


def check_choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    """``value`` if it is one of ``choices``; refused naming ``name`` and listing them."""
    choices = tuple(choices)
    if isinstance(value, bool) or value not in choices:
        valid = ", ".join(map(repr, choices))
        raise ParameterError(f"unknown {name} {value!r}: valid choices are {valid}", name=name, valid=valid)
    return value


def check_seed(name: str, seed: Any) -> int | None:
    """None, or an integer seed in ``[0, 2**64)``."""
    return None if seed is None else check_int(name, seed, 0, 2**64 - 1)
