import math

import numpy as np
import pytest
import scipy.linalg

from mjsat import modal
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants.base import Disturbance
from mjsat.plants.fe import FEModel, FEPlant, generalized_alpha
from tests.support import OTHER_PARAMS, assert_same_path


@pytest.mark.parametrize("params", [Params(), *OTHER_PARAMS], ids=["paper", "small", "large"])
def test_frequencies_match_analytic(params):
    fe = FEModel.build(params).frequencies(3)
    exact = modal.frequencies(params, 3)
    assert fe == pytest.approx(exact, rel=1e-4)
    assert np.all(fe >= exact * (1 - 1e-12))  # a consistent-mass FE model is stiffer


def test_frequencies_converge_with_elements():
    exact = modal.frequencies(Params(), 3)
    errors = [
        np.abs(FEModel.build(Params(segments=n)).frequencies(3) / exact - 1) for n in (4, 8, 16, 32)
    ]
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        assert np.all(fine < coarse / 8)  # Hermite cubics: O(h^4) in frequency


def test_mass_matrix_is_symmetric_positive_and_rigid_mode_free():
    model = FEModel.build(Params())
    assert np.allclose(model.mass, model.mass.T)
    assert np.all(np.linalg.eigvalsh(model.mass) > 0)
    # A rigid rotation (y = 0, theta = 1) has total inertia J + rho L^3 / 3 and no strain.
    e = model.hub_input()
    assert e @ model.mass @ e == pytest.approx(Params().total_inertia)
    assert np.allclose(model.stiffness @ e, 0)


def test_coupling_vector_is_first_moment():
    # m^T q for the slope-free unit deflection shape y = 1 would be rho L^2 / 2; test with
    # the exact polynomial y = x^2 (representable by Hermite cubics): rho int x^3 = rho L^4/4.
    p = Params()
    model = FEModel.build(p)
    x = np.arange(1, p.segments + 1) * p.element_length
    q = np.zeros(model.size)
    q[0:-1:2], q[1:-1:2] = x**2, 2 * x
    assert model.mass[-1] @ q == pytest.approx(p.rho * p.L**4 / 4, rel=1e-12)
    # and the elastic energy of y = x^2 is EI/2 int 4 dx = 2 EI L
    assert 0.5 * q @ model.stiffness @ q == pytest.approx(2 * p.EI * p.L, rel=1e-9)


def _impulse_run(plant: FEPlant, impulse: float, steps: int) -> list:
    out = [plant.step(impulse)]
    out += [plant.step(0.0) for _ in range(steps - 1)]
    return out


def test_trapezoidal_rule_conserves_energy():
    plant = FEPlant(Params(rho_inf=1.0))
    plant.step(5.0)
    e0 = plant.energy()
    for _ in range(20000):  # 1000 s
        plant.step(0.0)
    assert abs(plant.energy() / e0 - 1) < 1e-6


def _modal_amplitude(model: FEModel, vec: np.ndarray, omega: float, state: np.ndarray) -> float:
    n = model.size
    q, qd = state[:n], state[n : 2 * n]
    a, ad = vec @ model.mass @ q, vec @ model.mass @ qd
    return math.hypot(a, ad / omega)


def test_numerical_damping_spares_the_first_mode_only():
    params = Params()  # default rho_inf < 1
    assert params.rho_inf < 1
    plant = FEPlant(params)
    model = plant.model
    w2, vecs = scipy.linalg.eigh(model.stiffness, model.mass)
    first, last = vecs[:, 1], vecs[:, -1]
    for vec, omega, check in (
        (first, math.sqrt(w2[1]), "kept"),
        (last, math.sqrt(w2[-1]), "damped"),
    ):
        plant.reset()
        plant._x[: model.size] = 1e-3 * vec
        plant._x[2 * model.size :] = -(omega**2) * 1e-3 * vec
        a0 = _modal_amplitude(model, vec, omega, plant.state)
        for _ in range(2000):  # 100 s
            plant.step(0.0)
        a1 = _modal_amplitude(model, vec, omega, plant.state)
        if check == "kept":
            assert abs(a1 / a0 - 1) < 1e-3
        else:
            assert a1 / a0 < 1e-3


def test_generalized_alpha_coefficients():
    # rho_inf = 1 is the trapezoidal rule; Chung & Hulbert's relations hold for all rho_inf.
    assert generalized_alpha(1.0) == pytest.approx((0.5, 0.5, 0.5, 0.25))
    for rho in (0.0, 0.5, 0.9):
        am, af, gamma, beta = generalized_alpha(rho)
        assert gamma == pytest.approx(0.5 - am + af)
        assert beta == pytest.approx(0.25 * (1 - am + af) ** 2)


def test_impulse_response_matches_exact_zero_order_hold():
    params = Params()
    plant = FEPlant(params)
    steps = int(60 / params.control_dt)
    meas = _impulse_run(plant, 5.0, steps)
    # Exact ZOH discretization of the same semi-discrete FE equations.
    A, B = plant.model.state_space()
    n2 = A.shape[0]
    big = np.zeros((n2 + 1, n2 + 1))
    big[:n2, :n2], big[:n2, n2:] = A, B
    ed = scipy.linalg.expm(big * params.control_dt)
    Ad, Bd = ed[:n2, :n2], ed[:n2, n2]
    x = Bd * 5.0
    exact = [x[plant.model.hub_index]]
    for _ in range(steps - 1):
        x = Ad @ x
        exact.append(x[plant.model.hub_index])
    hub = np.array([m.hub_angle for m in meas])
    exact = np.array(exact)
    nrmse = np.sqrt(np.mean((hub - exact) ** 2)) / np.ptp(exact)
    assert nrmse < 0.01


def test_hub_balance_pins_the_sign_convention():
    """J θ_tt − EI y_xx(0) = τ along a forced run (the paper's hub equation)."""
    params = Params()
    plant = FEPlant(params)
    model = plant.model
    n = model.size
    residual, flipped, scale = [], [], []
    for k in range(400):
        tau = 1.0 + 2.0 * math.sin(0.015 * k)
        meas = plant.step(tau)
        q = plant.state[:n]
        # The semi-discrete acceleration of the FE equations at this state and torque.
        qdd = scipy.linalg.solve(model.mass, tau * model.hub_input() - model.stiffness @ q)
        moment = params.EI * meas.root_curvature
        residual.append(params.J * qdd[-1] - moment - tau)
        flipped.append(params.J * qdd[-1] + moment - tau)
        scale.append(moment)
    rms = lambda v: float(np.sqrt(np.mean(np.square(v))))  # noqa: E731
    assert rms(residual) < 1e-4 * rms(scale)
    assert rms(flipped) > 1.0 * rms(scale)


def test_positive_torque_turns_hub_positive_and_beam_lags():
    plant = FEPlant()
    meas = plant.step(10.0)
    assert meas.hub_angle > 0 and meas.hub_rate > 0
    assert meas.tip_deflection < 0 and meas.root_curvature < 0


def test_rigid_body_limit_stiff_beam():
    # A very stiff beam rotates as one body: theta = tau t^2 / (2 (J + rho L^3/3)).
    # (Generalized-alpha starts with an acceleration lag of O(h^2 tau / J~) in the angle,
    # which is why the check runs 10 s rather than one step.)
    params = Params(EI=1e9)
    plant = FEPlant(params)
    for _ in range(200):
        meas = plant.step(3.0)
    t = meas.time
    assert meas.hub_angle == pytest.approx(3.0 * t**2 / (2 * params.total_inertia), rel=1e-3)
    assert meas.tip_angle == pytest.approx(meas.hub_angle, rel=1e-3)


def test_uniform_load_balances_hub_torque():
    # A uniform load q on the beam acts on the whole body like a hub torque q L^2 / 2.
    a, b = FEPlant(Params(EI=1e9)), FEPlant(Params(EI=1e9))
    for _ in range(10):
        ma = a.step(0.0, Disturbance(beam_load=0.2))
        mb = b.step(0.0, Disturbance(hub_torque=0.2 * 25 / 2))
    assert ma.hub_angle == pytest.approx(mb.hub_angle, rel=1e-3)


def test_reset_shape_and_measurement():
    params = Params()
    plant = FEPlant(params)
    meas = plant.reset(hub_angle=0.2, hub_rate=0.01, tip_deflection=0.05, tip_rate=-0.02)
    assert (meas.time, meas.hub_angle, meas.hub_rate) == (0.0, 0.2, 0.01)
    assert meas.tip_deflection == pytest.approx(0.05)
    assert meas.tip_angle == pytest.approx(0.2 + math.atan2(0.05, params.L))
    # y = d x^2 (3L - x) / (2 L^3): y_xx(0) = 3 d / L^2
    assert meas.root_curvature == pytest.approx(3 * 0.05 / params.L**2, rel=1e-12)
    assert meas.root_curvature_rate == pytest.approx(3 * -0.02 / params.L**2, rel=1e-12)
    pts = plant.beam_points(11)
    assert pts.shape == (11, 3)
    assert np.allclose(pts[0], 0)
    assert np.hypot(*pts[-1, :2]) == pytest.approx(math.hypot(params.L, 0.05))
    assert math.atan2(pts[-1, 1], pts[-1, 0]) == pytest.approx(meas.tip_angle)
    # Strain energy of the cantilever shape: EI/2 int (3 d (L - x) / L^3)^2 = 3 EI d^2 / (2 L^3)
    plant.reset(tip_deflection=0.05)
    assert plant.energy() == pytest.approx(3 * params.EI * 0.05**2 / (2 * params.L**3), rel=1e-9)


def test_substeps_converge_to_exact():
    params = Params()

    def hub_after(p):
        plant = FEPlant(p)
        return [m.hub_angle for m in _impulse_run(plant, 5.0, 200)]

    coarse = np.array(hub_after(params.replace(fe_substeps=1, rho_inf=1.0)))
    fine = np.array(hub_after(params.replace(fe_substeps=4, rho_inf=1.0)))
    finest = np.array(hub_after(params.replace(fe_substeps=16, rho_inf=1.0)))
    assert np.max(np.abs(fine - finest)) < np.max(np.abs(coarse - finest)) / 4


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_torque_is_rejected(bad):
    with pytest.raises(ParameterError, match="torque"):
        FEPlant().step(bad)


@pytest.mark.parametrize("n", [0, 1, 2.5])
def test_bad_beam_point_count(n):
    with pytest.raises(ParameterError, match="beam point count"):
        FEPlant().beam_points(n)


def _stepped(plant, torques, noise, limit=None):
    """(hub angle, hub rate, tip angle) after each of the periods, one step each."""
    out = []
    for tau, (h, w) in zip(torques, noise, strict=True):
        m = plant.step(tau, Disturbance(h, w))
        out.append((m.hub_angle, m.hub_rate, m.tip_angle))
    return np.array(out)


@pytest.mark.parametrize("limit", [None, 0.5])
def test_hold_and_rollout_equal_stepping(limit):
    """hold is that many steps with the torque held; rollout forecasts the
    steps and leaves the state as it was (kind 2: an affine map and a
    convolution against the stepped products)."""
    rng = np.random.default_rng(5)
    noise = rng.normal(scale=[0.5, 0.05], size=(40, 2))
    torques = rng.normal(size=40)
    held, stepped = FEPlant(Params(), limit), FEPlant(Params(), limit)
    for plant in (held, stepped):
        plant.reset(tip_deflection=0.1, hub_rate=0.01)
    held.hold(2.0, 7, noise[:7])
    expected = _stepped(stepped, [2.0] * 7, noise[:7])[-1]
    assert_same_path(held.hub_and_tip(), expected)
    assert held.time == stepped.time
    state = held.state
    forecast = held.rollout(torques, noise)
    np.testing.assert_array_equal(held.state, state)
    reference = _stepped(stepped, torques, noise)
    for column in range(3):
        assert_same_path(forecast[:, column], reference[:, column])


def test_hold_and_rollout_reject_bad_input():
    plant = FEPlant()
    with pytest.raises(ParameterError, match="periods=0"):
        plant.hold(0.0, 0)
    with pytest.raises(ParameterError, match=r"disturbances of shape \(2, 2\)"):
        plant.hold(0.0, 3, np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="torques must be finite"):
        plant.rollout(np.array([0.0, np.inf]))
    with pytest.raises(ParameterError, match="disturbances must be finite"):
        plant.rollout(np.zeros(2), np.full((2, 2), np.nan))


def test_linear_state_is_the_stepped_state():
    plant = FEPlant()
    plant.reset(tip_deflection=0.1)
    plant.step(1.0)
    np.testing.assert_array_equal(plant.linear_state(), plant.state)
