"""The baselines lqg, mpc and spc against independent references: scipy's DARE, the
closed-loop eigenvalues, an exactly solved bounded least-squares problem, and the
Markov parameters of the model that made the data."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from mjsat import experiment, modal
from mjsat.control import lqg, mpc, spc
from mjsat.control.protocol import Context, build
from mjsat.linearize import OUTPUTS, modal_model
from mjsat.params import Params
from mjsat.plants.base import Measurement
from mjsat.scenarios import SENSOR_NOISE, make_scenario
from mjsat.spec import make_spec

MODEL = modal_model(Params(), 2)
TIP = OUTPUTS.index("tip_angle")


def reference_gains(model, config):
    """LQR and Kalman gains written out from the module docstring, with scipy's DARE."""
    A, B = model.A, model.B
    c = model.C[TIP : TIP + 1]
    P = scipy.linalg.solve_discrete_are(A, B, config.q * c.T @ c, np.array([[config.r]]))
    K = np.linalg.inv(config.r + B.T @ P @ B) @ B.T @ P @ A
    C = model.C[[OUTPUTS.index(n) for n in config.outputs]]
    V = np.diag([SENSOR_NOISE[n] ** 2 for n in config.outputs])
    W = config.process_noise**2 * B @ B.T + config.model_noise**2 * np.eye(model.size)
    S = scipy.linalg.solve_discrete_are(A.T, C.T, W, V)
    L = S @ C.T @ np.linalg.inv(C @ S @ C.T + V)
    return K, L, C


def measurement(model, x, k):
    return Measurement(k * model.dt, *(model.C @ x))


def test_modal_model_keeps_the_analytic_lowest_frequencies():
    omega = np.sort(np.abs(np.log(np.linalg.eigvals(modal_model(Params(), 3).A)) / 0.05))
    # Pairs of ±iω plus the rigid mode's two eigenvalues at 1 (|log| = 0).
    kept = np.unique(np.round(omega[omega > 1e-9], 9))
    # Exact ZOH of the FE modes: only the 20-element FE error is left (2e-5 at mode 3).
    np.testing.assert_allclose(kept, modal.frequencies(Params(), 3), rtol=1e-4)


def test_lqg_gains_are_scipys_dare_solutions():
    config = lqg.LQGConfig()
    d = lqg.design(MODEL, config)
    K, L, _ = reference_gains(MODEL, config)
    # Both come from the same DARE solver; only the algebra around it differs (1e-9).
    np.testing.assert_allclose(d.K, K, rtol=1e-9)
    np.testing.assert_allclose(d.L, L, rtol=1e-9, atol=1e-12)


def test_lqg_closed_loop_on_its_model_has_the_separation_principles_eigenvalues():
    config = lqg.LQGConfig()
    K, L, C = reference_gains(MODEL, config)
    A, B = MODEL.A, MODEL.B
    BK, LC = B @ K, L @ C
    I = np.eye(MODEL.size)
    # State (x_k, x̂_k|k−1): x̂_k = (I − LC) x̂_k|k−1 + LC x_k, u_k = −K x̂_k.
    M = np.block([[A - BK @ LC, -BK @ (I - LC)], [(A - BK) @ LC, (A - BK) @ (I - LC)]])
    expected = np.concatenate([np.linalg.eigvals(A - BK), np.linalg.eigvals((I - LC) @ A)])
    got = np.linalg.eigvals(M)
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expected), atol=1e-9)
    assert np.abs(got).max() < 1.0
    # The controller object, driving its own model, follows z_{k+1} = M z_k.
    controller = lqg.LQG(lqg.design(MODEL, config))
    controller.reset()
    x = np.random.default_rng(0).standard_normal(MODEL.size) * 1e-2
    z = np.concatenate([x, np.zeros(MODEL.size)])
    for k in range(200):
        tau = controller(measurement(MODEL, x, k), 0.0)
        x = A @ x + B[:, 0] * tau
        z = M @ z
        np.testing.assert_allclose(x, z[: MODEL.size], rtol=1e-9, atol=1e-12)


def test_mpc_without_bounds_is_the_lqr():
    d = lqg.design(MODEL, mpc.MPCConfig())
    for horizon, terminal, rtol in ((5, "lqr", 1e-11), (20, "lqr", 1e-11), (1000, "none", 1e-7)):
        H, F = mpc.condensed(d, horizon, terminal)
        first = np.linalg.solve(H, F)[0]
        # With the LQR's terminal weight the plan is the LQR's for any N; without it the
        # finite-horizon gain converges as |λ|^(2N), λ the slowest closed-loop pole
        # (ζω = 0.188 1/s: e^(−2·0.188·50 s) ≈ 7e-9 at N = 1000).
        np.testing.assert_allclose(first, d.K[0], rtol=rtol, atol=rtol * np.abs(d.K).max())


def test_mpc_run_without_bounds_equals_lqg_run():
    a = experiment.run(make_spec(controller="lqg", duration=20.0))
    b = experiment.run(make_spec(controller="mpc", duration=20.0))
    np.testing.assert_allclose(b.trajectory.torque, a.trajectory.torque, rtol=1e-8, atol=1e-9)


def bounded_reference(d, horizon, e, lo, hi):
    """The bounded plan by exact bounded least squares (scipy's BVLS), from the
    model's simulated unit responses: independent of mpc.condensed."""
    A, B, N = d.model.A, d.model.B[:, 0], horizon
    c = np.sqrt(d.q) * d.tip
    chol = np.linalg.cholesky(d.P).T

    def residual_rows(u):
        x, rows = e.copy(), []
        for i in range(N):
            x = A @ x + B * u[i]
            rows.append(c @ x if i < N - 1 else None)
        return np.concatenate([np.array(rows[:-1]), chol @ x, np.sqrt(d.r) * u])

    base = residual_rows(np.zeros(N))
    J = np.column_stack([residual_rows(np.eye(N)[j]) - base for j in range(N)])
    res = scipy.optimize.lsq_linear(J, -base, bounds=(lo, hi), method="bvls", tol=1e-14)
    assert res.success
    return res.x


@pytest.mark.parametrize("horizon", [20, 100])
def test_mpc_with_active_bounds_matches_an_exactly_solved_qp(horizon):
    d = lqg.design(MODEL, mpc.MPCConfig())
    e = -0.1 * d.x_unit  # at rest, 0.1 rad short of the reference
    ref = bounded_reference(d, horizon, e, -0.5, 0.5)
    assert np.abs(ref).max() == pytest.approx(0.5)
    exact = mpc.MPC(d, horizon=horizon, bounds=(-0.5, 0.5))
    plan = exact.plan(np.zeros(MODEL.size), 0.1)
    stats = exact.qp.stats
    assert stats.qp == 1 and stats.fallbacks == 0  # a bound was active: the active set
    # Both exact (cond(H) = 1e3): the plans agree to round-off (measured 1e-16 N·m).
    np.testing.assert_allclose(plan, ref, atol=1e-12)
    osqp = mpc.MPC(d, horizon=horizon, bounds=(-0.5, 0.5), solver="osqp")
    # OSQP's eps 1e-7 on a problem of Hessian scale ~1e2: inputs to ~1e-6 N·m.
    np.testing.assert_allclose(osqp.plan(np.zeros(MODEL.size), 0.1), ref, atol=2e-6)
    assert osqp.qp.stats.qp == 1 and osqp.qp.stats.iterations == 0


def test_mpc_saturation_run_counts_its_solves():
    r = experiment.run(make_spec(controller="mpc", scenario="saturation", duration=20.0))
    diag = r.diagnostics
    assert diag["solves_qp"] > 0 and diag["solver_iterations"] >= diag["solves_qp"]
    assert diag["solver_fallbacks"] == diag["solver_approximate"] == diag["solver_failures"] == 0
    assert r.metrics["max_torque"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="MPC solver 'exact'.*valid choices: active_set, osqp"):
        make_spec(controller="mpc", **{"config.solver": "exact"})


def test_spc_predictor_reproduces_the_markov_parameters_of_noise_free_data():
    hold = 3
    A = np.linalg.matrix_power(MODEL.A, hold)
    B = sum(np.linalg.matrix_power(MODEL.A, i) for i in range(hold)) @ MODEL.B[:, 0]
    c = MODEL.C[TIP]
    # Closed-loop PD data with a random dither: noise-free, persistently exciting.
    rng = np.random.default_rng(1)
    hub = MODEL.C[OUTPUTS.index("hub_angle")]
    rate = MODEL.C[OUTPUTS.index("hub_rate")]
    x, u, y = np.zeros(MODEL.size), [], []
    for _ in range(800):
        tau = -20.0 * (hub @ x) - 200.0 * (rate @ x) + rng.standard_normal()
        x = A @ x + B * tau
        u.append(tau)
        y.append(c @ x)
    theta = spc.predictor(np.array(u), np.array(y), t_ini=20, horizon=10)
    markov = np.array([c @ np.linalg.matrix_power(A, m) @ B for m in range(10)])
    toeplitz = scipy.linalg.toeplitz(markov, np.zeros(10))
    # Order 6 <= T_ini: the predictor is exact up to the least squares' round-off.
    np.testing.assert_allclose(theta[:, 40:], toeplitz, atol=1e-9 * np.abs(markov).max())


def test_spc_runs_on_deepcs_own_data_set():
    fields = {"duration": 10.0, "data.samples": 600, "data.pulse_duration": 60.0}
    a = experiment.run(make_spec(controller="spc", **fields))
    b = experiment.run(make_spec(controller="deepc", **fields))
    assert a.diagnostics["data_samples"] == b.diagnostics["data_samples"] == 600
    assert a.diagnostics["sample_period"] == b.diagnostics["sample_period"]
    assert a.metrics["cost"] < 2 * b.metrics["cost"]


def test_oracle_designs_on_the_true_plant_and_the_default_on_the_assumed():
    spec = make_spec(controller="mpc", scenario="uncertainty")
    scenario = make_scenario("uncertainty")
    context = experiment.make_context(spec, scenario)
    plain = build("mpc", context, spec.config)
    oracle = build("mpc", context, spec.config.__class__(oracle=True))
    assert plain.design.model.params == scenario.assumed_params
    assert oracle.design.model.params == scenario.plant_params != scenario.assumed_params


def test_context_without_true_parameters_refuses_the_oracle():
    context = Context(control_period=0.05, torque_limit=None, reference=0.1, assumed=Params())
    with pytest.raises(ValueError, match="no oracle model"):
        context.oracle_model(2)
    with pytest.raises(ValueError, match="cannot collect"):
        context.collect()


def test_bad_baseline_configs_are_named():
    with pytest.raises(ValueError, match="mpc config field 'horizn'.*did you mean 'horizon'"):
        make_spec(controller="mpc", **{"config.horizn": 3})
    with pytest.raises(ValueError, match="LQG output 'tip'"):
        make_spec(controller="lqg", **{"config.outputs": ["tip"]})
    with pytest.raises(ValueError, match="SPC t_ini=0"):
        make_spec(controller="spc", **{"config.t_ini": 0})
