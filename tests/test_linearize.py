"""The plants' linear models against the plants stepped one period at a time,
the analytic frequencies and the integrators' own dispersion relations."""

import json
import sys

import numpy as np
import pytest
import scipy.linalg

from mjsat import mjcf, modal
from mjsat.errors import ParameterError
from mjsat.linearize import OUTPUTS, fe_continuous, linearize, state_of
from mjsat.params import Params
from mjsat.plants import mujoco as mujoco_plant
from mjsat.plants.fe import FEModel, FEPlant, generalized_alpha
from mjsat.plants.mujoco import MujocoPlant
from tests.support import assert_same_path


def plant_outputs(plant, torques):
    """The plant's measurements (reset's, then one per torque), (K + 1, 6)."""
    rows = [plant.measure()] + [plant.step(tau) for tau in torques]
    return np.array([[getattr(m, name) for name in OUTPUTS] for m in rows])


def linearized_tip_angle(Y, L):
    """Y with the tip angle replaced by its linearization θ + y(L)/L."""
    Y = Y.copy()
    Y[:, OUTPUTS.index("tip_angle")] = Y[:, 0] + Y[:, OUTPUTS.index("tip_deflection")] / L
    return Y


def nrmse(Y, Yref):
    """RMS error per output over the reference's range."""
    return np.sqrt(np.mean((Y - Yref) ** 2, axis=0)) / np.ptp(Yref, axis=0)


def generalized_alpha_frequency(omega, h, rho_inf):
    """Discrete frequency |log λ|/h of one undamped mode ω [rad/s] under
    generalized-α with step h, from the method's implicit equations
    (1 − α_m) a₁ + α_m a₀ + ω² ((1 − α_f) d₁ + α_f d₀) = 0 and Newmark's
    update, written as L x₁ = R x₀ for x = (d, v, a)."""
    am, af, gamma, beta = generalized_alpha(rho_inf)
    w2 = omega**2
    Lhs = np.array([[(1 - af) * w2, 0, 1 - am], [1, 0, -beta * h**2], [0, 1, -gamma * h]])
    Rhs = np.array([[-af * w2, 0, -am], [1, h, h**2 * (0.5 - beta)], [0, 1, h * (1 - gamma)]])
    lam = np.linalg.eigvals(np.linalg.solve(Lhs, Rhs))
    return float(np.abs(np.log(lam[np.argmax(lam.imag)])) / h)


# ------------------------------------------------------------------ FE
def test_fe_free_and_forced_response_are_the_plants():
    p = Params()
    model = linearize("fe", p)
    assert (model.A.shape, model.B.shape, model.C.shape, model.D.shape) == (
        (123, 123),
        (123, 1),
        (6, 123),
        (6, 1),
    )
    torques = 2.0 * np.random.default_rng(0).standard_normal(400)
    for start, u in (({"tip_deflection": 0.05, "hub_rate": 0.01}, np.zeros(400)), ({}, torques)):
        plant = FEPlant(p)
        plant.reset(**start)
        x0 = state_of(plant)
        Y = plant_outputs(plant, u)
        Ylin = model.simulate(u, x0)
        scale = np.ptp(Y, axis=0)
        assert np.all(np.abs(Ylin - linearized_tip_angle(Y, p.L)) <= 1e-12 * scale)
        # the plant's atan2 tip angle differs by (y/L)³/3 at most: 4e-7 rad at 0.05 m
        tip = OUTPUTS.index("tip_angle")
        assert np.max(np.abs(Ylin[:, tip] - Y[:, tip])) < 1e-6


def test_fe_eigenvalues_rigid_mode_and_analytic_frequencies():
    p = Params(fe_substeps=20)  # h = 2.5 ms: the integrator's period error < 1e-5
    model = linearize("fe", p)
    lam = np.linalg.eigvals(model.A)
    assert np.sum(np.abs(lam - 1.0) < 1e-6) == 2 == model.unit_eigenvalues()
    # the rigid rotation: θ stays, θ_t turns θ by θ_t·dt
    n = 41
    for i, expected in ((n - 1, {n - 1: 1.0}), (2 * n - 1, {2 * n - 1: 1.0, n - 1: p.control_dt})):
        column = np.zeros(3 * n)
        for j, v in expected.items():
            column[j] = v
        np.testing.assert_allclose(model.A[:, i], column, atol=1e-13)
    omega = model.frequencies(3)
    np.testing.assert_allclose(omega, modal.frequencies(p, 3), rtol=1e-4)


def test_fe_discrete_frequencies_are_generalized_alpha_of_the_fe_modes():
    # At the paper's h = 0.05 s the method's period error shows (mode 3 is 0.76 % low):
    # each discrete mode is the FE mode through generalized-α's dispersion.
    p = Params()
    omega = linearize("fe", p).frequencies(6)
    expected = [
        generalized_alpha_frequency(w, p.control_dt, p.rho_inf)
        for w in FEModel.build(p).frequencies(6)
    ]
    np.testing.assert_allclose(omega, expected, rtol=1e-9)
    assert omega[2] / modal.frequencies(p, 3)[2] - 1 == pytest.approx(-0.0076, abs=5e-4)


def test_fe_continuous_model_frequencies_and_response():
    p = Params()
    second = fe_continuous(p)
    assert not np.any(second.C)
    omega2 = scipy.linalg.eigh(second.K, second.M, eigvals_only=True)
    assert abs(omega2[0]) < 1e-9
    np.testing.assert_allclose(np.sqrt(omega2[1:4]), modal.frequencies(p, 3), rtol=1e-4)
    # Zero-order hold of the continuous model against the plant with a fine step
    A, B, C, _ = second.state_space()
    n, dt = A.shape[0], p.control_dt
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n:] = A * dt, B * dt
    E = scipy.linalg.expm(block)
    u = 0.5 * np.random.default_rng(1).standard_normal(400)
    x, rows = np.zeros(n), []
    for tau in np.append(u, 0.0):
        rows.append(C @ x)
        x = E[:n, :n] @ x + E[:n, n] * tau
    plant = FEPlant(p.replace(fe_substeps=40))
    Y = linearized_tip_angle(plant_outputs(plant, u), p.L)
    error = nrmse(np.array(rows), Y)
    assert np.all(error[:4] < 1e-4), error  # angles and tip: the integrator's O(h²) only
    assert error[4] < 1e-2, error  # root curvature: high modes the integrator damps


# -------------------------------------------------------------- MuJoCo
@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_mujoco_response_matches_the_plant(kind):
    p = Params(mujoco_model=kind)
    model = linearize("mujoco", p)
    assert model.A.shape == (2 * MujocoPlant(p).model.nv,) * 2
    torques = 0.5 * np.random.default_rng(2).standard_normal(400)  # 20 s
    for start, u in (({"tip_deflection": 0.05}, np.zeros(400)), ({}, torques)):
        plant = MujocoPlant(p)
        plant.reset(**start)
        x0 = state_of(plant)
        Y = linearized_tip_angle(plant_outputs(plant, u), p.L)
        error = nrmse(model.simulate(u, x0), Y)
        assert np.all(error < 1e-3), error  # measured <= 1.7e-4: geometric nonlinearity


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_mujoco_frequencies(kind):
    p = Params(mujoco_model=kind)
    model = linearize("mujoco", p)
    assert model.unit_eigenvalues() == 2
    # semi-implicit Euler turns a mode ω into cos(ω̃h) = 1 − (ωh)²/2
    h = mjcf.resolve_timestep(p).mujoco_timestep
    omega = mujoco_plant.frequencies(p, 5)
    expected = np.arccos(1.0 - (omega * h) ** 2 / 2.0) / h
    np.testing.assert_allclose(model.frequencies(5), expected, rtol=1e-7)
    # Kind 2 (tests/support.py): the same ten products in another order (1.5e-12 apart under
    # the Sandybridge kernel, 2.4e-15 of A's range of 650).
    assert_same_path(model.substep_A @ np.linalg.matrix_power(model.substep_A, 9), model.A)
    if kind == "links":
        np.testing.assert_allclose(model.frequencies(3), modal.frequencies(p, 3), rtol=0.005)


def test_mujoco_rigid_rotation_and_momentum():
    p = Params()
    model = linearize("mujoco", p)
    nx, nv = model.size, model.size // 2
    hub, hub_rate = model.states.index("hub"), model.states.index("hub_t")
    np.testing.assert_allclose(model.A[:, hub], np.eye(nx)[hub], atol=1e-9)
    np.testing.assert_allclose(
        model.A[:, hub_rate], np.eye(nx)[hub_rate] + p.control_dt * np.eye(nx)[hub], atol=1e-9
    )
    # The springs are internal: a unit torque held over dt adds dt to the angular
    # momentum about the hub axis, (M q_t)_hub with M the mass matrix at rest.
    plant = MujocoPlant(p)
    M = np.zeros((nv, nv))
    mujoco_plant.mujoco.mj_fullM(plant.model, plant.data, M)
    assert M[hub] @ model.B[nv:, 0] == pytest.approx(p.control_dt, rel=1e-8)


def test_mujoco_links_output_matrix_is_the_geometry():
    # At rest a hinge at x_j turns the tip by φ_j (L − x_j); the root curvature is φ₁/ℓ.
    p = Params()
    model = linearize("mujoco", p)
    l, n = p.element_length, p.segments
    arm = p.L - (np.arange(1, n + 1) - 0.5) * l
    rows = {name: model.C[OUTPUTS.index(name)] for name in OUTPUTS}
    zeros = np.zeros(n + 1)
    expected = {
        "hub_angle": np.r_[1.0, np.zeros(n), zeros],
        "hub_rate": np.r_[zeros, 1.0, np.zeros(n)],
        "tip_deflection": np.r_[0.0, arm, zeros],
        "tip_angle": np.r_[1.0, arm / p.L, zeros],
        "root_curvature": np.r_[0.0, 1.0 / l, np.zeros(n - 1), zeros],
        "root_curvature_rate": np.r_[zeros, 0.0, 1.0 / l, np.zeros(n - 1)],
    }
    for name in OUTPUTS:
        np.testing.assert_allclose(rows[name], expected[name], rtol=0, atol=1e-8, err_msg=name)


# ------------------------------------------------------------ API, CLI
def test_bad_plant_and_bad_state():
    with pytest.raises(ParameterError, match="'muj'.*mujoco"):
        linearize("muj")
    with pytest.raises(ParameterError, match="shape"):
        linearize("fe").simulate([0.0], np.zeros(3))


def test_to_control_without_python_control(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ImportError, match="pip install control"):
        linearize("fe").to_control()


def test_to_control():
    control = pytest.importorskip("control")
    model = linearize("fe")
    system = model.to_control()
    u = np.r_[1.0, np.zeros(99)]
    _, y = control.forced_response(system, T=np.arange(101) * model.dt, U=np.append(u, 0.0))
    np.testing.assert_allclose(y.T, model.simulate(u), atol=1e-12)


def test_cli_json(run_cli):
    out = run_cli("linearize", "--plant", "fe", "--json", "--param", "segments=10")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert {"A", "B", "C", "D", "dt", "outputs", "states", "plant", "params"} <= set(result)
    nx = 3 * 21
    shapes = {k: np.array(result[k]).shape for k in "ABCD"}
    assert shapes == {"A": (nx, nx), "B": (nx, 1), "C": (6, nx), "D": (6, 1)}
    assert result["outputs"] == list(OUTPUTS) and len(result["states"]) == nx
    assert result["dt"] == 0.05 and result["params"]["segments"] == 10
    np.testing.assert_array_equal(result["A"], linearize("fe", Params(segments=10)).A)
    assert result["omega"][:3] == pytest.approx(result["omega_analytic"][:3], rel=0.01)


def test_cli_mujoco_and_human_output(run_cli):
    out = run_cli("linearize", "--plant", "mujoco")
    assert out.returncode == 0, out.stderr
    assert "states   42" in out.stdout and "+0.040 %" in out.stdout
    out = run_cli("linearize", "--plant", "mujoco", "--json")
    assert np.array(json.loads(out.stdout)["A"]).shape == (42, 42)


def test_cli_bad_plant_exits_2(run_cli):
    out = run_cli("linearize", "--plant", "mujocoo")
    assert out.returncode == 2
    assert "'mujocoo'" in out.stderr and out.stdout == ""
