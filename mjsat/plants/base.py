"""What every plant shares: the measurement, the disturbance, the interface.

A controller only ever sees a :class:`Measurement`; a plant never imports a
controller.  All quantities are SI: angles in [rad], lengths in [m], time in
[s], torques in [N·m].
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from mjsat.errors import ParameterError, check_integer
from mjsat.params import Params

#: One plant's torque [N·m], or a batch's (B,) array of them.
Torque = TypeVar("Torque", float, np.ndarray)


@dataclasses.dataclass(frozen=True)
class Measurement:
    """What the sensors give at one control step.

    Attributes:
        time: Simulation time in [s].
        hub_angle: Hub angle θ in [rad].
        hub_rate: Hub angular rate θ_t in [rad/s].
        tip_deflection: Elastic tip deflection y(L) in the hub (body) frame,
            in [m].
        tip_angle: Angle of the hub-to-tip line in the inertial frame,
            θ + atan2(y(L), L) for a linear beam, in [rad].
        root_curvature: Curvature at the root y_xx(0) in [1/m].
        root_curvature_rate: Its rate y_xxt(0) in [1/(m·s)].
    """

    time: float
    hub_angle: float
    hub_rate: float
    tip_deflection: float
    tip_angle: float
    root_curvature: float
    root_curvature_rate: float


MEASUREMENT_FIELDS = tuple(f.name for f in dataclasses.fields(Measurement))


@dataclasses.dataclass(frozen=True)
class Disturbance:
    """An external load held over one control period (process noise); a
    batched plant's fields are (B,) arrays, one per episode.

    Attributes:
        hub_torque: Torque on the hub about its axis in [N·m].
        beam_load: Uniform transverse load on the appendage, per unit length,
            perpendicular to the undeformed beam (positive in the direction
            of positive θ) in [N/m].
    """

    hub_torque: float = 0.0
    beam_load: float = 0.0

    def __post_init__(self) -> None:
        for name in ("hub_torque", "beam_load"):
            value = getattr(self, name)
            # floats first: one plant's loads, every step of a run
            one = isinstance(value, (float, int))
            if not (math.isfinite(value) if one else np.isfinite(value).all()):
                raise ParameterError(f"disturbance {name}={value!r} must be finite")


class Plant(abc.ABC):
    """A simulator of the hub-beam system, stepped once per control period.

    Args:
        params: The plant's parameters.
        torque_limit: The actuator's limit U [N·m]: the hub torque a
            :meth:`step` applies is the commanded one saturated at ±U
            (:meth:`actuator_torque`); disturbances (process noise, the
            impulse of a run) act beside the actuator and are not limited.
            None: unlimited.
    """

    #: Short name used in paths, tables and the CLI (``fe``, ``mujoco``).
    name: str = "plant"
    #: The actuator's limit [N·m] (None: unlimited), set by ``__init__``.
    torque_limit: float | None = None
    #: Whether the plant steps several episodes at once: its torques,
    #: disturbances and measurements then have a leading episode axis.
    batched: bool = False
    #: Episodes stepped together (1 for a single plant).
    episodes: int = 1

    def __init__(self, params: Params, torque_limit: float | None = None) -> None:
        self.params = params
        self.torque_limit = check_torque_limit(torque_limit)

    def _single(self, what: str) -> None:
        """Raise :meth:`_batch_error` for ``what`` if this is a batch."""
        if self.batched:
            raise self._batch_error(what)

    def _batch_error(self, what: str) -> ParameterError:
        """The error of a batch asked for ``what``, which is one plant's."""
        return ParameterError(
            f"{what} is one plant's; this {self.name} plant is a batch of "
            f"{self.episodes} episodes (use one plant per episode)"
        )

    def actuator_torque(self, torque: Torque) -> Torque:
        """The torque [N·m] the actuator applies for the command ``torque``
        (a float, or a batch's (B,) array): saturated at ±:attr:`torque_limit`."""
        limit = self.torque_limit
        if limit is None:
            return torque
        if isinstance(torque, np.ndarray):  # a batch's torques
            return np.clip(torque, -limit, limit)
        return max(-limit, min(torque, limit))

    def reset(
        self,
        hub_angle: float = 0.0,
        hub_rate: float = 0.0,
        tip_deflection: float = 0.0,
        tip_rate: float = 0.0,
    ) -> Measurement:
        """Restart at time 0 from the given state and return the measurement.

        The beam starts in the static shape of a tip-loaded cantilever,
        y(x) = δ x² (3L − x) / (2 L³), scaled to ``tip_deflection`` [m] and
        moving in the same shape with tip velocity ``tip_rate`` [m/s]; the hub
        at ``hub_angle`` [rad] turning at ``hub_rate`` [rad/s].  A batch
        takes scalars or (B,) arrays.
        """
        self._start(hub_angle, hub_rate, tip_deflection, tip_rate)
        self._k = 0
        return self.measure()

    @abc.abstractmethod
    def _start(self, hub_angle, hub_rate, tip_deflection, tip_rate) -> None:
        """Set the state :meth:`reset` restarts from (its arguments)."""

    @abc.abstractmethod
    def step(self, torque: float, disturbance: Disturbance | None = None) -> Measurement:
        """Advance one control period with ``torque`` [N·m] held constant."""

    @abc.abstractmethod
    def measure(self) -> Measurement:
        """The current measurement."""

    @abc.abstractmethod
    def beam_points(self, n: int = 21) -> np.ndarray:
        """(n, 3) positions [m] of points equally spaced along the appendage,
        root first, in the inertial frame (hub axis at the origin, z up)."""

    @abc.abstractmethod
    def energy(self) -> float:
        """Kinetic plus elastic energy of hub and appendage in [J]."""

    @property
    def time(self) -> float:
        """Current simulation time in [s]."""
        return self.measure().time

    @property
    def control_dt(self) -> float:
        """The control period [s]: one :meth:`step`."""
        return self.params.control_dt

    def hold(self, torque: float, periods: int, disturbances: np.ndarray | None = None) -> None:
        """Advance ``periods`` control periods with ``torque`` [N·m] held, as
        that many :meth:`step` calls would, without a Measurement per period
        (read the state after with :meth:`hub_and_tip` or :meth:`measure`).
        One plant's alone.

        Args:
            disturbances: Optional (periods, 2) process noise, hub torque
                [N·m] and uniform beam load [N/m] of each period.
        """
        self._single("hold")
        periods = check_periods(periods)
        self._hold(check_torque(torque), periods, check_disturbances(disturbances, periods))

    def _hold(self, torque: float, periods: int, rows: np.ndarray | None) -> None:
        """:meth:`hold` with checked inputs (``rows``: the disturbances)."""
        raise NotImplementedError(f"the {self.name} plant does not hold a torque")

    def hub_and_tip(self) -> tuple[float, float, float]:
        """(hub angle [rad], hub rate [rad/s], tip angle [rad]) now: the
        fields of :meth:`measure` a PD law and DeePC's data need."""
        m = self.measure()
        return m.hub_angle, m.hub_rate, m.tip_angle

    def rollout(self, torques: np.ndarray, disturbances: np.ndarray | None = None) -> np.ndarray:
        """An open-loop forecast from the current state, which is left as it
        was.  One plant's alone.

        Args:
            torques: (K,) commanded torques [N·m], one per control period.
            disturbances: Optional (K, 2) process noise per period (hub
                torque [N·m], uniform beam load [N/m]).

        Returns:
            (K, 3): :meth:`hub_and_tip` after each of the K periods.
        """
        self._single("rollout")
        tau = check_torques(torques)
        return self._rollout(tau, check_disturbances(disturbances, tau.size))

    def _rollout(self, torques: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
        """:meth:`rollout` with checked inputs (``rows``: the disturbances)."""
        raise NotImplementedError(f"the {self.name} plant has no rollout")

    def held_map(self, periods: int) -> HeldMap | None:
        """The exact affine map of ``periods`` control periods of held
        torque, for a linear time-invariant plant; None for another."""
        return None

    @abc.abstractmethod
    def linear_state(self) -> np.ndarray:
        """The current state as the state vector of the plant's linear model
        (:func:`mjsat.linearize.linearize`), a copy."""


@dataclasses.dataclass(frozen=True)
class HeldMap:
    """``periods`` control periods of a linear plant with the torque held:
    x' = phi x + torque τ + Σ_i (w_τ,i, w_q,i) · basis[2i : 2i + 2], with
    τ [N·m] held and the process noise (hub torque [N·m], beam load [N/m])
    of each period i; the outputs are rows of the state.

    Attributes:
        periods: Control periods spanned.
        phi: (s, s) state transition.
        torque: (s,) response to a held unit torque.
        basis: (2·periods, s) responses to each period's unit noise.
        outputs: (3, s) rows giving hub angle [rad], hub rate [rad/s] and
            tip deflection [m] from the state.
        length: Beam length L [m] (tip angle = θ + atan2(y(L), L)).
    """

    periods: int
    phi: np.ndarray
    torque: np.ndarray
    basis: np.ndarray
    outputs: np.ndarray
    length: float


def as_disturbance(disturbance, beam_load=None) -> Disturbance | None:
    """A step's load (:meth:`Plant.step`) as a :class:`Disturbance`, or None
    for none: a Disturbance as given, or its hub torque [N·m] with
    ``beam_load`` [N/m] beside it (scalars, or a batch's (B,) arrays)."""
    if beam_load is None and (disturbance is None or isinstance(disturbance, Disturbance)):
        return disturbance
    hub = 0.0 if disturbance is None else disturbance
    return Disturbance(hub, 0.0 if beam_load is None else beam_load)


def check_periods(periods: int) -> int:
    """``periods`` as an int >= 1, or a ParameterError naming it."""
    return check_integer("periods", periods, 1, "control periods")


def check_disturbances(disturbances: np.ndarray | None, periods: int) -> np.ndarray | None:
    """``disturbances`` as a finite (periods, 2) float array (None stays
    None), or a ParameterError naming its shape."""
    if disturbances is None:
        return None
    rows = np.asarray(disturbances, dtype=float)
    if rows.shape != (periods, 2):
        raise ParameterError(f"disturbances of shape {rows.shape} do not match ({periods}, 2)")
    if not np.all(np.isfinite(rows)):
        raise ParameterError("disturbances must be finite")
    return rows


def check_torques(torques: np.ndarray) -> np.ndarray:
    """``torques`` as a finite (K,) float array, or a ParameterError."""
    values = np.asarray(torques, dtype=float)
    if values.ndim != 1:
        raise ParameterError(f"torques of shape {values.shape} must be (K,)")
    if not np.all(np.isfinite(values)):
        raise ParameterError("torques must be finite")
    return values


def check_torque_limit(value: float | None) -> float | None:
    """``value`` as a float (None stays None), or a ParameterError naming
    ``torque_limit`` unless it is a finite number > 0 [N·m]."""
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating))
        or not math.isfinite(value)
        or not value > 0
    ):
        raise ParameterError(
            f"torque_limit={value!r} must be a finite number > 0 (N·m) or None (unlimited)"
        )
    return float(value)


def check_torque(torque: float) -> float:
    """``torque`` as a float, or a ParameterError if it is not finite."""
    value = float(torque)
    if not math.isfinite(value):
        raise ParameterError(f"torque={torque!r} must be finite")
    return value


def cantilever_shape(x: np.ndarray, L: float) -> np.ndarray:
    """Static tip-load cantilever shape x² (3L − x) / (2L³), 1 at the tip [-]."""
    return x**2 * (3.0 * L - x) / (2.0 * L**3)


def cantilever_slope(x: np.ndarray, L: float) -> np.ndarray:
    """Slope of :func:`cantilever_shape`, x (6L − 3x) / (2L³), in [1/m]."""
    return x * (6.0 * L - 3.0 * x) / (2.0 * L**3)


def check_points(n: int) -> int:
    """``n`` as an int >= 2, or a ParameterError."""
    return check_integer("beam point count n", n, 2)


def params_per_episode(params: Params | Sequence[Params], episodes: int | None) -> list[Params]:
    """One Params per episode: ``params`` repeated ``episodes`` times, or
    the sequence ``params`` itself (``episodes`` None or its length)."""
    if isinstance(params, Params):
        return [params] * check_integer("episodes", episodes)
    plist = list(params)
    if not plist or not all(isinstance(p, Params) for p in plist):
        raise ParameterError("params must be a Params or a non-empty sequence of Params")
    if episodes is not None and episodes != len(plist):
        raise ParameterError(f"episodes={episodes!r} does not match {len(plist)} Params")
    return plist


def per_episode(value, count: int, name: str, finite: bool = False) -> np.ndarray:
    """``value`` (scalar or (count,)) as a finite float array of shape (count,);
    ``finite``: the caller has checked it is finite already."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        arr = value  # a batch's torques or loads, every step: no conversion
    elif np.ndim(value) == 0:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (count,))
    else:
        arr = np.asarray(value, dtype=float)
    if arr.shape != (count,):
        raise ParameterError(f"{name} has shape {arr.shape}; expected ({count},) or a scalar")
    if not finite and not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
        raise ParameterError(f"{name} must be finite; episodes {bad} are not")
    return arr


def check_rows(episodes, count: int) -> np.ndarray:
    """The episode indices ``episodes`` as a flat int array, or a
    ParameterError unless each lies in [0, ``count``)."""
    rows = np.asarray(episodes, dtype=int).reshape(-1)
    if rows.size and (rows.min() < 0 or rows.max() >= count):
        raise ParameterError(f"episodes {rows.tolist()[:5]} must lie in [0, {count})")
    return rows
