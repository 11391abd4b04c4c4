"""The paper's finite-element plant (Appendix A), in NumPy.

The appendage is discretized by Hermite cubic Euler-Bernoulli elements (nodal
deflection and slope), clamped to the hub at x = 0.  With the coupling vector
m = ∫ρ x φ dx and the total inertia J̃ = J + ρL³/3 the model is eq. (fe:4):

    [M  m ] [a_tt]   [K 0] [a]   [0]
    [mᵀ J̃ ] [θ_tt] + [0 0] [θ] = [τ]

It is integrated with the generalized-α method of Chung & Hulbert (1993).
Since the model is linear and the torque is held over each control period,
one control period is a fixed affine map of the state (d, v, a), which is
precomputed: a step costs one matrix-vector product.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg

from mjsat.errors import ParameterError, SimulationError
from mjsat.lti import convolve, markov_parameters
from mjsat.modal import check_count
from mjsat.params import Params
from mjsat.plants import base
from mjsat.plants.base import Disturbance, HeldMap, Measurement, Plant

# 5-point Gauss-Legendre on [0, 1]: exact for the degree-7 products used here.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def hermite(xi: np.ndarray, l: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite cubic shape functions on one element and their second
    derivatives in x.

    Args:
        xi: Local coordinates in [0, 1], shape (k,).
        l: Element length in [m].

    Returns:
        (N, N_xx), each of shape (k, 4), for the element DOFs
        (w_left, w'_left, w_right, w'_right); N_xx in [1/m²] per unit DOF.
    """
    xi = np.asarray(xi, dtype=float)
    N = np.stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            l * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            l * (-(xi**2) + xi**3),
        ],
        axis=-1,
    )
    Nxx = np.stack(
        [(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l, (6 - 12 * xi) / l**2, (-2 + 6 * xi) / l], axis=-1
    )
    return N, Nxx


@dataclasses.dataclass(frozen=True)
class FEModel:
    """The assembled matrices of eq. (fe:4) for given parameters.

    Generalized coordinates q = (w_1, w'_1, …, w_n, w'_n, θ): nodal
    deflections [m] and slopes [-] of the n = segments free nodes, then the
    hub angle [rad].

    Attributes:
        params: The parameters the model was built from.
        mass: Augmented mass matrix, (2n+1) × (2n+1), in SI units.
        stiffness: Augmented stiffness matrix (zero hub row and column).
        load: Generalized force of a uniform unit transverse load [N/m]
            (beam rows ∫φ dx, hub row ∫x dx = L²/2).
        root_curvature_row: Row r with y_xx(0) = r · q [1/m].
    """

    params: Params
    mass: np.ndarray
    stiffness: np.ndarray
    load: np.ndarray
    root_curvature_row: np.ndarray

    @classmethod
    def build(cls, params: Params) -> FEModel:
        """Assemble the FE matrices for ``params``."""
        ne, l = params.segments, params.element_length
        nfull = 2 * (ne + 1)
        M = np.zeros((nfull, nfull))
        K = np.zeros((nfull, nfull))
        m = np.zeros(nfull)
        f = np.zeros(nfull)
        N, Nxx = hermite(_GAUSS_X, l)
        w = _GAUSS_W * l
        Me = params.rho * (N.T * w) @ N
        Ke = params.EI * (Nxx.T * w) @ Nxx
        fe = N.T @ w
        for e in range(ne):
            idx = slice(2 * e, 2 * e + 4)
            x = (e + _GAUSS_X) * l
            M[idx, idx] += Me
            K[idx, idx] += Ke
            m[idx] += params.rho * N.T @ (w * x)
            f[idx] += fe
        n = nfull - 2  # drop the clamped root node (w_0 = w'_0 = 0)
        mass = np.zeros((n + 1, n + 1))
        mass[:n, :n] = M[2:, 2:]
        mass[:n, n] = mass[n, :n] = m[2:]
        mass[n, n] = params.total_inertia
        stiffness = np.zeros((n + 1, n + 1))
        stiffness[:n, :n] = K[2:, 2:]
        load = np.append(f[2:], params.L**2 / 2.0)
        root = np.zeros(n + 1)
        root[:2] = hermite(np.array([0.0]), l)[1][0, 2:]
        return cls(params, mass, stiffness, load, root)

    @property
    def size(self) -> int:
        """Number of generalized coordinates, 2·segments + 1."""
        return self.mass.shape[0]

    # The state x = (q, q_t, q_tt) keeps each block's coordinates in q's
    # order, so an index into q is also one into x's first block.
    @property
    def hub_index(self) -> int:
        """Index of the hub angle θ [rad] in q and in the state x."""
        return self.size - 1

    @property
    def tip_index(self) -> int:
        """Index of the tip deflection w_N [m] in q and in the state x."""
        return self.size - 3

    @property
    def hub_rate_index(self) -> int:
        """Index of the hub rate θ_t [rad/s] in the state x = (q, q_t, q_tt)."""
        return 2 * self.size - 1

    def frequencies(self, count: int | None = None) -> np.ndarray:
        """Flexible natural frequencies ω in [rad/s], ascending, rigid mode
        excluded (the ``count`` lowest, or all)."""
        if count is not None:
            check_count(count, self.size - 1)
        omega2 = scipy.linalg.eigh(self.stiffness, self.mass, eigvals_only=True)
        omega = np.sqrt(np.clip(omega2[1:], 0.0, None))
        return omega if count is None else omega[:count]

    def hub_input(self) -> np.ndarray:
        """Generalized force of a unit hub torque, e_θ."""
        e = np.zeros(self.size)
        e[self.hub_index] = 1.0
        return e

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time (A, B) for the state (q, q_t) and input τ."""
        n = self.size
        Minv_K = scipy.linalg.solve(self.mass, self.stiffness, assume_a="pos")
        Minv_b = scipy.linalg.solve(self.mass, self.hub_input(), assume_a="pos")
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv_K
        B = np.concatenate([np.zeros(n), Minv_b])[:, None]
        return A, B

    def interpolation(self, x: np.ndarray) -> np.ndarray:
        """Matrix P with y(x) = P @ q at the points x in [0, L] [m]."""
        l, ne = self.params.element_length, self.params.segments
        x = np.asarray(x, dtype=float)
        e = np.minimum((x / l).astype(int), ne - 1)
        N, _ = hermite(x / l - e, l)
        P = np.zeros((x.size, self.size + 2))
        for j in range(x.size):
            P[j, 2 * e[j] : 2 * e[j] + 4] = N[j]
        return P[:, 2:]  # the root DOFs are zero; the hub column stays 0


def generalized_alpha(rho_inf: float) -> tuple[float, float, float, float]:
    """Chung-Hulbert coefficients (α_m, α_f, γ, β) for spectral radius
    ``rho_inf`` [-]: second-order accurate and unconditionally stable."""
    alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    alpha_f = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - alpha_m + alpha_f
    beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
    return alpha_m, alpha_f, gamma, beta


def step_map(model: FEModel, h: float, rho_inf: float) -> tuple[np.ndarray, np.ndarray]:
    """One generalized-α step of length ``h`` [s] as x' = A x + B F for the
    state x = (d, v, a) and a generalized force F held over the step."""
    M, K, n = model.mass, model.stiffness, model.size
    am, af, gamma, beta = generalized_alpha(rho_inf)
    S = (1.0 - am) * M + (1.0 - af) * beta * h**2 * K
    I = np.eye(n)
    # a1 = S⁻¹ [F − α_m M a0 − K((1−α_f)(d0 + h v0 + h²(½−β) a0) + α_f d0)]
    rhs_d = -K
    rhs_v = -(1.0 - af) * h * K
    rhs_a = -am * M - (1.0 - af) * h**2 * (0.5 - beta) * K
    solve = functools.partial(scipy.linalg.solve, S, assume_a="pos")
    a_d, a_v, a_a, a_f = solve(rhs_d), solve(rhs_v), solve(rhs_a), solve(I)
    A = np.zeros((3 * n, 3 * n))
    B = np.zeros((3 * n, n))
    A[2 * n :, :n], A[2 * n :, n : 2 * n], A[2 * n :, 2 * n :] = a_d, a_v, a_a
    B[2 * n :] = a_f
    # d1 = d0 + h v0 + h²((½−β) a0 + β a1);  v1 = v0 + h((1−γ) a0 + γ a1)
    A[:n, :n] = I + beta * h**2 * a_d
    A[:n, n : 2 * n] = h * I + beta * h**2 * a_v
    A[:n, 2 * n :] = h**2 * ((0.5 - beta) * I + beta * a_a)
    B[:n] = beta * h**2 * a_f
    A[n : 2 * n, :n] = gamma * h * a_d
    A[n : 2 * n, n : 2 * n] = I + gamma * h * a_v
    A[n : 2 * n, 2 * n :] = h * ((1.0 - gamma) * I + gamma * a_a)
    B[n : 2 * n] = gamma * h * a_f
    return A, B


class FEPlant(Plant):
    """The FE plant: generalized-α, ``fe_substeps`` steps per control period.

    One plant, or a batch of B episodes stepped together: one :class:`Params`
    with ``episodes=B``, or a sequence of B of them (one per episode; all
    sharing ``segments``, the state size, and ``control_dt``, one time grid).
    A period is then one matrix product for all episodes, X Φᵀ (a batched
    ``np.matmul`` with a stacked Φ where the parameters differ), which
    amortizes Python's per-step cost; it reproduces B single plants to
    rounding (~1e-12, tests/test_batch.py).  A batch takes scalar or (B,)
    torques and disturbances and measures (B,) fields; any controller built
    from arithmetic only (PD, the Lyapunov law with ``curvature="sensor"``)
    runs on it unchanged.  The product is dense, so the gain over the loop is
    bounded by its cost, about 0.7 µs per episode and period for 20
    elements (benchmarks/README.md).  On a shared machine set the variables
    of :data:`mjsat.threads.BLAS_THREAD_VARIABLES` to 1: a second BLAS
    thread made the B = 100 product 12× slower there.

    Args:
        params: The parameters (default: the paper's), or one per episode.
        torque_limit: The actuator's limit [N·m] (:class:`Plant`); the
            commanded torque is clipped in :meth:`step`.
        episodes: Number of episodes B when ``params`` is one Params (None:
            a single plant, whose fields are floats).

    Attributes:
        params: The Params of a single plant; a batch's tuple of them, one
            per episode.
        batched: Whether this is a batch (``episodes`` given or a sequence).
        episodes: Number of episodes (1 for a single plant).
    """

    name = "fe"
    params: Any

    def __init__(
        self,
        params: Params | Sequence[Params] | None = None,
        torque_limit: float | None = None,
        episodes: int | None = None,
    ) -> None:
        params = Params() if params is None else params
        single = episodes is None and isinstance(params, Params)
        plist = base.params_per_episode(params, 1 if single else episodes)
        _check_shared(plist)
        super().__init__(plist[0], torque_limit)
        self.batched, self.episodes = not single, len(plist)
        self._build(plist[0])
        self._points: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._held: dict[int, HeldMap] = {}
        if self.batched:
            self.params = tuple(plist)
            self._rows = _Rows(plist)
        self.reset()

    def _build(self, p: Params) -> None:
        """The model of ``p`` and its map over one control period."""
        self.model = FEModel.build(p)
        n = self.model.size
        A, B = step_map(self.model, p.control_dt / p.fe_substeps, p.rho_inf)
        # Compose the sub-steps: x' = Φ x + Γ F over one control period.
        phi, gamma = np.eye(3 * n), np.zeros((3 * n, n))
        for _ in range(p.fe_substeps):
            phi, gamma = A @ phi, A @ gamma + B
        self._phi = phi
        self._torque_column = gamma @ self.model.hub_input()
        self._load_column = gamma @ self.model.load
        self._root = self.model.root_curvature_row
        self._n = n
        self._hub, self._tip = self.model.hub_index, self.model.tip_index
        self._hub_rate = self.model.hub_rate_index
        self._dt, self._length = p.control_dt, p.L

    # -- state ---------------------------------------------------------
    def _start(self, hub_angle, hub_rate, tip_deflection, tip_rate) -> None:
        if self.batched:
            self._x = self._rows.initial(
                np.arange(self.episodes), hub_angle, hub_rate, tip_deflection, tip_rate
            )
        else:
            self._x = self._initial(hub_angle, hub_rate, tip_deflection, tip_rate)

    def _initial(
        self, hub_angle: float, hub_rate: float, tip_deflection: float, tip_rate: float
    ) -> np.ndarray:
        """The state of :meth:`reset` for one plant."""
        n, p = self._n, self.params
        x_nodes = np.arange(1, p.segments + 1) * p.element_length
        shape = np.zeros(n)
        shape[0 : self._hub : 2] = base.cantilever_shape(x_nodes, p.L)
        shape[1 : self._hub : 2] = base.cantilever_slope(x_nodes, p.L)
        d = tip_deflection * shape
        v = tip_rate * shape
        d[self._hub], v[self._hub] = hub_angle, hub_rate
        # Consistent initial acceleration: M a = −K d with no load.
        a = scipy.linalg.solve(self.model.mass, -self.model.stiffness @ d, assume_a="pos")
        return np.concatenate([d, v, a])

    def reset_episodes(
        self, episodes, hub_angle=0.0, hub_rate=0.0, tip_deflection=0.0, tip_rate=0.0
    ) -> None:
        """Restart only the episodes ``episodes`` (m indices) from the given
        states (scalars or (m,) arrays, as :meth:`reset`); the others go on.
        :attr:`time` keeps counting from the last :meth:`reset`: a caller
        that restarts episodes at different times counts their steps."""
        rows = base.check_rows(episodes, self.episodes)
        state = (hub_angle, hub_rate, tip_deflection, tip_rate)
        if self.batched:
            self._x[rows] = self._rows.initial(rows, *state)
        elif rows.size:
            pairs = zip(state, _STATE, strict=True)
            args = [base.per_episode(v, rows.size, k)[-1] for v, k in pairs]
            self._x = self._initial(*(float(v) for v in args))

    @property
    def state(self) -> np.ndarray:
        """A copy of the state (q, q_t, q_tt), each of length 2·segments + 1;
        a batch's (B, 3n), one row per episode."""
        return self._x.copy()

    def period_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (Φ, c_τ, c_w): one control period is
        x' = Φ x + τ c_τ + w c_w for the state x = :attr:`state`, a hub
        torque τ [N·m] and a uniform beam load w [N/m] held over it."""
        self._single("period_map")
        return self._phi.copy(), self._torque_column.copy(), self._load_column.copy()

    def step(self, torque, disturbance=None, beam_load=None) -> Measurement:
        """Advance one control period with ``torque`` [N·m] held constant.

        Args:
            torque: Commanded torque [N·m]; a batch's scalar or (B,).
            disturbance: A :class:`Disturbance`, or its hub torque [N·m]
                (a batch's scalar or (B,)) with ``beam_load`` beside it.
            beam_load: Uniform transverse load [N/m] when ``disturbance``
                is a hub torque (a batch's scalar or (B,)).
        """
        disturbance = base.as_disturbance(disturbance, beam_load)
        if self.batched:
            self._x = self._rows.step(self, torque, disturbance)
            self._k += 1
            return self.measure()
        tau = base.check_torque(torque)
        if self.torque_limit is not None:
            tau = self.actuator_torque(tau)
        x = self._phi @ self._x
        if disturbance is not None:
            tau += disturbance.hub_torque
            if disturbance.beam_load:
                x += disturbance.beam_load * self._load_column
        x += tau * self._torque_column
        self._advance(x, 1)
        return self.measure()

    def held_map(self, periods: int) -> HeldMap:
        """The affine map of ``periods`` control periods (:class:`HeldMap`),
        built from :meth:`period_map` once per ``periods``."""
        self._single("held_map")
        periods = base.check_periods(periods)
        if periods not in self._held:
            self._held[periods] = self._build_held_map(periods)
        return self._held[periods]

    def _build_held_map(self, periods: int) -> HeldMap:
        phi = self._phi
        # Φ^(h−1−i) c for the periods i: their sum is the held torque's
        # column; with the loads they carry each period's noise.
        tau_cols, load_cols = [self._torque_column], [self._load_column]
        for _ in range(periods - 1):
            tau_cols.insert(0, phi @ tau_cols[0])
            load_cols.insert(0, phi @ load_cols[0])
        basis = np.stack([c for pair in zip(tau_cols, load_cols, strict=True) for c in pair])
        outputs = np.eye(3 * self._n)[[self._hub, self._hub_rate, self._tip]]
        return HeldMap(
            periods,
            np.linalg.matrix_power(phi, periods),
            np.sum(tau_cols, axis=0),
            basis,
            outputs,
            self.params.L,
        )

    def _hold(self, torque: float, periods: int, rows: np.ndarray | None) -> None:
        """:meth:`Plant.hold` as one affine map (:meth:`held_map`)."""
        held = self.held_map(periods)
        tau = self.actuator_torque(torque)
        x = held.phi @ self._x + tau * held.torque
        if rows is not None:
            x += rows.reshape(-1) @ held.basis
        self._advance(x, held.periods)

    def _advance(self, x: np.ndarray, periods: int) -> None:
        """Take the state ``x`` reached after ``periods`` periods, if finite."""
        if not math.isfinite(x[self._hub]):
            raise SimulationError(
                f"FE plant state is not finite at t={self.time + periods * self.control_dt:.3f} s"
            )
        self._x = x
        self._k += periods

    def hub_and_tip(self) -> tuple[float, float, float]:
        self._single("hub_and_tip")
        x = self._x
        theta = float(x[self._hub])
        return theta, float(x[self._hub_rate]), theta + math.atan2(x[self._tip], self.params.L)

    def _rollout(self, torques: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
        """:meth:`Plant.rollout` by the plant's impulse response: the free
        response C Φ^(k+1) x plus the loads convolved with the Markov
        parameters C Φⁱ [c_τ, c_w] (:mod:`mjsat.lti`)."""
        tau = self.actuator_torque(torques)
        outputs = self.held_map(1).outputs
        y = markov_parameters(self._phi, outputs, self._phi @ self._x, tau.size)[:, :, 0]
        loads = np.stack([tau, np.zeros_like(tau)], axis=1)
        if rows is not None:
            loads += rows
        if np.any(loads):
            inputs = np.stack([self._torque_column, self._load_column], axis=1)
            y = y + convolve(markov_parameters(self._phi, outputs, inputs, tau.size), loads)
        if not np.all(np.isfinite(y)):
            raise SimulationError("the FE rollout is not finite: the plant diverged")
        return np.stack([y[:, 0], y[:, 1], y[:, 0] + np.arctan2(y[:, 2], self.params.L)], axis=1)

    def linear_state(self) -> np.ndarray:
        """The state (q, q_t, q_tt) the plant steps, which is its linear
        model's (a copy)."""
        self._single("linear_state")
        return self.state

    def measure(self) -> Measurement:
        """:meth:`Plant.measure`; a batch's fields are (B,) arrays (time a float)."""
        if self.batched:
            return self._rows.measure(self)
        x, n = self._x, self._n
        theta, tip = float(x[self._hub]), float(x[self._tip])
        r0, r1 = self._root[0], self._root[1]
        return Measurement(
            time=self._k * self._dt,
            hub_angle=theta,
            hub_rate=float(x[self._hub_rate]),
            tip_deflection=tip,
            tip_angle=theta + math.atan2(tip, self._length),
            root_curvature=float(r0 * x[0] + r1 * x[1]),
            root_curvature_rate=float(r0 * x[n] + r1 * x[n + 1]),
        )

    @property
    def time(self) -> float:
        return self._k * self._dt

    @property
    def control_dt(self) -> float:
        """The control period [s], shared by a batch's episodes."""
        return self._dt

    def beam_points(self, n: int = 21) -> np.ndarray:
        """:meth:`Plant.beam_points`; a batch's are (B, n, 3)."""
        if self.batched:
            return self._rows.beam_points(self._x, base.check_points(n))
        if n not in self._points:
            n = base.check_points(n)
            xs = np.linspace(0.0, self.params.L, n)
            # Rows (x_i, y_i) of the points in the hub frame: x fixed, y = P q.
            frame = np.zeros((2, n))
            frame[0] = xs
            self._points[n] = (frame, self.model.interpolation(xs))
        frame, P = self._points[n]
        np.dot(P, self._x[: self._n], out=frame[1])
        theta = self._x[self._hub]
        c, s = math.cos(theta), math.sin(theta)
        out = np.zeros((n, 3))
        out[:, :2] = (np.array([[c, -s], [s, c]]) @ frame).T
        return out

    def energy(self) -> Any:
        """:meth:`Plant.energy` [J]; a batch's is (B,)."""
        n = self._n
        if self.batched:
            return self._rows.energy(self._x, n)
        d, v = self._x[:n], self._x[n : 2 * n]
        return float(0.5 * v @ self.model.mass @ v + 0.5 * d @ self.model.stiffness @ d)


_STATE = ("hub_angle", "hub_rate", "tip_deflection", "tip_rate")


def _check_shared(plist: Sequence[Params]) -> None:
    """A ParameterError unless the episodes share the state size and time grid."""
    for field in ("segments", "control_dt"):
        values = {getattr(p, field) for p in plist}
        if len(values) > 1:
            raise ParameterError(f"batched FE episodes must share {field}; got {sorted(values)}")


class _Rows:
    """A batch's episodes: one single FEPlant per distinct Params (its map,
    reset and geometry) and the maps stacked for one product per period."""

    def __init__(self, plist: Sequence[Params]) -> None:
        self.params = tuple(plist)
        self.plants: dict[Params, FEPlant] = {}
        for p in plist:
            if p not in self.plants:
                self.plants[p] = FEPlant(p)
        maps = {p: plant.period_map() for p, plant in self.plants.items()}
        self.shared = len(self.plants) == 1
        if self.shared:
            phi, self.c_tau, self.c_w = maps[plist[0]]
            self.phi_t = np.ascontiguousarray(phi.T)  # X Φᵀ: rows are episodes
        else:
            self.phi = np.stack([maps[p][0] for p in plist])
            self.c_tau = np.stack([maps[p][1] for p in plist])
            self.c_w = np.stack([maps[p][2] for p in plist])
        self.length = np.array([p.L for p in plist])
        self.points: dict[int, list[tuple]] = {}
        # The measured rows of the state (the same layout for every episode),
        # looked up once: measure runs every step.
        model = next(iter(self.plants.values())).model
        self.hub, self.tip, self.rate = model.hub_index, model.tip_index, model.hub_rate_index
        self.size, (self.r0, self.r1) = model.size, model.root_curvature_row[:2]

    def initial(self, rows: np.ndarray, *state) -> np.ndarray:
        """(m, 3n) :meth:`FEPlant.reset` states of the episodes ``rows``."""
        args = [base.per_episode(v, rows.size, name) for v, name in zip(state, _STATE, strict=True)]
        first = next(iter(self.plants.values()))
        X = np.empty((rows.size, 3 * first.model.size))
        for j, i in enumerate(rows):
            X[j] = self.plants[self.params[i]]._initial(*(float(a[j]) for a in args))
        return X

    def step(self, plant: FEPlant, torque, disturbance: Disturbance | None) -> np.ndarray:
        """The (B, 3n) states one control period on (:meth:`FEPlant.step`)."""
        B = plant.episodes
        tau = base.per_episode(torque, B, "torque")
        tau = plant.actuator_torque(tau)
        if disturbance is not None:  # finite: a Disturbance checks its fields
            tau = tau + base.per_episode(disturbance.hub_torque, B, "hub_torque", finite=True)
        if self.shared:
            X = plant._x @ self.phi_t
        else:
            X = np.matmul(self.phi, plant._x[:, :, None])[:, :, 0]
        if disturbance is not None:
            load = base.per_episode(disturbance.beam_load, B, "beam_load", finite=True)
            X += load[:, None] * self.c_w
        X += tau[:, None] * self.c_tau
        bad = ~np.isfinite(X[:, self.hub])
        if bad.any():
            raise SimulationError(
                f"batched FE state is not finite at t={plant.time + plant.control_dt:.3f} s "
                f"in episodes {np.flatnonzero(bad)[:5].tolist()}"
            )
        return X

    def measure(self, plant: FEPlant) -> Measurement:
        """The measurements of the rows of ``plant``, each field (B,)."""
        X, n, r0, r1 = plant._x, self.size, self.r0, self.r1
        theta, tip = X[:, self.hub], X[:, self.tip]
        # Measurement's fields are annotated as one plant's floats; a batch's
        # hold (B,) arrays (copies: the state is overwritten by the next step).
        signals: dict[str, Any] = {
            "hub_angle": theta.copy(),
            "hub_rate": X[:, self.rate].copy(),
            "tip_deflection": tip.copy(),
            "tip_angle": theta + np.arctan2(tip, self.length),
            "root_curvature": r0 * X[:, 0] + r1 * X[:, 1],
            "root_curvature_rate": r0 * X[:, n] + r1 * X[:, n + 1],
        }
        return Measurement(time=plant.time, **signals)

    def beam_points(self, X: np.ndarray, n: int) -> np.ndarray:
        """(B, n, 3) inertial positions [m] along each appendage, root first."""
        if n not in self.points:
            self.points[n] = [self._geometry(p, plant.model, n) for p, plant in self.plants.items()]
        out = np.zeros((X.shape[0], n, 3))
        for rows, xs, P, hub in self.points[n]:
            y = X[rows, : P.shape[1]] @ P.T
            theta = X[rows, hub][:, None]
            c, s = np.cos(theta), np.sin(theta)
            out[rows, :, 0] = xs * c - y * s
            out[rows, :, 1] = xs * s + y * c
        return out

    def _geometry(self, p: Params, model: FEModel, n: int) -> tuple:
        """(episode rows, points x [m], interpolation P, hub index) of ``p``."""
        rows = np.array([i for i, q in enumerate(self.params) if q == p])
        xs = np.linspace(0.0, p.L, n)
        return rows, xs, model.interpolation(xs), model.hub_index

    def energy(self, X: np.ndarray, n: int) -> np.ndarray:
        """(B,) kinetic plus elastic energies [J]."""
        out = np.empty(X.shape[0])
        for i, p in enumerate(self.params):
            model = self.plants[p].model
            d, v = X[i, :n], X[i, n : 2 * n]
            out[i] = 0.5 * v @ model.mass @ v + 0.5 * d @ model.stiffness @ d
        return out
