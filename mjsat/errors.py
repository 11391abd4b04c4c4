"""The exception hierarchy of mjsat.

Every error mjsat raises on purpose derives from :class:`MjsatError`, so the
command line can turn each into a one-line message: exit status 2 for bad
input (the :class:`ValueError` subclasses, as python-control's
``ControlDimension(ValueError)``, so code that catches ``ValueError`` keeps
working) and 1 for a run that fails at run time (:class:`SimulationError`).
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Hashable, Iterable
from typing import Any, TypeVar

T = TypeVar("T")

#: Longest echo of a value in an error message [characters].
MAX_ECHO = 200


class MjsatError(Exception):
    """Base class of every error mjsat raises deliberately."""


class ParameterError(MjsatError, ValueError):
    """A parameter, option or input value is invalid (names the value)."""


class DataError(MjsatError, ValueError):
    """Data given to mjsat is unusable: a foreign or corrupted file, or
    data that is not persistently exciting."""


class MissingExtraError(MjsatError):
    """An optional dependency (an ``extra``: plot, ray, parquet) is not
    installed; the message says how to install it."""


class SimulationError(MjsatError, RuntimeError):
    """A simulator or closed loop diverged or produced a non-finite state.
    (DeePC's solver failures are not errors: they are handled and counted.)"""


class SweepFailure(SimulationError):
    """A sweep cannot go on at run time (its workers cannot start, a write
    fails): exit status 1, as for a failed run."""


def choice_error(what: str, value: object, choices: Iterable[object]) -> ParameterError:
    """The one error for a value outside its valid choices: it names the
    value, lists the choices and, for a near miss, suggests one
    (``difflib.get_close_matches``), e.g. "unknown plant 'muj'; valid
    choices: fe, mujoco (did you mean 'mujoco'?)"."""
    valid = [str(c) for c in choices]
    near = difflib.get_close_matches(str(value), valid, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near and near[0] != str(value) else ""
    return ParameterError(f"unknown {what} {value!r}; valid choices: {', '.join(valid)}{hint}")


def check_choice(what: str, value: T, choices: Iterable[object]) -> T:
    """``value`` if it is one of ``choices``, else :func:`choice_error`."""
    options = tuple(choices)
    if not isinstance(value, Hashable) or value not in options:
        raise choice_error(what, value, options)
    return value


def check_integer(name: str, value: object, low: int = 1, unit: str | None = None) -> int:
    """``value`` as an int if it is an integer (Python's or NumPy's, not a
    bool) >= ``low``, else a ParameterError naming ``name`` (and the ``unit``
    it counts, if given)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        counted = f" ({unit})" if unit else ""
        raise ParameterError(f"{name}={shown(value)} must be an integer >= {low}{counted}")
    return int(value)


def shown(value: Any) -> str:
    """``repr(value)`` cut to :data:`MAX_ECHO` characters, for error messages that echo input."""
    try:
        text = repr(value)
    except RecursionError:  # a value nested deeper than repr goes
        text = f"<{type(value).__name__} nested too deeply to show>"
    if len(text) <= MAX_ECHO:
        return text
    return f"{text[:MAX_ECHO]}... ({len(text)} characters)"


def check_number(
    name: str, value: Any, *, positive: bool = False, nonnegative: bool = False, unit: str = ""
) -> float:
    """``value`` as a finite float (0.0 for −0.0), > 0 if ``positive``, >= 0
    if ``nonnegative``; else a ParameterError naming ``name`` (and the
    ``unit`` it is in, if given)."""
    in_unit = f" ({unit})" if unit else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{name}={shown(value)} must be a finite number{in_unit}")
    if positive and not value > 0:
        raise ParameterError(f"{name}={value!r} must be > 0{in_unit}")
    if nonnegative and not value >= 0:
        raise ParameterError(f"{name}={value!r} must be >= 0{in_unit}")
    return float(value) + 0.0


def check_whole(name: str, value: Any, minimum: int) -> int:
    """:func:`check_integer` of a value read from a file: an integral float
    (20.0, as JSON and TOML files may give it) counts as its integer."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return check_integer(name, value, minimum)


def check_pair(name: str, value: Any, strict: bool = False) -> tuple[float, float]:
    """``value`` as a pair (lo, hi) of finite floats with lo <= hi (lo < hi
    if ``strict``)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ParameterError(f"{name}={shown(value)} must be a pair [lo, hi]")
    lo, hi = (check_number(name, v) for v in value)
    if not (lo < hi if strict else lo <= hi):
        raise ParameterError(f"{name}={value!r} must satisfy lo {'<' if strict else '<='} hi")
    return lo, hi
