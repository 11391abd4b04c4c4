"""The exception hierarchy of mjsat.

Every error mjsat raises on purpose derives from :class:`MjsatError`, so the
command line can turn each into exit status 2 and a one-line message.  Errors
caused by the caller's input are also :class:`ValueError` (as in
python-control's ``ControlDimension(ValueError)``), so ordinary Python code
that catches ``ValueError`` keeps working.
"""

from __future__ import annotations


class MjsatError(Exception):
    """Base class of every error mjsat raises deliberately."""


class ParameterError(MjsatError, ValueError):
    """A parameter, option or input value is invalid (names the value)."""


class DataError(MjsatError, ValueError):
    """Data given to mjsat is unusable: a foreign or corrupted file, or
    data that is not persistently exciting."""


class SimulationError(MjsatError, RuntimeError):
    """A simulator diverged or produced a non-finite state."""


class SolverError(MjsatError, RuntimeError):
    """An optimization solver failed in a way that cannot be recovered."""
