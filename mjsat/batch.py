"""Many FE episodes at once, as matrix products.

The FE plant is linear and its torque is held over each control period,
so one period is the affine map x' = Φ x + τ c_τ + w c_w
(:meth:`mjsat.plants.fe.FEPlant.period_map`).  B episodes with the same
parameters (e.g. noise seeds) are B columns of one state matrix and a period
is one matrix-matrix product X Φᵀ, which amortizes Python's per-step cost
over all episodes.  Episodes with different parameters (same ``segments``
and ``fe_substeps``, so the same state size) use a stacked Φ of shape
(B, 3n, 3n) and one batched ``np.matmul``.  A policy sees a
:class:`~mjsat.plants.base.Measurement` whose fields are (B,) arrays; any
controller built from arithmetic only (PD, the Lyapunov law with
``curvature="sensor"``) works unchanged.

MuJoCo episodes are batched by the MuJoCo plant itself, through
``mujoco.rollout`` (:func:`mjsat.plants.mujoco.rollout_mujoco`,
:class:`mjsat.plants.mujoco.MujocoBatch`).

The product reproduces the one-at-a-time loop to rounding (~1e-12;
tests/test_batch.py).

Speed (benchmarks/README.md): the FE product is dense, so the gain over the
loop is bounded by the matrix product's cost, about 0.7 µs per episode and
period for 20 elements (5.8× the loop at B = 1000).  On a shared machine set
the variables of :data:`mjsat.threads.BLAS_THREAD_VARIABLES` to 1: a second
BLAS thread made the B = 100 product 12× slower there.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mjsat.errors import ParameterError, SimulationError
from mjsat.metrics import cost
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS, Measurement, check_points, params_per_episode
from mjsat.plants.fe import FEPlant
from mjsat.spec import steps_for


def _per_episode(value, count: int, name: str) -> np.ndarray:
    """``value`` (scalar or (count,)) as a finite float array of shape (count,)."""
    arr = (
        np.broadcast_to(np.asarray(value, dtype=float), (count,))
        if np.ndim(value) == 0
        else np.asarray(value, dtype=float)
    )
    if arr.shape != (count,):
        raise ParameterError(f"{name} has shape {arr.shape}; expected ({count},) or a scalar")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr))[:5].tolist()
        raise ParameterError(f"{name} must be finite; episodes {bad} are not")
    return arr


# ===================================================================== FE
class FEBatch:
    """B FE plants stepped together.

    Args:
        params: One :class:`Params` (with ``episodes``) or one per episode.
            All must share ``segments`` (the state size); ``control_dt``
            must also agree (one time grid).
        episodes: Number of episodes when ``params`` is a single Params.
    """

    def __init__(self, params: Params | Sequence[Params], episodes: int | None = None) -> None:
        plist = params_per_episode(params, episodes)
        for field in ("segments", "control_dt"):
            values = {getattr(p, field) for p in plist}
            if len(values) > 1:
                raise ParameterError(
                    f"batched FE episodes must share {field}; got {sorted(values)}"
                )
        self.params = tuple(plist)
        self.episodes = len(plist)
        self.control_dt = plist[0].control_dt
        # One FE plant per distinct parameter set: its map and its reset.
        self._plants: dict[Params, FEPlant] = {}
        for p in plist:
            if p not in self._plants:
                self._plants[p] = FEPlant(p)
        self.shared = len(self._plants) == 1
        maps = {p: plant.period_map() for p, plant in self._plants.items()}
        if self.shared:
            phi, c_tau, c_w = maps[plist[0]]
            self._phi_t = np.ascontiguousarray(phi.T)  # X Φᵀ: rows are episodes
            self._c_tau, self._c_w = c_tau, c_w
        else:
            self._phi = np.stack([maps[p][0] for p in plist])
            self._c_tau = np.stack([maps[p][1] for p in plist])
            self._c_w = np.stack([maps[p][2] for p in plist])
        first = self._plants[plist[0]]
        self._n = first.model.size
        self._hub, self._tip = first.model.hub_index, first.model.tip_index
        self._hub_rate = first.model.hub_rate_index
        self._root = first.model.root_curvature_row
        self._length = np.array([p.L for p in plist])
        self.reset()

    # -- state -----------------------------------------------------------
    def reset(self, hub_angle=0.0, hub_rate=0.0, tip_deflection=0.0, tip_rate=0.0) -> Measurement:
        """Restart every episode (scalars or (B,) arrays, as FEPlant.reset)."""
        self._X = self._initial_states(
            np.arange(self.episodes), hub_angle, hub_rate, tip_deflection, tip_rate
        )
        self._k = 0
        return self.measure()

    def reset_episodes(
        self, episodes, hub_angle=0.0, hub_rate=0.0, tip_deflection=0.0, tip_rate=0.0
    ) -> None:
        """Restart only the episodes ``episodes`` (m indices) from the
        given states (scalars or (m,) arrays, as FEPlant.reset); the others
        go on.  :attr:`time` keeps counting from the last :meth:`reset`: a
        caller that restarts episodes at different times counts their steps."""
        rows = np.asarray(episodes, dtype=int).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.episodes):
            raise ParameterError(f"episodes {rows.tolist()[:5]} must lie in [0, {self.episodes})")
        self._X[rows] = self._initial_states(rows, hub_angle, hub_rate, tip_deflection, tip_rate)

    def _initial_states(self, rows: np.ndarray, *state) -> np.ndarray:
        """(m, 3n) FEPlant.reset states of the episodes ``rows``."""
        args = [
            _per_episode(v, rows.size, name)
            for v, name in zip(
                state, ("hub_angle", "hub_rate", "tip_deflection", "tip_rate"), strict=True
            )
        ]
        X = np.empty((rows.size, 3 * self._n))
        for j, i in enumerate(rows):
            plant = self._plants[self.params[i]]
            plant.reset(*(float(a[j]) for a in args))
            X[j] = plant.state
        return X

    @property
    def state(self) -> np.ndarray:
        """A copy of the (B, 3n) states, one row per episode (FEPlant.state)."""
        return self._X.copy()

    @property
    def time(self) -> float:
        """Time of the current state [s]."""
        return self._k * self.control_dt

    def step(self, torque, hub_torque=None, beam_load=None) -> Measurement:
        """Advance every episode one control period.

        Args:
            torque: Control torque [N·m], scalar or (B,).
            hub_torque: Disturbance torque on the hub [N·m], scalar or (B,).
            beam_load: Uniform transverse load [N/m], scalar or (B,).
        """
        B = self.episodes
        tau = _per_episode(torque, B, "torque")
        if hub_torque is not None:
            tau = tau + _per_episode(hub_torque, B, "hub_torque")
        if self.shared:
            X = self._X @ self._phi_t
            if beam_load is not None:
                X += _per_episode(beam_load, B, "beam_load")[:, None] * self._c_w
            X += tau[:, None] * self._c_tau
        else:
            X = np.matmul(self._phi, self._X[:, :, None])[:, :, 0]
            if beam_load is not None:
                X += _per_episode(beam_load, B, "beam_load")[:, None] * self._c_w
            X += tau[:, None] * self._c_tau
        bad = ~np.isfinite(X[:, self._hub])
        if bad.any():
            raise SimulationError(
                f"batched FE state is not finite at t={self.time + self.control_dt:.3f} s "
                f"in episodes {np.flatnonzero(bad)[:5].tolist()}"
            )
        self._X = X
        self._k += 1
        return self.measure()

    def beam_points(self, n: int = 21) -> np.ndarray:
        """(B, n, 3) inertial positions [m] along each appendage, root
        first (FEPlant.beam_points for every episode)."""
        n = check_points(n)
        out = np.empty((self.episodes, n, 3))
        for p, plant in self._plants.items():
            rows = [i for i, q in enumerate(self.params) if q == p]
            xs = np.linspace(0.0, p.L, n)
            y = self._X[rows, : self._n] @ plant.model.interpolation(xs).T
            theta = self._X[rows, self._hub][:, None]
            c, s = np.cos(theta), np.sin(theta)
            out[rows] = np.stack([xs * c - y * s, xs * s + y * c, np.zeros_like(y)], axis=2)
        return out

    def measure(self) -> Measurement:
        """The current measurements, each field a (B,) array (time a float)."""
        X, n = self._X, self._n
        theta, tip = X[:, self._hub], X[:, self._tip]
        r0, r1 = self._root[0], self._root[1]
        # Measurement's fields are annotated as one plant's floats; a batch's
        # hold (B,) arrays.
        signals: dict[str, Any] = {
            "hub_angle": theta.copy(),
            "hub_rate": X[:, self._hub_rate].copy(),
            "tip_deflection": tip.copy(),
            "tip_angle": theta + np.arctan2(tip, self._length),
            "root_curvature": r0 * X[:, 0] + r1 * X[:, 1],
            "root_curvature_rate": r0 * X[:, n] + r1 * X[:, n + 1],
        }
        return Measurement(time=self.time, **signals)


@dataclasses.dataclass(frozen=True)
class BatchTrajectory:
    """Closed-loop results of B episodes on the control grid.

    Attributes:
        time: (K,) times [s]; every other array is (B, K), rows = episodes,
            with the fields of :class:`Measurement` and the torque [N·m]
            applied by the policy (impulse included, disturbances not).
    """

    time: np.ndarray
    hub_angle: np.ndarray
    hub_rate: np.ndarray
    tip_deflection: np.ndarray
    tip_angle: np.ndarray
    root_curvature: np.ndarray
    root_curvature_rate: np.ndarray
    torque: np.ndarray
    reference: float

    def cost(self) -> np.ndarray:
        """The paper's cost per episode (mjsat.metrics.cost), shape (B,)."""
        return np.asarray(cost(self))


_FIELDS = tuple(name for name in MEASUREMENT_FIELDS if name != "time")


def simulate_fe(
    batch: FEBatch,
    policy: Callable[[Measurement, float], np.ndarray],
    duration: float,
    reference: float = 0.1,
    impulse: float = 0.0,
    disturbances: np.ndarray | None = None,
) -> BatchTrajectory:
    """:func:`mjsat.experiment.simulate` for B episodes at once (already reset).

    Args:
        policy: ``policy(measurement, reference) -> torques`` with (B,)
            array fields in and a scalar or (B,) array out [N·m], e.g. a
            :class:`mjsat.control.pd.PD`.
        disturbances: Optional (B, K, 2) process noise (hub torque [N·m],
            uniform beam load [N/m]) per episode and control step.
    """
    for name, value in (("reference", reference), ("impulse", impulse)):
        if not math.isfinite(value):
            raise ParameterError(f"{name}={value!r} must be finite")
    B, K = batch.episodes, steps_for(duration, batch.control_dt)
    if disturbances is not None and np.shape(disturbances) != (B, K, 2):
        raise ParameterError(
            f"disturbances of shape {np.shape(disturbances)} do not match ({B}, {K}, 2)"
        )
    out = {name: np.empty((B, K)) for name in _FIELDS + ("torque",)}
    time = np.empty(K)
    meas = batch.measure()
    for k in range(K):
        time[k] = meas.time
        for name in _FIELDS:
            out[name][:, k] = getattr(meas, name)
        tau = _per_episode(policy(meas, reference), B, "policy torque")
        if k == 0 and impulse:
            tau = tau + impulse
        out["torque"][:, k] = tau
        if disturbances is None:
            meas = batch.step(tau)
        else:
            meas = batch.step(tau, disturbances[:, k, 0], disturbances[:, k, 1])
    return BatchTrajectory(time=time, reference=float(reference), **out)
