"""The MuJoCo plant: the generated model (mjsat.mjcf) behind the Plant interface.

One :meth:`MujocoPlant.step` is one control period: ``control_dt /
timestep`` physics steps of MuJoCo's explicit (semi-implicit) Euler
integrator with the torque held.  Semi-implicit Euler is stable for
ω·dt < 2 on every mode; the 20-link model's highest mode is ω_max = 347.5
rad/s (the half link at the tip), so the limit is 5.76 ms, 5.18 ms with the
safety factor ``mjmodes.STABILITY_MARGIN``.  The default
``mujoco_timestep="auto"`` takes the largest step dividing the control
period below that (and at most 0.005 s), :func:`mjsat.mjmodes.physics_timestep`:
0.005 s (10 sub-steps per 0.05 s) for the paper's parameters, 1.43 ms (35)
for EI 50, J 100, ρ 5, L 3, whose ω_max is 1246 rad/s.  An explicit step is
checked against the same limit (:func:`mjsat.mjmodes.check_stable`); the
flexcomp model (ω_max = 155.9 rad/s) allows up to 11.5 ms.  The plant's
``params`` carry the step used.  Energy of the free
20-link model from a 0.1 m tip deflection, sampled every 10 s over 600 s at
0.005 s, stays within 0.16 % (tests/test_mujoco_plant.py asserts < 1 %).

The pure helpers :func:`measurement` and :func:`beam_points` take any
(``MjModel``, ``MjData``) of a generated model, e.g. a dm_control Physics's,
so the suite reads the same quantities as the plant.

Many episodes at once go through ``mujoco.rollout`` (C, optionally on
several threads): :func:`rollout_mujoco` steps open-loop torque sequences
(from :func:`mujoco_initial_states`), bit for bit as the plant
(tests/test_batch.py); :class:`MujocoBatch` steps B episodes one control
period per call, for closed loops that choose each period's torques (the
batched Gymnasium environment, :mod:`mjsat.suite.gym_vector`).

Measurement choices (accuracy: tests/test_mujoco_plant.py, ``mjsat validate``):

- tip deflection: the ``tip`` site in the hub frame, its y coordinate [m];
- tip angle: θ + atan2(y, x) of the tip in the hub frame, so it does not wrap;
- root curvature: from the first elastic joint.  Links: the bending moment
  carried by ``hinge_1`` is (EI/ℓ)·φ₁, so y_xx ≈ φ₁/ℓ, the mean curvature
  over the first segment, i.e. the curvature at x = ℓ/2, not at 0; flexcomp:
  the first bending vertex sits at the root and carries 2EI/(ℓ+ε)·φ₁, so
  y_xx ≈ 2φ₁/(ℓ + ε).  The rate is the exact time derivative of the same
  expression, from qvel (φ̇₁/ℓ for links).  Accuracy in the 5 N·m impulse
  response (60 s, paper's parameters) against an FE reference with 160
  elements: links NRMSE 4.9 % with peaks 4.1 % low (the curvature falls off
  from x = 0 to ℓ/2), rate 14 %; the 20-element FE plant's own: 0.15 % and
  1.9 %.  Extrapolating from the first two hinges, (3φ₁ − φ₂)/(2ℓ), was
  worse (5.3 %, 17 %), so it is not used.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from mjsat import mjcf
from mjsat.errors import ParameterError, SimulationError, check_integer
from mjsat.mjcf import Layout
from mjsat.mjmodes import linear_modes, max_stable_timestep, raw
from mjsat.mjmodes import substeps as steps_per_period
from mjsat.modal import check_count
from mjsat.params import Params
from mjsat.plants.base import (
    Disturbance,
    Measurement,
    Plant,
    as_disturbance,
    cantilever_shape,
    cantilever_slope,
    check_points,
    check_rows,
    check_torque,
    params_per_episode,
    per_episode,
)

#: |qvel| above this [rad/s or m/s] counts as divergence (physical motions of
#: this system are below 10).
VELOCITY_LIMIT = 1e4

#: The installed MuJoCo's (major, minor); a pre-release such as "4.2rc1" parses too.
_RELEASE = tuple(int(n) for n in re.findall(r"\d+", mujoco.__version__)[:2])
#: Whether MuJoCo's ``mj_energyPos`` counts a 1D flex's bending energy: from
#: MuJoCo 4.2 it does (equal to :func:`flex_bending_energy` to 1e-17 J for the
#: flexcomp rod at a 0.1 m tip deflection); before, it counted none of it.
ENERGY_COUNTS_FLEX_BENDING = _RELEASE >= (4, 2)

#: MuJoCo warnings that mean the integration went bad.
_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_INERTIA,
)

#: The text of MuJoCo's latest warning, kept for the SimulationError instead
#: of being printed (MuJoCo's default handler prints it and writes
#: MUJOCO_LOG.TXT into the current folder).  A handler the user installed
#: before importing mjsat is left alone.
_last_warning: list[str] = []


def _keep_warning(text: str) -> None:
    _last_warning[:] = [" ".join(text.split())]


if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_keep_warning)


# ---------------------------------------------------------------- modes
def frequencies(params: Params, count: int = 4) -> np.ndarray:
    """The first ``count`` flexible natural frequencies [rad/s] of the MuJoCo
    model for ``params``, from its mass matrix and stiffness (no time-step
    check: the modes do not depend on it)."""

    check_count(count)
    omega = linear_modes(mjcf.build_spec(params).compile())
    check_count(count, omega.size)
    return omega[:count]


# ----------------------------------------------------------- geometry
def _hub_and_tip(data, layout: Layout) -> tuple[float, np.ndarray]:
    """(θ [rad], tip [m]): the hub angle and the tip site's (3,) position in
    the hub frame.  Assumes current kinematics."""
    hub = layout.hub_body
    R = data.xmat[hub].reshape(3, 3)
    tip = R.T @ (data.site_xpos[layout.tip_site] - data.xpos[hub])
    return float(data.qpos[layout.hub_qpos]), tip


def _root_curvature(model, data, params: Params, layout: Layout) -> tuple[float, float]:
    """(y_xx(0) [1/m], y_xxt(0) [1/(m·s)]) from the first elastic joint."""
    l = params.element_length
    if layout.links:
        adr, dof = layout.root
        phi = data.qpos[adr]
        rate = data.qvel[dof]
        return float(phi / l), float(rate / l)
    adr, dof, body = layout.root
    x = model.body_pos[body][0] + data.qpos[adr]
    y = model.body_pos[body][1] + data.qpos[adr + 1]
    vx, vy = data.qvel[dof], data.qvel[dof + 1]
    phi = math.atan2(y, x)
    rate = (x * vy - y * vx) / (x * x + y * y)
    scale = 2.0 / (l * (1.0 + mjcf.FLEX_ROOT_EDGE))
    return float(phi * scale), float(rate * scale)


def measurement(
    model, data, params: Params, time: float | None = None, layout: Layout | None = None
) -> Measurement:
    """The :class:`Measurement` of a generated model's state.

    Runs ``mj_kinematics`` first (idempotent), so stale positions after
    ``mj_step`` are never read.  ``time`` [s] defaults to ``data.time``;
    ``layout`` (the model's :class:`Layout`) saves the lookups by name.
    """
    model, data = raw(model), raw(data)
    layout = layout or Layout(model, params)
    mujoco.mj_kinematics(model, data)
    theta, tip = _hub_and_tip(data, layout)
    kappa, kappa_rate = _root_curvature(model, data, params, layout)
    return Measurement(
        time=float(data.time if time is None else time),
        hub_angle=theta,
        hub_rate=float(data.qvel[layout.hub_dof]),
        tip_deflection=float(tip[1]),
        tip_angle=theta + math.atan2(tip[1], tip[0]),
        root_curvature=kappa,
        root_curvature_rate=kappa_rate,
    )


def chain(
    model, data, params: Params, layout: Layout | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The appendage as a polyline: (s, P) with arc lengths s [m] of its
    nodes (root, elastic joints, tip) and their positions P (k, 3) [m] in
    the inertial frame.  Assumes current kinematics."""
    layout = layout or Layout(model, params)
    root = data.site_xpos[layout.root_site]
    tip = data.site_xpos[layout.tip_site]
    inner = (data.xanchor if layout.links else data.xpos)[layout.inner]
    return layout.arc, np.vstack([root, inner, tip])


def beam_points(
    model, data, params: Params, n: int = 21, layout: Layout | None = None
) -> np.ndarray:
    """(n, 3) inertial positions [m] of points equally spaced in arc length
    along the appendage, root first (linear along the model's polyline)."""
    n = check_points(n)
    model, data = raw(model), raw(data)
    layout = layout or Layout(model, params)
    mujoco.mj_kinematics(model, data)
    _, P = chain(model, data, params, layout)
    return layout.weights(n) @ P


# --------------------------------------------------------------- plant
class MujocoPlant(Plant):
    """The hub-beam system simulated by MuJoCo from the generated model.

    Args:
        params: The parameters (default: the paper's).
        torque_limit: The actuator's limit [N·m] (:class:`Plant`): the
            ``hub_torque`` motor's ctrlrange becomes ±limit, so MuJoCo
            clamps ``ctrl``; disturbances go through ``qfrc_applied`` and
            ``xfrc_applied``, beside the actuator.
    """

    name = "mujoco"

    def __init__(self, params: Params | None = None, torque_limit: float | None = None) -> None:
        params = params or Params()
        self.model, self.layout = mjcf.compiled(params)
        timestep = float(self.model.opt.timestep)
        self.nstep = steps_per_period(params.control_dt, timestep)
        # the parameters as simulated: "auto" replaced by the step it gave
        super().__init__(params.replace(mujoco_timestep=timestep), torque_limit)
        if self.torque_limit is not None:
            self.model.actuator_ctrllimited[0] = 1
            self.model.actuator_ctrlrange[0] = (-self.torque_limit, self.torque_limit)
        self.data = mujoco.MjData(self.model)
        self._bad_warnings = [int(w) for w in _BAD_WARNINGS]
        self._hub_dof, self._hub_qpos = self.layout.hub_dof, self.layout.hub_qpos
        #: (body ids, beam length [m] each carries) of a uniform beam load
        self.load_points = self.layout.load_points
        self.reset()

    # -- loads -----------------------------------------------------------
    def apply(self, torque: float, disturbance: Disturbance | None = None) -> None:
        """Set the hub torque [N·m] and the disturbance loads on ``data``
        without stepping (``step`` uses it; so does the dm_control suite,
        which steps the same ``data`` itself)."""
        self.data.ctrl[0] = torque
        if disturbance is None:
            self._loads_on(0.0, 0.0)
        else:
            self._loads_on(disturbance.hub_torque, disturbance.beam_load)

    def _loads_on(self, hub_torque: float, beam_load: float) -> None:
        """The disturbance loads on ``data``: ``hub_torque`` [N·m] on the hub
        joint and a uniform ``beam_load`` [N/m]."""
        d = self.data
        d.qfrc_applied[:] = 0.0
        d.xfrc_applied[:] = 0.0
        d.qfrc_applied[self._hub_dof] = hub_torque
        if beam_load:
            # Perpendicular to the undeformed beam in the hub frame, at the
            # start of the control period, held over it (at each body's CoM).
            theta = d.qpos[self._hub_qpos]
            ids, lengths = self.load_points
            d.xfrc_applied[ids, 0] = -math.sin(theta) * beam_load * lengths
            d.xfrc_applied[ids, 1] = math.cos(theta) * beam_load * lengths

    def _hold(self, torque: float, periods: int, rows: np.ndarray | None) -> None:
        """:meth:`Plant.hold` with the same physics steps as that many
        :meth:`step` calls, but without building a Measurement per period:
        one ``mj_step`` call for all of them without disturbances, one per
        period otherwise.  The divergence checks run once, at the end."""
        self.data.ctrl[0] = torque
        if rows is None:
            self._loads_on(0.0, 0.0)
            mujoco.mj_step(self.model, self.data, self.nstep * periods)
        else:
            for hub_torque, beam_load in rows:
                self._loads_on(hub_torque, beam_load)
                mujoco.mj_step(self.model, self.data, self.nstep)
        self._k += periods
        self._check()

    def hub_and_tip(self) -> tuple[float, float, float]:
        mujoco.mj_kinematics(self.model, self.data)
        theta, tip = _hub_and_tip(self.data, self.layout)
        return theta, float(self.data.qvel[self._hub_dof]), theta + math.atan2(tip[1], tip[0])

    def _rollout(self, tau: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
        """:meth:`Plant.rollout`: without noise through ``mujoco.rollout``
        (:func:`rollout_mujoco`), with noise one :meth:`hold` per period (the
        beam load's direction follows the hub); the same physics steps as
        :meth:`step`, bit for bit."""
        m, d, k = self.model, self.data, self._k
        start, saved = (np.empty(mujoco.mj_stateSize(m, kind)) for kind in (_STATE, _SAVED))
        mujoco.mj_getState(m, d, start, _STATE)
        mujoco.mj_getState(m, d, saved, _SAVED)
        out = np.empty((tau.size, 3))
        try:
            if rows is None:
                for i, x in enumerate(rollout_mujoco(m, start[None], tau[None], self.nstep)[0]):
                    mujoco.mj_setState(m, d, x, _STATE)
                    out[i] = self.hub_and_tip()
            else:
                for i in range(tau.size):
                    self.hold(tau[i], 1, rows[i : i + 1])
                    out[i] = self.hub_and_tip()
        finally:
            mujoco.mj_setState(m, d, saved, _SAVED)
            mujoco.mj_forward(m, d)
            self._k = k
        return out

    def linear_state(self) -> np.ndarray:
        """MuJoCo's state tangent at the rest pose, (δqpos, qvel, act)."""
        m, d = self.model, self.data
        dq = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, dq, 1.0, m.qpos0, d.qpos)
        return np.concatenate([dq, d.qvel, d.act])

    # -- state -----------------------------------------------------------
    def _start(self, hub_angle, hub_rate, tip_deflection, tip_rate) -> None:
        m, d, p = self.model, self.data, self.params
        mujoco.mj_resetData(m, d)
        _last_warning.clear()
        hub = m.joint("hub")
        d.qpos[m.jnt_qposadr[hub.id]] = hub_angle
        d.qvel[m.jnt_dofadr[hub.id]] = hub_rate
        if p.mujoco_model == "links":
            self._bend_links(tip_deflection, tip_rate)
        else:
            self._bend_flex(tip_deflection, tip_rate)
        mujoco.mj_forward(m, d)

    def _bend_links(self, delta: float, rate: float) -> None:
        """Hinge angles putting each link along the cantilever curve's
        tangent at its midpoint, scaled so the tip deflection is ``delta``."""
        m, d, p, l = self.model, self.data, self.params, self.params.element_length
        starts = (np.arange(1, p.segments + 1) - 0.5) * l
        lengths = np.diff(np.concatenate([starts, [p.L]]))
        mids = starts + lengths / 2.0
        slope = cantilever_slope(mids, p.L)
        scale = delta / (lengths @ slope)
        for _ in range(3):  # fixed point: the tip's y equals delta
            alpha = np.arctan(scale * slope)
            tip = lengths @ np.sin(alpha)
            if tip != 0.0:
                scale *= delta / tip
        alpha = np.arctan(scale * slope)
        # d alpha/d scale, and d tip/d scale, for a tip moving at ``rate``
        dalpha = slope * np.cos(alpha) ** 2
        alpha_rate = rate * dalpha / (lengths @ (np.cos(alpha) * dalpha))
        phi = np.diff(np.concatenate([[0.0], alpha]))
        phi_rate = np.diff(np.concatenate([[0.0], alpha_rate]))
        for j in range(p.segments):
            joint = m.joint(f"hinge_{j + 1}").id
            d.qpos[m.jnt_qposadr[joint]] = phi[j]
            d.qvel[m.jnt_dofadr[joint]] = phi_rate[j]

    def _bend_flex(self, delta: float, rate: float) -> None:
        """Point positions on the cantilever curve with edge lengths kept."""
        m, d, p, l = self.model, self.data, self.params, self.params.element_length
        x0 = l * np.arange(0, p.segments + 1)
        y = delta * cantilever_shape(x0, p.L)
        v = rate * cantilever_shape(x0, p.L)
        dy, dv = np.diff(y), np.diff(v)
        dx = np.sqrt(np.clip(l**2 - dy**2, 1e-12 * l**2, None))
        x = np.concatenate([[0.0], np.cumsum(dx)])
        vx = np.concatenate([[0.0], np.cumsum(-dy * dv / dx)])
        for i in range(2, p.segments + 2):
            body = m.body(f"{mjcf.FLEX_NAME}_{i}").id
            adr = m.jnt_qposadr[m.body_jntadr[body]]
            dof = m.jnt_dofadr[m.body_jntadr[body]]
            d.qpos[adr] = x[i - 1] - x0[i - 1]
            d.qpos[adr + 1] = y[i - 1]
            d.qvel[dof] = vx[i - 1]
            d.qvel[dof + 1] = v[i - 1]

    def step(self, torque: float, disturbance: Disturbance | None = None) -> Measurement:
        self.apply(check_torque(torque), disturbance)
        mujoco.mj_step(self.model, self.data, self.nstep)
        self._k += 1
        self._check()
        return self.measure()

    def _check(self) -> None:
        """SimulationError if the state is non-finite or exploding, or MuJoCo
        warned about its integration."""
        d = self.data
        # The common case in one pass: NaN fails the comparison, an infinite
        # or NaN qpos makes its sum non-finite.
        if (
            np.abs(d.qvel).max() <= VELOCITY_LIMIT
            and math.isfinite(d.qpos.sum())
            and not d.warning.number[self._bad_warnings].any()
        ):
            return
        problem = None
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            problem = "the state is not finite"
        elif np.max(np.abs(d.qvel)) > VELOCITY_LIMIT:
            problem = f"|qvel| reached {np.max(np.abs(d.qvel)):.3g} (> {VELOCITY_LIMIT:g})"
        else:
            for w in _BAD_WARNINGS:
                if d.warning[w].number > 0:
                    problem = f"MuJoCo warned {w.name}"
                    break
        if problem is not None and _last_warning:
            problem += f" (MuJoCo: {_last_warning.pop()})"
        if problem is None:
            return
        p = self.params
        raise SimulationError(
            f"MuJoCo plant diverged by t={self.time:.3f} s: {problem}; either the "
            f"closed loop is unstable (check the controller's torque) or the physics "
            f"time step {self.model.opt.timestep:g} s is too large for "
            f"segments={p.segments} (explicit Euler needs < "
            f"{max_stable_timestep(self.model):.3g} s; reduce mujoco_timestep)"
        )

    # -- outputs ---------------------------------------------------------
    @property
    def time(self) -> float:
        return self._k * self.params.control_dt

    def measure(self) -> Measurement:
        return measurement(self.model, self.data, self.params, self.time, self.layout)

    def beam_points(self, n: int = 21) -> np.ndarray:
        return beam_points(self.model, self.data, self.params, n, self.layout)

    def energy(self) -> float:
        """Kinetic ½ q̇ᵀM(q)q̇ plus elastic energy [J]: MuJoCo's
        ``mj_energyVel`` and ``mj_energyPos`` (joint springs); for the
        flexcomp rod, whose bending MuJoCo before 4.2 does not count there
        (:data:`ENERGY_COUNTS_FLEX_BENDING`), :func:`flex_bending_energy`."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        energy = float(d.energy[0] + d.energy[1])
        if self.params.mujoco_model == "flexcomp" and not ENERGY_COUNTS_FLEX_BENDING:
            energy += flex_bending_energy(m, d)
        return energy


def flex_bending_energy(model, data) -> float:
    """Bending energy [J] of the 1D flex rods, Σ k |κb|² over the bending
    records of ``mjModel.flex_bending`` (MuJoCo's discrete elastic rod with
    a straight reference: k = EI/(ℓ₀ + ℓ₁), |κb| = 2 tan(φ/2) for the
    turning angle φ).  Needs current ``flexvert_xpos``."""
    model, data = raw(model), raw(data)
    total = 0.0
    for f in range(model.nflex):
        if model.flex_dim[f] != 1:
            continue
        adr = model.flex_bendingadr[f]
        count = int(model.flex_bending[adr])
        records = model.flex_bending[adr + 1 : adr + 1 + 10 * count].reshape(count, 10)
        base = model.flex_vertadr[f]
        P = data.flexvert_xpos
        a, b, c = (base + records[:, i].astype(int) for i in range(3))
        e0, e1 = P[b] - P[a], P[c] - P[b]
        n0, n1 = np.linalg.norm(e0, axis=1), np.linalg.norm(e1, axis=1)
        cross = np.linalg.norm(np.cross(e0, e1), axis=1)
        kb = 2.0 * cross / (n0 * n1 + np.sum(e0 * e1, axis=1))
        total += float(np.sum(records[:, 4] * kb**2))
    return total


# ------------------------------------------------------------- batches
#: Control periods per ``mujoco.rollout`` call of :func:`rollout_mujoco`:
#: bounds the memory of the per-physics-step state output (B × chunk·substeps
#: × nstate doubles).
ROLLOUT_CHUNK = 100
#: The state a batch keeps per episode, and what a rollout holds per step.
_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: What :meth:`MujocoPlant.rollout` restores: the state, its loads and the
#: solver's warm start.
_SAVED = mujoco.mjtState.mjSTATE_INTEGRATION
_CONTROL = (
    mujoco.mjtState.mjSTATE_CTRL
    | mujoco.mjtState.mjSTATE_QFRC_APPLIED
    | mujoco.mjtState.mjSTATE_XFRC_APPLIED
)
#: A period's inputs without the beam load, and with the torque alone.
_CTRL_HUB = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
#: Jobs per rollout thread in :class:`MujocoBatch`'s calls: enough for a
#: thread that another process delays to leave rows to the others, few
#: enough that the pool's per-job locking and wake-ups stay small (64 rows
#: on 2 threads: 8 rows a job, 5–8 % faster than rollout's default of 3).
_JOBS_PER_THREAD = 4


def mujoco_initial_states(
    params: Params | Sequence[Params], episodes: int | None = None, **reset
) -> tuple[list, np.ndarray]:
    """(models, (B, nstate) initial states) for :func:`rollout_mujoco`: each
    episode's model (``mjcf.build_model``) and its full physics state after
    :meth:`MujocoPlant.reset` (``**reset``: the same keyword arguments,
    scalars shared by all episodes)."""
    plist = params_per_episode(params, episodes)
    plants: dict[Params, MujocoPlant] = {}
    models, states = [], []
    for p in plist:
        if p not in plants:
            plants[p] = MujocoPlant(p)
        plant = plants[p]
        plant.reset(**reset)
        state = np.empty(mujoco.mj_stateSize(plant.model, _STATE))
        mujoco.mj_getState(plant.model, plant.data, state, _STATE)
        models.append(plant.model)
        states.append(state)
    return models, np.array(states)


def _check_rollout(models, X0: np.ndarray, torques: np.ndarray, substeps: int) -> None:
    """ParameterErrors for inputs :func:`rollout_mujoco` cannot run."""
    if torques.ndim != 2 or X0.ndim != 2 or X0.shape[0] != torques.shape[0]:
        raise ParameterError(
            f"torques {torques.shape} must be (B, K) and initial_states "
            f"{X0.shape} (B, nstate) with the same B"
        )
    if not np.all(np.isfinite(torques)):
        raise ParameterError("torques must be finite")
    check_integer("substeps", substeps)
    single = not isinstance(models, (list, tuple))
    steps_used = {float(m.opt.timestep) for m in ([models] if single else models)}
    if len(steps_used) > 1:
        # one substeps count for all episodes: different steps would give
        # different control periods
        listed = ", ".join(f"{t:g}" for t in sorted(steps_used))
        raise ParameterError(
            f"the models' physics time steps differ ({listed} s); "
            "give the episodes one explicit mujoco_timestep"
        )


def rollout_mujoco(
    models,
    initial_states: np.ndarray,
    torques: np.ndarray,
    substeps: int,
    threads: int = 1,
    chunk: int = ROLLOUT_CHUNK,
) -> np.ndarray:
    """Open-loop MuJoCo episodes through ``mujoco.rollout``.

    Args:
        models: One MjModel for all episodes or one per episode (one size
            signature).
        initial_states: (B, nstate) full physics states
            (``mjSTATE_FULLPHYSICS``), e.g. from :func:`mujoco_initial_states`.
        torques: (B, K) hub torque [N·m] per episode and control period,
            held over its ``substeps`` physics steps.
        substeps: Physics steps per control period (control_dt / timestep,
            ``mjsat.mjcf.substeps``); all models must share one time step.
        threads: Worker threads of the rollout pool (0 or 1: the caller's).
        chunk: Control periods per rollout call (bounds memory).

    Returns:
        (B, K, nstate) states at the end of every control period.
    """
    torques = np.asarray(torques, dtype=float)
    X0 = np.asarray(initial_states, dtype=float)
    _check_rollout(models, X0, torques, substeps)
    B, K = torques.shape
    single = not isinstance(models, (list, tuple))
    first = models if single else models[0]
    ndata = max(1, int(threads))
    datas = [mujoco.MjData(first) for _ in range(ndata)]
    out = np.empty((B, K, X0.shape[1]))
    chunk = max(1, int(chunk))
    buffer = np.empty((B, min(chunk, K) * substeps, X0.shape[1]))
    state = X0
    with rollout.Rollout(nthread=ndata if ndata > 1 else 0) as pool:
        for k0 in range(0, K, chunk):
            k1 = min(K, k0 + chunk)
            steps = (k1 - k0) * substeps
            control = np.ascontiguousarray(
                np.repeat(torques[:, k0:k1], substeps, axis=1)[:, :, None]
            )
            buf = buffer if steps == buffer.shape[1] else np.empty((B, steps, X0.shape[1]))
            pool.rollout(models if single else list(models), datas, state, control, state=buf)
            out[:, k0:k1] = buf[:, substeps - 1 :: substeps]
            state = np.ascontiguousarray(buf[:, -1])
    if not np.all(np.isfinite(out)):
        raise SimulationError("a MuJoCo rollout produced a non-finite state")
    return out


def _root_curvatures(
    model, qpos: np.ndarray, qvel: np.ndarray, params: Params, layout: Layout
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_root_curvature` of B states at once: (y_xx(0) [1/m],
    y_xxt(0) [1/(m·s)]) from the rows of ``qpos`` (B, nq) and ``qvel`` (B, nv)."""
    l = params.element_length
    if layout.links:
        adr, dof = layout.root
        return qpos[:, adr] / l, qvel[:, dof] / l
    adr, dof, body = layout.root
    x = model.body_pos[body][0] + qpos[:, adr]
    y = model.body_pos[body][1] + qpos[:, adr + 1]
    vx, vy = qvel[:, dof], qvel[:, dof + 1]
    scale = 2.0 / (l * (1.0 + mjcf.FLEX_ROOT_EDGE))
    return np.arctan2(y, x) * scale, (x * vy - y * vx) / (x * x + y * y) * scale


def planar_chain(model, layout: Layout) -> tuple[np.ndarray, np.ndarray] | None:
    """The ``tip`` site of a links model as a planar chain in the hub frame:
    (qpos addresses (n,) of the hinges from the root out, offsets (n + 1, 2)
    [m], each body's origin in its parent's frame then the site's in the
    last body's), so that the tip is Σ_j R(α_j) o_j with α_0 = 0 and α_j
    the sum of the first j hinge angles.  None unless every body from the
    hub to the site has one hinge about z at its origin, an unrotated frame
    and no z offset (then :func:`measurement`'s kinematics is needed)."""
    model = raw(model)
    if not layout.links:
        return None
    site = layout.tip_site
    frames, adrs = [model.site_pos[site]], []
    body = int(model.site_bodyid[site])
    while body != layout.hub_body:
        joint = int(model.body_jntadr[body])
        if (
            body == 0
            or model.body_jntnum[body] != 1
            or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE
            or not np.array_equal(model.jnt_axis[joint], [0.0, 0.0, 1.0])
            or model.jnt_pos[joint].any()
            or not np.array_equal(model.body_quat[body], [1.0, 0.0, 0.0, 0.0])
        ):
            return None
        frames.append(model.body_pos[body])
        adrs.append(int(model.jnt_qposadr[joint]))
        body = int(model.body_parentid[body])
    offsets = np.array(frames[::-1])
    if offsets[:, 2].any():
        return None
    return np.array(adrs[::-1]), offsets[:, :2].copy()


def planar_tips(qpos: np.ndarray, chain: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(B, 2) tip positions [m] in the hub frame of the B rows of ``qpos``
    (B, nq), from a :func:`planar_chain`."""
    adrs, offsets = chain
    angles = np.zeros((qpos.shape[0], adrs.size + 1))
    np.cumsum(qpos[:, adrs], axis=1, out=angles[:, 1:])
    c, s = np.cos(angles), np.sin(angles)
    x, y = offsets[:, 0], offsets[:, 1]
    return np.stack([c @ x - s @ y, s @ x + c @ y], axis=1)


def default_threads(episodes: int) -> int:
    """Rollout threads for ``episodes`` episodes: one per core, at most one
    per episode."""
    return max(1, min(os.cpu_count() or 1, episodes))


class MujocoBatch(Plant):
    """B MuJoCo plants of one :class:`Params`, stepped together: one
    ``mujoco.rollout`` call per control period (``nstep`` physics steps
    with the torque and disturbances held) on a persistent thread pool.

    Each episode is a full physics state (``mjSTATE_FULLPHYSICS``) row; the
    physics steps are those of :meth:`MujocoPlant.step` (the same
    ``mj_step`` calls, bit for bit), the measurement that of :func:`measurement`
    to rounding (~1e-16 m of the tip): the same formulas on (B,) arrays, the
    tip in the hub frame from the hinge angles (:func:`planar_chain`) or,
    for other models, one ``mj_kinematics`` per episode.  A period sends
    ``mujoco.rollout`` only the inputs that are not zero (the torque, the
    hub load, the beam load) and splits the batch into a few jobs per
    thread.  The interface is a batched
    :class:`mjsat.plants.fe.FEPlant`'s: :meth:`reset_episodes`, :meth:`step`,
    :meth:`measure`, :meth:`beam_points`.

    It is a batched :class:`Plant` (``batched``), so :func:`mjsat.loop.drive`
    and :func:`mjsat.experiment.simulate` step it as they step one plant.

    Args:
        params: The parameters of every episode.
        episodes: Number of episodes B.
        threads: Rollout threads (default :func:`default_threads`; 1 runs
            on the caller's thread).
        torque_limit: The actuator's limit [N·m], as :class:`MujocoPlant`'s.
    """

    name = "mujoco"
    batched = True
    params: Any

    def __init__(
        self,
        params: Params,
        episodes: int,
        threads: int | None = None,
        torque_limit: float | None = None,
    ) -> None:
        (params,) = set(params_per_episode(params, episodes))
        self._plant = MujocoPlant(params, torque_limit)
        super().__init__(self._plant.params, torque_limit)
        self.params = (self._plant.params,) * episodes
        self.episodes = len(self.params)
        threads = default_threads(self.episodes) if threads is None else threads
        check_integer("threads", threads)
        m = self._plant.model
        self._models = [m] * self.episodes
        self._datas = [mujoco.MjData(m) for _ in range(int(threads))]
        self._scratch = mujoco.MjData(m)  # the measurement's kinematics
        self._pool: rollout.Rollout | None = rollout.Rollout(nthread=threads if threads > 1 else 0)
        self._layout = self._plant.layout
        self._nstep = self._plant.nstep
        self._qpos = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        self._qvel = self._qpos + m.nq
        self._hub_force = m.nu + self._layout.hub_dof  # qfrc_applied's hub entry
        ids, self._load_lengths = self._plant.load_points
        self._load_x = m.nu + m.nv + 6 * ids  # xfrc_applied's force x entries
        nstate = mujoco.mj_stateSize(m, _STATE)
        # One control array per spec: a period without a beam load (or without
        # any load) sends only what is not zero; rollout zeroes the rest.
        self._controls = {
            spec: np.zeros((self.episodes, self._nstep, mujoco.mj_stateSize(m, spec)))
            for spec in (_CTRL, _CTRL_HUB, _CONTROL)
        }
        self._chunk = max(1, self.episodes // (_JOBS_PER_THREAD * int(threads)))
        self._chain = planar_chain(m, self._layout)
        self._out = np.empty((self.episodes, self._nstep, nstate))
        self._X = np.empty((self.episodes, nstate))
        self._k = 0
        self.reset_episodes(np.arange(self.episodes))

    def close(self) -> None:
        """Stop the rollout threads."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def reset_episodes(
        self, episodes, hub_angle=0.0, hub_rate=0.0, tip_deflection=0.0, tip_rate=0.0
    ) -> None:
        """Restart the episodes ``episodes`` (m indices) from the states of
        :meth:`MujocoPlant.reset` (scalars or (m,) arrays, same units)."""
        rows = check_rows(episodes, self.episodes)
        state = [
            np.broadcast_to(np.asarray(v, dtype=float), rows.shape)
            for v in (hub_angle, hub_rate, tip_deflection, tip_rate)
        ]
        plant = self._plant
        for j, i in enumerate(rows):
            plant.reset(*(float(v[j]) for v in state))
            mujoco.mj_getState(plant.model, plant.data, self._X[i], _STATE)

    def _start(self, hub_angle, hub_rate, tip_deflection, tip_rate) -> None:
        """Every episode from the same state (:meth:`reset_episodes`)."""
        self.reset_episodes(np.arange(self.episodes), hub_angle, hub_rate, tip_deflection, tip_rate)

    @property
    def state(self) -> np.ndarray:
        """A copy of the (B, nstate) full physics states."""
        return self._X.copy()

    @property
    def time(self) -> float:
        """Time of the current state [s] (counted from the construction)."""
        return self._k * self.control_dt

    @property
    def control_dt(self) -> float:
        """The control period [s] of every episode."""
        return self._plant.params.control_dt

    def step(self, torque, disturbance=None, beam_load=None) -> Measurement:
        """Advance every episode one control period, as
        :meth:`MujocoPlant.step` with ``Disturbance(hub_torque, beam_load)``.

        Args:
            torque: Control torque [N·m], scalar or (B,).
            disturbance: A :class:`Disturbance` of scalar or (B,) fields, or
                its hub torque [N·m], scalar or (B,).
            beam_load: Uniform transverse load [N/m], scalar or (B,), when
                ``disturbance`` is a hub torque.
        """
        if self._pool is None:
            raise SimulationError("MujocoBatch.step after close()")
        torques = per_episode(torque, self.episodes, "torque")
        spec, c = self._controls_for(torques, as_disturbance(disturbance, beam_load))
        self._pool.rollout(
            self._models, self._datas, self._X, c, control_spec=spec, state=self._out,
            skip_checks=True, nstep=self._nstep, chunk_size=self._chunk,
        )  # fmt: skip
        X = self._out[:, -1]
        bad = ~np.isfinite(X[:, self._qvel - 1])
        if bad.any():
            raise SimulationError(
                f"batched MuJoCo state is not finite at t={self.time + self.control_dt:.3f} s "
                f"in episodes {np.flatnonzero(bad)[:5].tolist()}"
            )
        self._X[:] = X
        self._k += 1
        return self.measure()

    def _controls_for(self, torque: np.ndarray, dist: Disturbance | None) -> tuple[int, np.ndarray]:
        """(control spec, (B, nstep, ncontrol) controls) of a period: the
        torques [N·m] and the loads of ``dist`` held over it.  The loads of a
        step without them are zero, not the last step's: rollout zeroes the
        inputs a spec leaves out, so zero loads are not sent."""
        B = self.episodes
        hub = None if dist is None else per_episode(dist.hub_torque, B, "hub_torque")
        load = None if dist is None else per_episode(dist.beam_load, B, "beam_load")
        spec = _CONTROL if load is not None and load.any() else _CTRL_HUB
        if spec == _CTRL_HUB and (hub is None or not hub.any()):
            spec = _CTRL
        c = self._controls[spec]
        c[:, :, 0] = torque[:, None]
        if hub is not None and spec != _CTRL:
            c[:, :, self._hub_force] = hub[:, None]
        if load is not None and spec == _CONTROL:
            # perpendicular to the undeformed beam at the period's start
            theta = self._X[:, self._qpos + self._layout.hub_qpos]
            c[:, :, self._load_x] = (-np.sin(theta) * load)[:, None, None] * self._load_lengths
            c[:, :, self._load_x + 1] = (np.cos(theta) * load)[:, None, None] * self._load_lengths
        return spec, c

    def _kinematics(self, i: int) -> mujoco.MjData:
        """The scratch MjData at episode ``i``'s positions, kinematics done."""
        d = self._scratch
        d.qpos[:] = self._X[i, self._qpos : self._qvel]
        mujoco.mj_kinematics(self._plant.model, d)
        return d

    def measure(self) -> Measurement:
        """The current measurements (:func:`measurement`), each field a (B,)
        array (time a float)."""
        lay = self._layout
        qpos = self._X[:, self._qpos : self._qvel]
        tip = self._tips(qpos) if self._chain is None else planar_tips(qpos, self._chain)
        qvel = self._X[:, self._qvel : self._qvel + self._plant.model.nv]
        kappa, kappa_rate = _root_curvatures(self._plant.model, qpos, qvel, self._plant.params, lay)
        theta = qpos[:, lay.hub_qpos].copy()
        # Measurement's fields are annotated as one plant's floats; a batch's
        # hold (B,) arrays.
        signals: dict[str, Any] = {
            "hub_angle": theta,
            "hub_rate": qvel[:, lay.hub_dof].copy(),
            "tip_deflection": tip[:, 1],
            "tip_angle": theta + np.arctan2(tip[:, 1], tip[:, 0]),
            "root_curvature": kappa,
            "root_curvature_rate": kappa_rate,
        }
        return Measurement(time=self.time, **signals)

    def _tips(self, qpos: np.ndarray) -> np.ndarray:
        """(B, 3) tip positions [m] in the hub frame from MuJoCo's kinematics
        of each row of ``qpos`` (B, nq), for models that are no planar chain."""
        B, lay, m, d = self.episodes, self._layout, self._plant.model, self._scratch
        tips, hubs, R = np.empty((B, 3)), np.empty((B, 3)), np.empty((B, 9))
        # The per-episode loop is the measurement's Python cost: bind once.
        q, kinematics = d.qpos, mujoco.mj_kinematics
        site, body, frame = d.site_xpos[lay.tip_site], d.xpos[lay.hub_body], d.xmat[lay.hub_body]
        for i in range(B):
            q[:] = qpos[i]
            kinematics(m, d)
            tips[i], hubs[i], R[i] = site, body, frame
        # R.T @ (tip - hub): the tip in the hub frame
        return np.einsum("bji,bj->bi", R.reshape(B, 3, 3), tips - hubs)

    def energy(self) -> Any:
        """(B,) energies [J] of the episodes (:meth:`MujocoPlant.energy`)."""
        plant, out = self._plant, np.empty(self.episodes)
        for i in range(self.episodes):
            mujoco.mj_setState(plant.model, plant.data, self._X[i], _STATE)
            out[i] = plant.energy()
        return out

    def linear_state(self) -> np.ndarray:
        raise self._batch_error("linear_state")

    def beam_points(self, n: int = 21) -> np.ndarray:
        """(B, n, 3) inertial positions [m] along each appendage, root first
        (:func:`beam_points` of every episode)."""
        n = check_points(n)
        out = np.empty((self.episodes, n, 3))
        m, p = self._plant.model, self._plant.params
        for i in range(self.episodes):
            _, P = chain(m, self._kinematics(i), p, self._layout)
            out[i] = self._layout.weights(n) @ P
        return out
