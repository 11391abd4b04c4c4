"""LQG: a steady-state Kalman filter on measured outputs and LQR with the
paper's weights, designed on the assumed plant's reduced model.

Model: the assumed FE model reduced to the rigid mode and the first ``modes``
flexible modes (:func:`mjsat.linearize.modal_model`), x_{k+1} = A x_k + B τ_k
over one control period.  Tracking: x_r is the rest state whose tip angle
is r (the rigid mode alone; it is an equilibrium at zero torque), and the
LQR minimizes Σ Q (y_tip − r)² + R τ² over the error e = x − x_r with
Q_x = Q c_tipᵀ c_tip: P = DARE(A, B, Q_x, R) (``scipy.linalg.solve_discrete_are``),
τ = −K e with K = (R + BᵀPB)⁻¹ BᵀPA, clipped to the actuator limit the
controller is told.

Observer (current-estimate form): at step k, with the measured outputs y_k
(``outputs``: by default hub angle, hub rate and tip deflection),
x̂_{k|k−1} = A x̂_{k−1} + B τ_{k−1}, x̂_k = x̂_{k|k−1} + L (y_k − C x̂_{k|k−1}),
L = Σ Cᵀ (C Σ Cᵀ + V)⁻¹ with Σ = DARE(Aᵀ, Cᵀ, W, V): W = σ_w² B Bᵀ + σ_m² I
(an unmeasured hub torque of std ``process_noise`` [N·m], and the model's
error, ``model_noise`` on every state) and V = diag(σ²) of the sensor_noise scenario's sensors
(:data:`mjsat.scenarios.SENSOR_NOISE`).  The loop's eigenvalues are those
of A − BK and of (I − LC)A (separation), all inside the unit circle.

Spillover: the plant has every mode, the design only ``modes`` of them; the
unmodelled modes feed the estimate through the measured outputs.
"""

from __future__ import annotations

import dataclasses
import operator
from typing import ClassVar

import numpy as np
import scipy.linalg

from mjsat.control.base import Controller
from mjsat.control.protocol import Context, controller_factory
from mjsat.errors import ParameterError, check_number, choice_error
from mjsat.linearize import OUTPUTS, LinearModel
from mjsat.plants.base import Measurement, check_torque_limit
from mjsat.scenarios import SENSOR_NOISE

#: Flexible modes of the design model by default: measured in docs/BASELINES.md
#: (cost and settling of the nominal FE and MuJoCo runs against k).
MODES = 2
#: The outputs the Kalman filter uses by default (the tip angle is their sum
#: θ + y(L)/L; the root curvature is left out: the higher modes dominate it).
OUTPUTS_DEFAULT = ("hub_angle", "hub_rate", "tip_deflection")


@dataclasses.dataclass(frozen=True)
class DesignConfig:
    """The fields of an LQG design, LQG's and MPC's (module docstring).

    Attributes:
        modes: Flexible modes of the design model (besides the rigid one).
        q: Weight on the tip-angle error [1/rad²] (the paper's 1000).
        r: Weight on the torque [1/(N·m)²] (the paper's 0.25e-3).
        outputs: Measured outputs of the Kalman filter (names of
            :data:`mjsat.linearize.OUTPUTS`).
        process_noise: Std of the hub-torque disturbance of the Kalman
            design [N·m] (> 0).
        model_noise: Std of a white disturbance on every state of the
            design model per control period (its mass-normalized modal
            units, > 0): the model's error, which keeps the filter
            correcting the flexible modes' estimates (without it the second
            mode's estimate decays at ζ ≈ 0.02).
        oracle: Design on the TRUE plant's parameters instead of the
            assumed ones (what knowing the plant is worth).
    """

    modes: int = MODES
    q: float = 1000.0
    r: float = 0.25e-3
    outputs: tuple[str, ...] = OUTPUTS_DEFAULT
    process_noise: float = 0.05
    model_noise: float = 1e-4
    oracle: bool = False


def _check_weights(owner: str, config: DesignConfig) -> None:
    """ParameterError unless ``config``'s design fields are valid; the weights are made
    floats and ``outputs`` a tuple (named ``owner`` in the messages)."""
    for name in ("q", "r", "process_noise", "model_noise"):
        value = check_number(f"{owner} {name}", getattr(config, name), positive=True)
        object.__setattr__(config, name, value)
    modes = config.modes
    if isinstance(modes, bool) or not isinstance(modes, int) or not 0 <= modes <= 20:
        raise ParameterError(f"{owner} modes={modes!r} must be an integer in [0, 20]")
    outputs = tuple(config.outputs)
    if not outputs:
        raise ParameterError(f"{owner} outputs=[] must name at least one output")
    for name in outputs:
        if name not in OUTPUTS:
            raise choice_error(f"{owner} output", name, OUTPUTS)
    object.__setattr__(config, "outputs", outputs)


@dataclasses.dataclass(frozen=True)
class LQGConfig(DesignConfig):
    """The LQG design (module docstring); its fields are :class:`DesignConfig`'s."""

    KIND: ClassVar[str] = "lqg config"

    def __post_init__(self) -> None:
        _check_weights("LQG", self)


@dataclasses.dataclass(frozen=True, eq=False)
class Design:
    """The gains of an LQG design on ``model``.

    Attributes:
        model: The design model.
        K: LQR gain (1, nx) on the error e = x − r x_unit.
        P: The LQR's DARE solution (nx, nx).
        L: Kalman gain (nx, ny) on the measured outputs.
        Sigma: The filter's DARE solution (prior covariance) (nx, nx).
        C: Measured-output rows of the model (ny, nx).
        x_unit: The rest state of unit tip angle (nx,).
        outputs: The measured outputs' names.
        Qx: The LQR's state weight Q c_tipᵀ c_tip.
        r: The torque weight R.
        q: The tip-angle weight Q.
        tip: The tip-angle row c_tip of the model (nx,).
    """

    model: LinearModel
    K: np.ndarray
    P: np.ndarray
    L: np.ndarray
    Sigma: np.ndarray
    C: np.ndarray
    x_unit: np.ndarray
    outputs: tuple[str, ...]
    Qx: np.ndarray
    r: float
    q: float
    tip: np.ndarray


def design(model: LinearModel, config: DesignConfig) -> Design:
    """The LQR and Kalman gains of ``config`` (an LQGConfig or MPCConfig)
    on ``model`` (module docstring)."""
    A, B = model.A, model.B
    tip = model.C[OUTPUTS.index("tip_angle")][None, :]
    Qx = config.q * tip.T @ tip
    R = np.array([[config.r]])
    P = scipy.linalg.solve_discrete_are(A, B, Qx, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    rows = [OUTPUTS.index(name) for name in config.outputs]
    C = model.C[rows]
    V = np.diag([SENSOR_NOISE[name] ** 2 for name in config.outputs])
    W = config.process_noise**2 * (B @ B.T) + config.model_noise**2 * np.eye(model.size)
    Sigma = scipy.linalg.solve_discrete_are(A.T, C.T, W, V)
    L = Sigma @ C.T @ np.linalg.inv(C @ Sigma @ C.T + V)
    # The rigid mode's rest state of unit tip angle: an equilibrium (A x = x).
    rigid = np.zeros(model.size)
    rigid[0] = 1.0
    x_unit = rigid / float(tip[0] @ rigid)
    return Design(
        model, K, P, L, Sigma, C, x_unit, tuple(config.outputs), Qx, config.r, config.q, tip[0]
    )


class Observer(Controller):
    """The steady-state Kalman filter (module docstring) and the clip to the
    actuator limit; subclasses give the torque from the estimate."""

    def __init__(self, design: Design, torque_limit: float | None = None) -> None:
        self.design = design
        A, B = design.model.A, design.model.B
        self._A, self._b = A, B[:, 0]
        self._L, self._C = design.L, design.C
        self._read = operator.attrgetter(*design.outputs)
        self._single = len(design.outputs) == 1
        self.torque_limit = check_torque_limit(torque_limit)
        self.reset()

    def reset(self) -> None:
        self.estimate = np.zeros(self.design.model.size)
        self._torque: float | None = None

    def update(self, measurement: Measurement) -> np.ndarray:
        """The estimate x̂_k after the measurement of step k."""
        read = self._read(measurement)
        y = np.array([read] if self._single else read)
        x = self.estimate
        if self._torque is not None:
            x = self._A @ x + self._torque * self._b
        x = x + self._L @ (y - self._C @ x)
        self.estimate = x
        return x

    def hold(self, torque: float) -> float:
        """``torque`` clipped to the limit, remembered for the next prediction."""
        limit = self.torque_limit
        if limit is not None:
            torque = min(max(torque, -limit), limit)
        self._torque = torque
        return torque


class LQG(Observer):
    """τ = −K (x̂ − r x_unit), clipped (module docstring)."""

    name = "lqg"

    def __init__(self, design: Design, torque_limit: float | None = None) -> None:
        super().__init__(design, torque_limit)
        self._k = design.K[0]
        self._k_unit = float(self._k @ design.x_unit)

    def __call__(self, measurement: Measurement, reference: float) -> float:
        x = self.update(measurement)
        return self.hold(float(self._k_unit * reference - self._k @ x))

    def settings(self) -> dict:
        out = {
            "controller": self.name,
            "modes": len(self.design.model.states) // 2 - 1,
            "outputs": list(self.design.outputs),
        }
        if self.torque_limit is not None:
            out["torque_limit"] = self.torque_limit
        return out


def design_model(context: Context, config: DesignConfig) -> LinearModel:
    """The assumed (or, with ``config.oracle``, the true) reduced model."""
    if config.oracle:
        return context.oracle_model(config.modes)
    return context.linear_model(config.modes)


@controller_factory(LQGConfig, uses_data=False)
def factory(context: Context, config: LQGConfig) -> Controller:
    """LQG on the assumed model reduced to ``config.modes`` flexible modes."""
    return LQG(design(design_model(context, config), config), context.torque_limit)
