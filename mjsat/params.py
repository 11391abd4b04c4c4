"""Physical and numerical parameters of the flexible spacecraft, validated.

The defaults are the paper's (Section IV): EI = 120 N·m², J = 400 kg·m²,
rho = 20 kg/m, L = 5 m, 20 finite elements of 0.25 m and a control period of
0.05 s.  A :class:`Params` is frozen; build variants with :meth:`Params.replace`
or from ``NAME=VALUE`` strings with :meth:`Params.from_strings`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Mapping
from typing import Any

from mjsat.errors import ParameterError, check_integer, check_number, shown

MUJOCO_MODELS = ("links", "flexcomp")
#: ``mujoco_timestep`` value asking for the step to be derived from the model.
AUTO = "auto"

#: The accepted range (lowest, highest, unit) of every numeric parameter.  Generous around the
#: physics (the paper's values are 120, 400, 20, 5, 20, 0.05): J reaches 1e±12 so that the
#: analytic limits (pinned-free and clamped-free beam) stay reachable; what a value costs to
#: simulate is bounded apart from its range, by :mod:`mjsat.budget`.  Beyond these ranges the
#: numerics overflow (``EI=1e308``) long before a run could mean anything.
RANGES: dict[str, tuple[float, float, str]] = {
    "EI": (1e-3, 1e10, "N·m²"),
    "J": (1e-12, 1e12, "kg·m²"),
    "rho": (1e-3, 1e5, "kg/m"),
    "L": (1e-2, 1e3, "m"),
    "segments": (1, 2000, "-"),
    "control_dt": (1e-4, 10.0, "s"),
    "fe_substeps": (1, 100_000, "-"),
    "rho_inf": (0.0, 1.0, "-"),
    "mujoco_timestep": (1e-12, 1.0, "s"),
}


@dataclasses.dataclass(frozen=True)
class Params:
    """Parameters of the hub-beam system and of its simulators.

    Attributes:
        EI: Bending stiffness of the appendage in [N·m²].
        J: Moment of inertia of the rigid hub about its axis in [kg·m²].
        rho: Mass per unit length of the appendage in [kg/m].
        L: Length of the appendage in [m].
        segments: Number of finite elements (FE plant) or links (MuJoCo
            plant) along the appendage [-].
        control_dt: Control period: the torque is held constant over it and
            every plant's ``step`` advances by it, in [s].
        fe_substeps: Generalized-alpha steps per control period [-].  The
            paper integrates with the control period itself (1).
        rho_inf: Spectral radius at infinite frequency of the
            generalized-alpha integrator [-], in [0, 1].  1 is the
            energy-conserving trapezoidal rule; smaller values damp the
            high, poorly resolved modes.  Default 0.9: it removes the
            highest FE modes' numerical noise while leaving the first mode's
            amplitude unchanged to < 0.1 % over 100 s (tests/test_fe.py).
        mujoco_timestep: Physics time step of the MuJoCo plant in [s], or
            ``"auto"`` (default): the largest step that divides
            ``control_dt`` into a whole number of sub-steps and stays below
            the model's explicit-Euler stability limit (at most 0.005 s;
            0.005 s for the paper's parameters; :func:`mjsat.mjmodes.physics_timestep`).
            A number must divide ``control_dt`` and be below that limit
            (checked when a MuJoCo model is built).
        mujoco_model: Which MuJoCo appendage model to build: ``links`` (rigid
            finite elements joined by elastic hinges) or ``flexcomp`` (a
            MuJoCo 1D flexcomp rod with ``<elasticity>``).

    Every numeric parameter must lie in its range of :data:`RANGES` (checked here, the error
    names the value, its range and unit).
    """

    EI: float = 120.0
    J: float = 400.0
    rho: float = 20.0
    L: float = 5.0
    segments: int = 20
    control_dt: float = 0.05
    fe_substeps: int = 1
    rho_inf: float = 0.9
    mujoco_timestep: float | str = AUTO
    mujoco_model: str = "links"

    def __post_init__(self) -> None:
        for name in ("EI", "J", "rho", "L", "control_dt"):
            # One spelling per value: 80 and 80.0 must hash (and compare) alike.
            object.__setattr__(self, name, check_number(name, getattr(self, name)))
            check_range(name, getattr(self, name))
        step = self.mujoco_timestep
        if step != AUTO:
            if isinstance(step, str):
                expected = f"a number > 0 or {AUTO!r}"
                raise ParameterError(f"mujoco_timestep={shown(step)} must be {expected}")
            step = check_number("mujoco_timestep", step, positive=True)
            object.__setattr__(self, "mujoco_timestep", step)
            check_range("mujoco_timestep", step)
        for name in ("segments", "fe_substeps"):
            object.__setattr__(self, name, check_integer(name, getattr(self, name)))
            check_range(name, getattr(self, name))
        check_number("rho_inf", self.rho_inf)
        if not 0.0 <= self.rho_inf <= 1.0:
            raise ParameterError(f"rho_inf={self.rho_inf!r} must lie in [0, 1]")
        if self.mujoco_model not in MUJOCO_MODELS:
            raise ParameterError(
                f"mujoco_model={shown(self.mujoco_model)} is not one of {', '.join(MUJOCO_MODELS)}"
            )

    # ------------------------------------------------------------------
    @property
    def total_inertia(self) -> float:
        """Inertia of hub and undeformed beam about the hub axis, J + rho L³/3,
        in [kg·m²]."""
        return self.J + self.rho * self.L**3 / 3.0

    @property
    def element_length(self) -> float:
        """Length of one finite element or link, L / segments, in [m]."""
        return self.L / self.segments

    def replace(self, **changes: Any) -> Params:
        """A copy with ``changes`` applied (validated); unknown names raise."""
        unknown = set(changes) - set(field_names())
        if unknown:
            raise ParameterError(_unknown_message(sorted(unknown)[0]))
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_strings(cls, items: Iterable[str], base: Params | None = None) -> Params:
        """Parameters from ``NAME=VALUE`` strings (the CLI's ``--param``)."""
        changes: dict[str, Any] = {}
        for item in items:
            name, sep, text = item.partition("=")
            name, text = name.strip(), text.strip()
            if not sep or not name or not text:
                raise ParameterError(f"--param {shown(item)} is not of the form NAME=VALUE")
            changes[name] = _parse_value(name, text)
        return (base or cls()).replace(**changes)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (JSON-serializable)."""
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        """The parameters as a JSON string."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Params:
        """Parameters from :meth:`to_dict` output; unknown names raise."""
        return cls().replace(**data)


def field_names() -> tuple[str, ...]:
    """Names of all parameters, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(Params))


def _unknown_message(name: str) -> str:
    return f"unknown parameter {shown(name)}; valid names: {', '.join(field_names())}"


def _parse_value(name: str, text: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(Params)}
    if name not in fields:
        raise ParameterError(_unknown_message(name))
    kind = fields[name].type
    if kind == "str" or (kind == "float | str" and text == AUTO):
        return text
    if kind == "int":
        try:
            return int(text)
        except ValueError:
            raise ParameterError(f"{name}={shown(text)} must be an integer") from None
    try:
        return float(text)
    except ValueError:
        expected = f"a number > 0 or {AUTO!r}" if kind == "float | str" else "a number"
        raise ParameterError(f"{name}={shown(text)} must be {expected}") from None


def check_range(name: str, value: float) -> None:
    """A ParameterError naming ``value``, its unit and its range unless it lies in
    ``RANGES[name]``."""
    lo, hi, unit = RANGES[name]
    if not lo <= value <= hi:
        units = "" if unit == "-" else f" {unit}"
        raise ParameterError(
            f"{name}={value!r} is outside its accepted range [{lo:g}, {hi:g}]{units} "
            "(mjsat.params.RANGES)"
        )
