"""The exception hierarchy of mjsat.

Every error mjsat raises on purpose derives from :class:`MjsatError`, so the
command line can turn each into a one-line message: exit status 2 for bad
input (the :class:`ValueError` subclasses, as python-control's
``ControlDimension(ValueError)``, so code that catches ``ValueError`` keeps
working) and 1 for a run that fails at run time (:class:`SimulationError`).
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
    """A simulator or closed loop diverged or produced a non-finite state.
    (DeePC's solver failures are not errors: they are handled and counted.)"""
