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
from collections.abc import Callable

import numpy as np

from mjsat.errors import ParameterError
from mjsat.metrics import cost
from mjsat.plants.base import MEASUREMENT_FIELDS, Measurement, per_episode
from mjsat.plants.fe import FEPlant
from mjsat.spec import steps_for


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
    batch: FEPlant,
    policy: Callable[[Measurement, float], np.ndarray],
    duration: float,
    reference: float = 0.1,
    impulse: float = 0.0,
    disturbances: np.ndarray | None = None,
) -> BatchTrajectory:
    """:func:`mjsat.experiment.simulate` for a batched FE plant (already reset).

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
        tau = per_episode(policy(meas, reference), B, "policy torque")
        if k == 0 and impulse:
            tau = tau + impulse
        out["torque"][:, k] = tau
        if disturbances is None:
            meas = batch.step(tau)
        else:
            meas = batch.step(tau, disturbances[:, k, 0], disturbances[:, k, 1])
    return BatchTrajectory(time=time, reference=float(reference), **out)
