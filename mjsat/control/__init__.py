"""Controllers, independent of any plant's internals, and their registry.

:data:`PRESETS` names the controller settings of a study: ``as_written``
is the paper read literally (DeePC sampled at the FE step, Algorithm 1's
start, the Lyapunov law with the plant's root-curvature sensor);
``reproduce`` is the set of documented departures that reproduce the
paper's Table I best (docs/REPRODUCTION.md measures each one).
"""

from __future__ import annotations

from typing import Any

from mjsat.control.base import Controller, ZeroTorque
from mjsat.errors import ParameterError

CONTROLLERS = ("none", "pd", "lyapunov", "deepc")

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "as_written": {
        "lyapunov": {"curvature": "sensor"},
        "deepc": {"sample_period": 0.05, "start": "paper", "rank": "full"},
    },
    "reproduce": {
        # The printed law diverges under a 0.05 s hold and, run continuously,
        # settles in > 400 s; without its root-strain terms it gives the
        # paper's 58.6 s (docs/REPRODUCTION.md, "Lyapunov").
        "lyapunov": {"curvature": "none"},
        # N = 20 samples span one period of the first flexible mode, measured
        # from a pulse response (0.55 s on the paper's plant); the system is at
        # rest before t = 0 (docs/REPRODUCTION.md).
        "deepc": {"sample_period": "auto", "start": "rest", "rank": "full"},
    },
}
DEFAULT_PRESET = "reproduce"

__all__ = ["CONTROLLERS", "Controller", "DEFAULT_PRESET", "PRESETS", "ZeroTorque",
           "check_controller", "controller_options"]


def check_controller(name: str) -> str:
    """``name`` if it is a controller, else a ParameterError listing them."""
    if name not in CONTROLLERS:
        raise ParameterError(f"unknown controller {name!r}; valid choices: "
                             f"{', '.join(CONTROLLERS)}")
    return name


def controller_options(name: str, preset: str = DEFAULT_PRESET,
                       options: dict[str, Any] | None = None) -> dict[str, Any]:
    """The options of controller ``name`` under ``preset``, with ``options``
    (keyword arguments of the controller's class) on top."""
    check_controller(name)
    if preset not in PRESETS:
        raise ParameterError(f"unknown preset {preset!r}; valid choices: {', '.join(PRESETS)}")
    return {**PRESETS[preset].get(name, {}), **(options or {})}
