"""Linear models of the plants, for model-based control (MPC, LQR, H∞).

:func:`linearize` gives the discrete-time model of one control period
dt = ``params.control_dt`` about rest (every coordinate and rate zero)::

    x_{k+1} = A x_k + B τ_k,        y_k = C x_k + D τ_k   (D = 0)

with τ_k the hub torque [N·m] held over period k (zero-order hold) and y_k
the plant's :class:`~mjsat.plants.base.Measurement` after k periods, in the
order of :data:`OUTPUTS`: hub_angle [rad], hub_rate [rad/s], tip_deflection
[m], tip_angle [rad], root_curvature [1/m], root_curvature_rate [1/(m·s)].
The tip angle is linearized about rest, θ + y(L)/L (the plants' θ +
atan2(y(L), L) differs by about (y(L)/L)³/3).  The dynamics do not depend on
the hub angle θ, so the model holds at any θ; only the elastic deflection
must stay small.

The state x, by plant (names and units in ``LinearModel.states`` and
``LinearModel.state_units``; :func:`state_of` reads it from a plant):

- ``fe``: the state the FE plant steps, x = (q, q_t, q_tt), 3n entries with
  n = 2·segments + 1 (123 for 20 elements): q = (w_1, w'_1, …, w_N, w'_N, θ)
  are the nodal deflections [m] and slopes [-] at x = iℓ in the hub frame and
  the hub angle [rad]; then their rates and accelerations.  The acceleration
  is a state of the generalized-α integrator (α_m ≠ 0).  (A, B) are the
  plant's own map (``FEPlant.period_map``), so the model is the plant, to
  round-off.  :func:`fe_continuous` gives the continuous (M, C, K, b).
- ``mujoco``: MuJoCo's state tangent at the rest pose, x = (δqpos, qvel),
  2·nv entries: the hub angle [rad] and the appendage's joints (``links``:
  the hinge angles φ_j [rad] at (j − ½)ℓ; ``flexcomp``: each point's x and y
  displacement [m]), then their rates.  (A, B) come from
  ``mujoco.mjd_transitionFD`` (central differences) for one physics step,
  composed over the control_dt / mujoco_timestep steps of a period with the
  torque held; C from central differences of the plant's measurement
  function (:func:`mjsat.plants.mujoco.measurement`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np
import scipy.linalg

from mjsat import mjcf
from mjsat.errors import ParameterError, check_choice
from mjsat.modal import check_count
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS, Plant
from mjsat.plants.fe import FEModel, FEPlant, step_map
from mjsat.plants.mujoco import measurement

#: The plants that can be linearized.
PLANTS = ("fe", "mujoco")
#: The outputs y, in order: the Measurement's signals without time.
OUTPUTS = tuple(name for name in MEASUREMENT_FIELDS if name != "time")
#: Units of :data:`OUTPUTS`.
OUTPUT_UNITS = ("rad", "rad/s", "m", "rad", "1/m", "1/(m·s)")
#: An oscillatory eigenvalue pair with a damping ratio below this [-] is a
#: flexible mode.  The FE plant's numerical damping reaches ζ = 0.025 on its
#: highest modes at rho_inf = 0.9 (0 at 1); the damped pairs above the limit
#: are the soft equality constraints of the flexcomp rod (ζ = 0.18 and 0.49
#: at the paper's parameters).
FLEXIBLE_DAMPING = 0.1
#: Step of the central differences on the MuJoCo model [rad, m, rad/s, m/s].
FD_STEP = 1e-6
#: |λ − 1| below this counts as an eigenvalue at 1 (the rigid rotation) [-].
UNIT_EIGENVALUE_TOL = 1e-6


@dataclasses.dataclass(frozen=True, eq=False)
class LinearModel:
    """A plant's discrete linear model over one control period (module doc).

    Attributes:
        plant: ``fe`` or ``mujoco``.
        params: The parameters it was built from.
        A: State transition over one control period, (nx, nx).
        B: Response to the hub torque [N·m] held over the period, (nx, 1).
        C: Outputs from the state, (6, nx).
        D: Direct feedthrough, (6, 1), zero (the measurement after a
            period does not depend on the next period's torque).
        dt: Control period in [s].
        states: Names of the state entries.
        state_units: Their units.
        outputs: Names of the outputs, :data:`OUTPUTS`.
        output_units: Their units, :data:`OUTPUT_UNITS`.
        substep_A: Transition of one integrator step (dt / substeps), whose
            eigenvalues give the modes unaliased: A = substep_A ** substeps.
        substeps: Integrator steps per control period.
    """

    plant: str
    params: Params
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    states: tuple[str, ...]
    state_units: tuple[str, ...]
    substep_A: np.ndarray
    substeps: int
    outputs: tuple[str, ...] = OUTPUTS
    output_units: tuple[str, ...] = OUTPUT_UNITS

    def __post_init__(self) -> None:
        for name in ("A", "B", "C", "D", "substep_A"):
            value = np.array(getattr(self, name), dtype=float)
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def size(self) -> int:
        """Number of states nx."""
        return self.A.shape[0]

    def simulate(self, torques: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Outputs y_0 … y_K, shape (K + 1, 6), for the K torques [N·m]
        from the state ``x0`` (default: rest); row k matches the plant's
        measurement after k steps (the reset's for k = 0)."""
        u = np.asarray(torques, dtype=float).reshape(-1)
        x = np.zeros(self.size) if x0 is None else np.asarray(x0, dtype=float)
        if x.shape != (self.size,):
            raise ParameterError(f"x0 of shape {x.shape} must have shape ({self.size},)")
        b = self.B[:, 0]
        ys = [self.C @ x]
        for tau in u:
            x = self.A @ x + tau * b
            ys.append(self.C @ x)
        return np.array(ys)

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """(ω [rad/s], ζ [-]) of every oscillatory eigenvalue pair, by
        ascending ω: s = log(λ)/h for the eigenvalues λ of one integrator
        step h = dt / substeps, ω = |s|, ζ = −Re(s)/|s| (the rigid
        rotation's eigenvalues at 1 left out).  One step resolves
        every mode both integrators keep stable, so nothing is aliased (the
        period map A aliases modes above π/dt = 62.8 rad/s at 0.05 s)."""
        lam = np.linalg.eigvals(self.substep_A)
        lam = lam[(lam.imag > 0.0) & (np.abs(lam - 1.0) >= UNIT_EIGENVALUE_TOL)]
        s = np.log(lam) / (self.dt / self.substeps)
        omega = np.abs(s)
        order = np.argsort(omega)
        return omega[order], -s.real[order] / omega[order]

    def frequencies(self, count: int | None = None) -> np.ndarray:
        """Flexible natural frequencies [rad/s] of the discrete model, those
        of :meth:`modes` with ζ < :data:`FLEXIBLE_DAMPING` (the ``count``
        lowest, or all)."""

        omega, zeta = self.modes()
        omega = omega[zeta < FLEXIBLE_DAMPING]
        if count is None:
            return omega
        check_count(count, omega.size)
        return omega[:count]

    def unit_eigenvalues(self) -> int:
        """How many eigenvalues of A lie at 1 (within
        :data:`UNIT_EIGENVALUE_TOL`): 2 for the rigid rotation (θ, θ_t)."""
        lam = np.linalg.eigvals(self.A)
        return int(np.sum(np.abs(lam - 1.0) < UNIT_EIGENVALUE_TOL))

    def to_dict(self) -> dict[str, Any]:
        """The model as plain JSON-serializable data (matrices as nested lists)."""
        return {
            "plant": self.plant,
            "params": self.params.to_dict(),
            "dt": self.dt,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "states": list(self.states),
            "state_units": list(self.state_units),
            "outputs": list(self.outputs),
            "output_units": list(self.output_units),
        }

    def to_control(self):
        """The model as a python-control discrete ``StateSpace``,
        ``control.ss(A, B, C, D, dt)`` with named signals (python-control is
        not an mjsat dependency: ``pip install control``)."""
        try:
            import control
        except ImportError:
            raise ImportError(
                "LinearModel.to_control needs python-control, which mjsat "
                "does not install: pip install control"
            ) from None
        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            self.dt,
            inputs=["hub_torque"],
            outputs=list(self.outputs),
            states=list(self.states),
        )


@dataclasses.dataclass(frozen=True, eq=False)
class SecondOrderModel:
    """The continuous FE model M q_tt + C q_t + K q = b τ, y = Cq q + Cv q_t.

    Attributes:
        M: Mass matrix, (n, n), in SI units (kg, kg·m, kg·m²).
        C: Damping matrix, (n, n): zero (the FE model is undamped; the
            plant's only damping is the integrator's, set by rho_inf).
        K: Stiffness matrix, (n, n) (zero hub row and column).
        b: Generalized force of a unit hub torque [1], (n,).
        Cq: Outputs from the coordinates, (6, n).
        Cv: Outputs from the rates, (6, n).
        coordinates: Names of q: w_i [m], slope_i [-], theta [rad].
        outputs: Names of the outputs, :data:`OUTPUTS`.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    b: np.ndarray
    Cq: np.ndarray
    Cv: np.ndarray
    coordinates: tuple[str, ...]
    outputs: tuple[str, ...] = OUTPUTS

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous (A, B, C, D) for the state (q, q_t) and input τ [N·m]."""
        n = self.M.shape[0]
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:] = -scipy.linalg.solve(self.M, np.hstack([self.K, self.C]), assume_a="pos")
        B = np.concatenate([np.zeros(n), scipy.linalg.solve(self.M, self.b, assume_a="pos")])
        return A, B[:, None], np.hstack([self.Cq, self.Cv]), np.zeros((len(self.outputs), 1))


def linearize(plant: str, params: Params | None = None) -> LinearModel:
    """The linear model of ``plant`` (``fe`` or ``mujoco``) for ``params``
    (default the paper's), over one control period (module doc)."""
    check_choice("plant", plant, PLANTS)
    params = params or Params()
    return _linearize_fe(params) if plant == "fe" else _linearize_mujoco(params)


def fe_continuous(params: Params | None = None) -> SecondOrderModel:
    """The FE plant's continuous model (M, C, K, b) and its output matrices,
    for users who discretize it themselves."""
    model = FEModel.build(params or Params())
    n, L = model.size, model.params.L
    hub, tip = model.hub_index, model.tip_index
    Cq, Cv = np.zeros((len(OUTPUTS), n)), np.zeros((len(OUTPUTS), n))
    rows = {name: i for i, name in enumerate(OUTPUTS)}
    Cq[rows["hub_angle"], hub] = 1.0
    Cv[rows["hub_rate"], hub] = 1.0
    Cq[rows["tip_deflection"], tip] = 1.0
    Cq[rows["tip_angle"], hub] = 1.0
    Cq[rows["tip_angle"], tip] = 1.0 / L
    Cq[rows["root_curvature"]] = model.root_curvature_row
    Cv[rows["root_curvature_rate"]] = model.root_curvature_row
    coordinates = tuple(
        f"{kind}_{i}" for i in range(1, model.params.segments + 1) for kind in ("w", "slope")
    ) + ("theta",)
    return SecondOrderModel(
        model.mass, np.zeros((n, n)), model.stiffness, model.hub_input(), Cq, Cv, coordinates
    )


def _linearize_fe(params: Params) -> LinearModel:
    plant = FEPlant(params)
    phi, torque_column, _ = plant.period_map()
    second = fe_continuous(params)
    sub_A, _ = step_map(plant.model, params.control_dt / params.fe_substeps, params.rho_inf)
    units = tuple("m" if c.startswith("w") else "-" for c in second.coordinates[:-1])
    rate_units = tuple("m/s" if u == "m" else "1/s" for u in units)
    acc_units = tuple("m/s²" if u == "m" else "1/s²" for u in units)
    names = second.coordinates
    return LinearModel(
        plant="fe",
        params=params,
        A=phi,
        B=torque_column[:, None],
        C=np.hstack([second.Cq, second.Cv, np.zeros_like(second.Cq)]),
        D=np.zeros((len(OUTPUTS), 1)),
        dt=params.control_dt,
        states=names + tuple(f"{c}_t" for c in names) + tuple(f"{c}_tt" for c in names),
        state_units=units + ("rad",) + rate_units + ("rad/s",) + acc_units + ("rad/s²",),
        substep_A=sub_A,
        substeps=params.fe_substeps,
    )


def _linearize_mujoco(params: Params) -> LinearModel:
    model = mjcf.build_model(params)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    nx = 2 * model.nv + model.na
    A1, B1 = np.zeros((nx, nx)), np.zeros((nx, model.nu))
    mujoco.mjd_transitionFD(model, data, FD_STEP, True, A1, B1, None, None)
    steps = mjcf.substeps(params)
    A, B = np.eye(nx), np.zeros((nx, model.nu))
    for _ in range(steps):
        A, B = A1 @ A, A1 @ B + B1
    names, units = _mujoco_dofs(model)
    C = np.zeros((len(OUTPUTS), nx))
    C[:, : 2 * model.nv] = _mujoco_outputs(model, params)
    return LinearModel(
        plant="mujoco",
        params=params,
        A=A,
        B=B,
        C=C,
        D=np.zeros((len(OUTPUTS), model.nu)),
        dt=params.control_dt,
        states=names + tuple(f"{n}_t" for n in names) + tuple(f"act_{i}" for i in range(model.na)),
        state_units=units + tuple(f"{u}/s" for u in units) + ("-",) * model.na,
        substep_A=A1,
        substeps=steps,
    )


def _mujoco_dofs(model: mujoco.MjModel) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names and units of the degrees of freedom: the joint's name, or for
    flexcomp's unnamed slide joints the body's name and the axis."""
    names, units = [], []
    for j in range(model.njnt):
        name = model.joint(j).name
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            names.append(name)
            units.append("rad")
        elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            axis = "xyz"[int(np.argmax(np.abs(model.jnt_axis[j])))]
            names.append(name or f"{model.body(model.jnt_bodyid[j]).name}_{axis}")
            units.append("m")
        else:  # the generated models have hinges and slides only
            raise ParameterError(f"joint {name!r} of type {model.jnt_type[j]} is not supported")
    return tuple(names), tuple(units)


def _mujoco_outputs(model: mujoco.MjModel, params: Params) -> np.ndarray:
    """C: central differences of the measurement about rest, per state."""
    data = mujoco.MjData(model)
    nv = model.nv
    C = np.zeros((len(OUTPUTS), 2 * nv))
    for i in range(2 * nv):
        values = []
        for sign in (1.0, -1.0):
            dx = np.zeros(2 * nv)
            dx[i] = sign * FD_STEP
            data.qpos[:] = model.qpos0
            mujoco.mj_integratePos(model, data.qpos, dx[:nv], 1.0)
            data.qvel[:] = dx[nv:]
            m = measurement(model, data, params)
            values.append(np.array([getattr(m, name) for name in OUTPUTS]))
        C[:, i] = (values[0] - values[1]) / (2.0 * FD_STEP)
    return C


def state_of(plant: Plant) -> np.ndarray:
    """The current state of ``plant`` as the state vector of its
    :class:`LinearModel` (a copy; :meth:`~mjsat.plants.base.Plant.linear_state`)."""
    return plant.linear_state()


def modal_model(params: Params | None = None, k: int = 2) -> LinearModel:
    """The FE model reduced to its rigid mode and first ``k`` flexible
    modes (a modal truncation), over one control period.

    From :func:`fe_continuous`'s M q_tt + K q = b τ the mass-normalized
    modes Φ (K Φ = M Φ Ω², Φᵀ M Φ = I; the rigid mode, a pure hub rotation,
    has ω = 0) give η_tt = −Ω² η + Φᵀ b τ for q = Φ η.  Keeping the first
    k + 1 columns, the state is x = (η_0 … η_k, η_0,t … η_k,t) and (A, B)
    are the exact zero-order-hold discretization over control_dt
    (``scipy.linalg.expm``), C = [Cq Φ, Cv Φ].  It is not the FE plant's own
    step (a generalized-α integrator, whose numerical damping and period
    error are small on the low modes): on the modes it keeps it differs
    from :func:`linearize`'s ``fe`` model by those, and it omits the higher
    modes entirely (their excitation is the spillover a design on it meets).
    """
    params = params or Params()
    second = fe_continuous(params)
    n = second.M.shape[0]
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < n - 1:
        raise ParameterError(f"modal model k={k!r} must be an integer in [0, {n - 2}] (modes)")
    k = int(k)
    omega2, phi = scipy.linalg.eigh(second.K, second.M, subset_by_index=[0, k])
    omega2[0] = 0.0  # the rigid rotation: K's hub row and column are zero
    m = k + 1
    Ac = np.zeros((2 * m, 2 * m))
    Ac[:m, m:] = np.eye(m)
    Ac[m:, :m] = -np.diag(omega2)
    Bc = np.concatenate([np.zeros(m), phi.T @ second.b])
    augmented = np.zeros((2 * m + 1, 2 * m + 1))
    augmented[: 2 * m, : 2 * m], augmented[: 2 * m, -1] = Ac, Bc
    zoh = scipy.linalg.expm(augmented * params.control_dt)
    names = ("rigid",) + tuple(f"mode_{i}" for i in range(1, m))
    return LinearModel(
        plant="fe",
        params=params,
        A=zoh[: 2 * m, : 2 * m],
        B=zoh[: 2 * m, -1:],
        C=np.hstack([second.Cq @ phi, second.Cv @ phi]),
        D=np.zeros((len(OUTPUTS), 1)),
        dt=params.control_dt,
        states=names + tuple(f"{c}_t" for c in names),
        state_units=("modal",) * m + ("modal/s",) * m,  # mass-normalized coordinates
        substep_A=zoh[: 2 * m, : 2 * m],
        substeps=1,
    )
