"""Linearized modes of a compiled MuJoCo model and the physics step they allow.

Both MuJoCo models integrate with semi-implicit Euler, which is stable on a
mode of natural frequency ω [rad/s] for ω·dt < 2.  The model's stiffest mode
ω_max therefore bounds the step; :func:`max_stable_timestep` keeps the
margin :data:`STABILITY_MARGIN` below 2/ω_max.  It is the one definition of
the limit: :func:`physics_timestep` checks an explicit step against it
and derives the ``"auto"`` step from it (:func:`auto_substeps`).

The flexcomp model's inextensible edges are soft equality constraints; the
modes here are those of the constrained motion (edges eliminated), and its
measured limit is that one: at the paper's parameters 2/ω_max = 12.83 ms,
the free rod's energy stays within 1 % at 12.8 ms and grows 10⁴-fold at
13.1 ms; for EI 50, J 100, ρ 5, L 3, 2/ω_max = 3.58 ms, stable at 3.5 ms,
growing at 3.6 ms (tests/test_timestep.py checks ±3 %).  Above its limit the
rod's blow-up saturates below the plant's velocity check, so the step check
is what guards it.

This module imports neither ``mjsat.mjcf`` nor ``mjsat.plants.mujoco``;
both import it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import scipy.linalg

from mjsat.errors import ParameterError
from mjsat.params import AUTO, Params

#: Safety factor on the explicit-Euler stability limit ω_max·dt < 2 [-].
STABILITY_MARGIN = 0.9
#: Largest step [s] ``mujoco_timestep="auto"`` picks: 0.005 s, the step every
#: published number was computed with.  Only stability needs a smaller step;
#: without this ceiling softer plants would get coarser steps (the
#: uncertainty scenario's plant, ρ and J doubled: 0.00714 s; the flexcomp
#: rod: 0.01 s), stable but moving those numbers.
MAX_AUTO_TIMESTEP = 0.005


def raw(obj):
    """The raw mujoco object behind a dm_control wrapper (or ``obj``)."""
    return getattr(obj, "ptr", obj)


def linear_matrices(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices (M, K) at the straight reference pose,
    reduced to the motions the equality constraints allow (inextensible
    flexcomp edges).  K = −∂qfrc_passive/∂qpos by central differences
    (exact for the links model's joint springs)."""
    model = raw(model)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    K = np.zeros((model.nv, model.nv))
    h = 1e-7
    for i in range(model.nv):
        forces = []
        for sign in (1.0, -1.0):
            data.qpos[:] = model.qpos0
            data.qpos[i] += sign * h
            mujoco.mj_forward(model, data)
            forces.append(data.qfrc_passive.copy())
        K[:, i] = -(forces[0] - forces[1]) / (2.0 * h)
    K = 0.5 * (K + K.T)
    G = _equality_jacobian(model)
    if G.shape[0]:
        Z = scipy.linalg.null_space(G, rcond=1e-9)
        M, K = Z.T @ M @ Z, Z.T @ K @ Z
    return M, K


def _equality_jacobian(model: mujoco.MjModel) -> np.ndarray:
    """Rows of the equality constraints' Jacobian at qpos0 (dense)."""
    if model.neq == 0:
        return np.zeros((0, model.nv))
    saved = model.opt.jacobian
    model.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    try:
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        J = data.efc_J.reshape(data.nefc, model.nv)
        rows = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        return J[rows].copy()
    finally:
        model.opt.jacobian = saved


def linear_modes(model: mujoco.MjModel) -> np.ndarray:
    """All flexible natural frequencies [rad/s] of ``model``, ascending,
    the rigid mode (ω = 0) excluded."""
    M, K = linear_matrices(model)
    omega2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(omega2[1:], 0.0, None))


def max_stable_timestep(model: mujoco.MjModel) -> float:
    """Largest explicit-Euler time step [s] for ``model``: STABILITY_MARGIN ·
    2/ω_max, with ω_max [rad/s] the highest linearized natural frequency."""
    omega = linear_modes(model)
    return STABILITY_MARGIN * 2.0 / float(omega[-1])


def auto_substeps(control_dt: float, limit: float) -> int:
    """Fewest physics steps n >= 1 per control period ``control_dt`` [s]
    whose step control_dt/n [s] is at most ``limit`` [s] (e.g.
    :func:`max_stable_timestep`) and at most :data:`MAX_AUTO_TIMESTEP`."""
    bound = min(float(limit), MAX_AUTO_TIMESTEP)
    n = max(1, math.ceil(control_dt / bound))
    # ceil of a rounded quotient can be one off either way
    while n > 1 and control_dt / (n - 1) <= bound:
        n -= 1
    while control_dt / n > bound:
        n += 1
    return n


def physics_timestep(model: mujoco.MjModel, params: Params) -> float:
    """The physics step [s] of ``params`` on its compiled ``model``.

    ``"auto"``: control_dt / n for the fewest whole n that keeps the step at
    most :func:`max_stable_timestep` of ``model`` and at most
    :data:`MAX_AUTO_TIMESTEP` (:func:`auto_substeps`).  A number: itself,
    after :func:`substeps` and :func:`check_stable` (ParameterErrors).
    """
    if params.mujoco_timestep == AUTO:
        limit = max_stable_timestep(model)
        return params.control_dt / auto_substeps(params.control_dt, limit)
    substeps(params.control_dt, float(params.mujoco_timestep))
    check_stable(model, params, float(params.mujoco_timestep))
    return float(params.mujoco_timestep)


def substeps(control_dt: float, timestep: float) -> int:
    """Physics steps per control period, ``control_dt`` / ``timestep`` [s],
    or a ParameterError unless that is a whole number >= 1."""
    ratio = control_dt / float(timestep)
    steps = int(round(ratio))
    if steps < 1 or abs(ratio - steps) > 1e-9 * ratio:
        raise ParameterError(
            f"mujoco_timestep={timestep!r} must divide "
            f"control_dt={control_dt!r} into a whole number of steps"
        )
    return steps


def check_stable(model: mujoco.MjModel, params: Params, timestep: float) -> None:
    """ParameterError unless ``timestep`` [s] is at most
    :func:`max_stable_timestep` of ``model`` (built from ``params``, which
    the message names)."""
    limit = max_stable_timestep(model)
    if timestep > limit:
        raise ParameterError(
            f"mujoco_timestep={timestep!r} is too large for the "
            f"stiffest mode of the {params.mujoco_model} model with "
            f"segments={params.segments} (explicit Euler needs < {limit:.3g} s); "
            f"use a smaller mujoco_timestep, 'auto', or fewer segments"
        )
