import time

import numpy as np
import pytest
import scipy.signal

from mjsat.control.deepc import DeePC, DeePCProblem, turning_point
from mjsat.control.hankel import Dataset, hankel, numerical_rank
from mjsat.errors import DataError, ParameterError
from mjsat.params import Params
from mjsat.plants.base import Measurement
from mjsat.plants.fe import FEModel
from mjsat.spec import DeePCConfig

DT = 0.5


def make(data, control_dt, osqp_settings=None, **config):
    """A DeePC controller with these config fields (a fresh build)."""
    return DeePC.build(data, control_dt, DeePCConfig(**config), osqp_settings)


#: A short DeePC (T_ini = N = 10 samples) that starts from rest.
FROM_REST = dict(t_ini=10, horizon=10, start="rest")


def at_rest(ctrl, steps=5):
    """The torques [N·m] of ``ctrl`` over ``steps`` control periods of DT s of a plant
    that stays at rest, the reference 0.1 rad."""
    return [ctrl(Measurement(k * DT, 0, 0, 0, 0.0, 0, 0), 0.1) for k in range(steps)]


def lti(segments=2, dt=DT):
    """An exactly (ZOH) discretized FE hub-beam model with output
    θ + y(L)/L (the linearized tip angle): (Ad, Bd, C), state size n."""
    params = Params(segments=segments)
    model = FEModel.build(params)
    A, B = model.state_space()
    n = model.size
    C = np.zeros((1, 2 * n))
    C[0, n - 1] = 1.0
    C[0, n - 3] = 1.0 / params.L  # tip deflection w_n
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, np.zeros((1, 1))), dt, method="zoh")
    return Ad, Bd, C


def simulate_lti(sys, u, x0=None):
    Ad, Bd, C = sys
    x = np.zeros(Ad.shape[0]) if x0 is None else x0.copy()
    y = np.empty(u.size)
    for k, uk in enumerate(u):
        x = Ad @ x + Bd[:, 0] * uk
        y[k] = C[0] @ x  # output at the end of the sample (mjsat.collection convention)
    return y, x


def lti_data(T=400, seed=0, segments=2):
    sys = lti(segments)
    u = np.random.default_rng(seed).standard_normal(T)
    y, _ = simulate_lti(sys, u)
    return sys, Dataset(u, y, DT, {})


def test_hankel_entries():
    H = hankel(np.arange(6.0), 3)
    assert H.tolist() == [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]]
    with pytest.raises(DataError):
        hankel(np.arange(3.0), 5)


def test_fundamental_lemma():
    # n = 2 (2 segments + 1) = 10 states; L = 20: rank [U; Y] = L + n = 30 < 40
    # rows, and a fresh trajectory of length L lies in the range of H.
    sys, data = lti_data(T=400)
    n, L = sys[0].shape[0], 20
    H = np.vstack([hankel(data.u, L), hankel(data.y, L)])
    assert numerical_rank(H, 1e-10) == L + n
    rng = np.random.default_rng(5)
    x0 = rng.standard_normal(n) * 0.1
    u = rng.standard_normal(L)
    y, _ = simulate_lti(sys, u, x0)
    w = np.concatenate([u, y])
    g, *_ = np.linalg.lstsq(H, w, rcond=None)
    assert np.linalg.norm(H @ g - w) < 1e-8 * np.linalg.norm(w)
    # ... and a sequence that is not a trajectory does not.
    w_bad = w.copy()
    w_bad[L + 5] += 0.1
    g, *_ = np.linalg.lstsq(H, w_bad, rcond=None)
    assert np.linalg.norm(H @ g - w_bad) > 1e-3 * np.linalg.norm(w_bad)


def _kkt_plan(ctrl, u_ini, y_ini, reference):
    """The equality-constrained QP solved in closed form (no OSQP)."""
    P = ctrl.P
    q = -2 * (
        ctrl.q * ctrl.Yf.T @ np.full(ctrl.horizon, reference) + ctrl.lambda_y * ctrl.Yp.T @ y_ini
    )
    A = ctrl.Up
    m, n = A.shape
    K = np.block([[P, A.T], [A, np.zeros((m, m))]])
    g = np.linalg.solve(K, np.concatenate([-q, u_ini]))[:n]
    return ctrl.Uf @ g


def test_reduced_and_full_deepc_agree():
    sys, data = lti_data(T=300)
    tight = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True}
    reduced = make(data, DT, t_ini=10, horizon=10, rank="full", osqp_settings=tight)
    full = make(data, DT, t_ini=10, horizon=10, rank="none", osqp_settings=tight)
    assert reduced.problem.rank_kept == numerical_rank(
        np.vstack([hankel(data.u, 20), hankel(data.y, 20)]), 1e-13
    )
    assert full.problem.rank_kept == 300 - 20 + 1
    rng = np.random.default_rng(3)
    u = rng.standard_normal(60)
    y, _ = simulate_lti(sys, u, rng.standard_normal(sys[0].shape[0]) * 0.05)
    for k in (10, 30, 50):
        u_ini, y_ini = u[k - 10 : k], y[k - 10 : k]
        a = reduced.plan(u_ini, y_ini, 0.1)
        b = full.plan(u_ini, y_ini, 0.1)
        c = _kkt_plan(full.problem, u_ini, y_ini, 0.1)
        assert np.abs(a - b).max() < 1e-6
        assert np.abs(b - c).max() < 1e-6
    assert reduced.solver_failures == full.solver_failures == 0


def test_problem_solve_is_the_kkt_optimum_without_a_controller():
    # Build once, then solve for several pasts: each plan is the closed-form
    # optimum of the equality-constrained QP (its KKT system), and the build
    # does not depend on the order of the solves.
    sys, data = lti_data(T=300)
    tight = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True}
    problem = DeePCProblem(data, DT, DeePCConfig(t_ini=10, horizon=10), tight)
    rng = np.random.default_rng(11)
    pasts = [
        (rng.standard_normal(10), rng.standard_normal(10), rng.uniform(-1, 1)) for _ in range(4)
    ]
    plans = [problem.solve(*past) for past in pasts]
    for past, plan in zip(pasts, plans, strict=True):
        np.testing.assert_allclose(plan, _kkt_plan(problem, *past), atol=1e-6)
    assert problem.stats.solves == 4 and problem.stats.solve_time > 0
    problem.reset()
    assert problem.stats.solves == 0
    np.testing.assert_allclose(problem.solve(*pasts[2]), plans[2], atol=1e-7)


def test_deepc_tracks_on_lti_model():
    # Closed loop on the exact LTI model: the tip angle reaches the reference.
    sys, data = lti_data(T=400)
    # (lambda_g small against this data's scale: the l2 penalty biases the
    # steady state in proportion to lambda_g.)
    ctrl = make(data, DT, t_ini=20, horizon=20, start="rest", lambda_g=1.0)
    Ad, Bd, C = sys
    x = np.zeros(Ad.shape[0])
    y = 0.0
    for k in range(200):
        m = Measurement(k * DT, 0.0, 0.0, 0.0, y, 0.0, 0.0)
        tau = ctrl(m, 0.1)
        x = Ad @ x + Bd[:, 0] * tau
        y = float(C[0] @ x)
    assert y == pytest.approx(0.1, abs=2e-3)
    assert ctrl.solver_failures == 0


def test_not_persistently_exciting_data_raise():
    data = Dataset(np.ones(400), np.linspace(0, 1, 400), DT, {})
    with pytest.raises(DataError, match=r"rank H_40\(u\) = 1, needed 40"):
        make(data, DT)
    with pytest.raises(DataError, match="too few"):
        make(Dataset(np.random.default_rng(0).standard_normal(100), np.zeros(100), DT, {}), DT)


def test_solver_failure_falls_back_and_is_counted():
    sys, data = lti_data(T=300)
    stopped = {"max_iter": 1, "eps_abs": 1e-12, "eps_rel": 1e-12}
    ctrl = make(data, DT, **FROM_REST, solver="osqp", osqp_settings=stopped)
    torques = at_rest(ctrl)
    assert all(np.isfinite(torques))
    assert ctrl.solver_failures == 5 and torques == [0.0] * 5
    assert ctrl.diagnostics()["solver_failures"] == 5


def test_torque_bounds_hold():
    sys, data = lti_data(T=300)
    free = make(data, DT, **FROM_REST)
    u0 = free.plan(np.zeros(10), np.zeros(10), 0.1)
    bound = 0.5 * np.abs(u0).max()
    ctrl = make(data, DT, **FROM_REST, torque_bounds=(-bound, bound))
    plan = ctrl.plan(np.zeros(10), np.zeros(10), 0.1)
    assert np.abs(plan).max() <= bound * (1 + 1e-4)
    assert np.abs(plan).max() == pytest.approx(bound, rel=1e-3)
    with pytest.raises(ParameterError):
        make(data, DT, torque_bounds=(1.0, -1.0))


def test_turning_point():
    assert turning_point(np.array([10.0, 9.0, 8.0, 7.5, 1e-5, 1e-6, 5e-7])) == 4
    assert turning_point(np.array([3.0, 2.0])) == 2


def test_bad_settings():
    sys, data = lti_data(T=300)
    for kw in (
        dict(rank="half"),
        dict(rank=10**6),
        dict(start="later"),
        dict(t_ini=0),
        dict(lambda_g=-1.0),
    ):
        with pytest.raises(ParameterError):
            make(data, DT, **{"t_ini": 10, "horizon": 10, **kw})
    with pytest.raises(ParameterError, match="multiple"):
        make(data, 0.3, t_ini=10, horizon=10)


def test_paper_size_problem_and_solve_time():
    # The paper's size: T = 4000, L = 40 -> H is 80 x 3961, reduced to 80 x 80.
    rng = np.random.default_rng(0)
    sys = lti(segments=20)
    u = rng.standard_normal(4000)
    y, _ = simulate_lti(sys, u)
    ctrl = make(Dataset(u, y, DT, {}), DT)
    assert ctrl.problem.hankel_shape == (80, 3961) and ctrl.problem.rank_kept == 80
    t0 = time.perf_counter()
    for k in range(50):
        ctrl.plan(u[k : k + 20], y[k : k + 20], 0.1)
    per_solve = (time.perf_counter() - t0) / 50
    assert ctrl.solver_failures == 0 and per_solve < 0.02


def test_linear_solver_equals_osqp_and_refuses_bounds():
    """Without inequalities the QP's optimum is a linear map (solver='linear')."""
    sys, data = lti_data(T=300)
    a, b = make(data, DT, **FROM_REST), make(data, DT, solver="linear", **FROM_REST)
    rng = np.random.default_rng(3)
    for _ in range(5):
        u_ini, y_ini, r = rng.standard_normal(10), rng.standard_normal(10), rng.uniform(-1, 1)
        np.testing.assert_allclose(
            b.plan(u_ini, y_ini, r), a.plan(u_ini, y_ini, r), rtol=1e-5, atol=1e-7
        )
    with pytest.raises(ParameterError, match="torque_bounds"):
        make(data, DT, solver="linear", torque_bounds=(-1.0, 1.0), **FROM_REST)
    with pytest.raises(ParameterError, match="valid choices: auto, osqp, linear"):
        make(data, DT, solver="qpoases", **FROM_REST)


TIGHT = {"eps_abs": 1e-11, "eps_rel": 1e-11, "polishing": True, "max_iter": 200000}


def _pasts(count, seed=3, t_ini=10):
    rng = np.random.default_rng(seed)
    return [
        (rng.standard_normal(t_ini), rng.standard_normal(t_ini), rng.uniform(-1, 1))
        for _ in range(count)
    ]


def test_auto_equals_osqp_with_and_without_active_bounds():
    sys, data = lti_data(T=300)
    kw = dict(t_ini=10, horizon=10)
    pasts = _pasts(12)
    free = DeePCProblem(data, DT, DeePCConfig(**kw))
    peaks = [np.abs(free.solve(*past)).max() for past in pasts]
    bound = float(np.median(peaks))  # about half the plans break it
    for bounds in (None, (-bound, bound)):
        auto = DeePCProblem(data, DT, DeePCConfig(torque_bounds=bounds, **kw), TIGHT)
        osqp = DeePCProblem(data, DT, DeePCConfig(solver="osqp", torque_bounds=bounds, **kw), TIGHT)
        for past in pasts:
            a, b = auto.solve(*past), osqp.solve(*past)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max())
            if bounds:
                assert np.abs(a).max() <= bound
        stats = auto.stats
        if bounds is None:
            assert (stats.exact, stats.qp) == (12, 0)
        else:
            assert stats.qp == sum(p > bound for p in peaks) and 0 < stats.qp < 12
            assert stats.exact == 12 - stats.qp


def test_exact_path_is_the_unconstrained_optimum():
    # The KKT conditions of min ½gᵀPg + qᵀg s.t. U_p g = u_ini, solved here
    # independently (least squares on the KKT system): the exact path's plan
    # is U_f g* and g*'s residual vanishes.
    sys, data = lti_data(T=300)
    problem = DeePCProblem(data, DT, DeePCConfig(t_ini=10, horizon=10))
    P, Up = problem.P, problem.Up
    n, m = P.shape[0], Up.shape[0]
    K = np.block([[P, Up.T], [Up, np.zeros((m, m))]])
    for u_ini, y_ini, r in _pasts(5, seed=8):
        q = -2 * (
            problem.q * problem.Yf.T @ np.full(10, r) + problem.lambda_y * problem.Yp.T @ y_ini
        )
        rhs = np.concatenate([-q, u_ini])
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        g, nu = sol[:n], sol[n:]
        assert np.linalg.norm(P @ g + q + Up.T @ nu) <= 1e-9 * np.linalg.norm(q)
        assert np.linalg.norm(Up @ g - u_ini) <= 1e-9 * np.linalg.norm(u_ini)
        plan = problem.solve(u_ini, y_ini, r)
        np.testing.assert_allclose(plan, problem.Uf @ g, rtol=0, atol=1e-9 * np.abs(plan).max())
    assert problem.stats.exact == 5 and problem.stats.qp == 0


def test_auto_failure_on_an_active_bound_step_is_handled():
    # OSQP stopped after one iteration (injected through osqp_settings): the
    # steps whose exact plan keeps the bounds are unaffected, those that need
    # the QP fall back to the previous plan (finite torque) and are counted.
    sys, data = lti_data(T=300)
    free = DeePCProblem(data, DT, DeePCConfig(t_ini=10, horizon=10))
    peak = np.abs(free.solve(np.zeros(10), np.zeros(10), 0.1)).max()
    bounds = (-0.5 * peak, 0.5 * peak)
    ctrl = make(data, DT, **FROM_REST, torque_bounds=bounds, osqp_settings={"max_iter": 1})
    torques = at_rest(ctrl)
    assert all(np.isfinite(torques)) and torques == [0.0] * 5
    diagnostics = ctrl.diagnostics()
    assert diagnostics["solver_failures"] == 5 == diagnostics["solves_qp"]
    assert diagnostics["solves_exact"] == 0
    pasts = _pasts(12)
    plans = [free.solve(*past) for past in pasts]
    bound = float(np.median([np.abs(p).max() for p in plans]))
    failing = DeePCProblem(
        data, DT, DeePCConfig(t_ini=10, horizon=10, torque_bounds=(-bound, bound)), {"max_iter": 1}
    )
    for past, plan in zip(pasts, plans, strict=True):
        got = failing.solve(*past)
        if np.abs(plan).max() <= bound:
            np.testing.assert_array_equal(got, plan)
        else:
            assert got is None
    assert failing.stats.exact == 6 and failing.stats.qp == 6


def test_identical_builds_are_shared_and_reset_restores_a_run():
    from mjsat.control.deepc import clear_build_cache

    sys, data = lti_data(T=300)
    clear_build_cache()
    config = DeePCConfig(t_ini=10, horizon=10, torque_bounds=(-0.2, 0.2))
    a = DeePCProblem(data, DT, config)
    b = DeePCProblem(data, DT, config.replace(solver="osqp"))
    assert b.P is a.P and b.Uf is a.Uf  # one build of the matrices
    c = DeePCProblem(Dataset(data.u.copy(), data.y, DT, {}), DT, config)
    assert c.P is not a.P  # another data set: built afresh ...
    np.testing.assert_array_equal(c.P, a.P)  # ... to the same matrices
    pasts = _pasts(4)
    first = [a.solve(*past) for past in pasts]
    a.reset()
    np.testing.assert_array_equal(np.array([a.solve(*past) for past in pasts]), np.array(first))


def test_auto_without_free_inputs_solves_as_osqp():
    # r < T_ini + N: U_p g = u_ini leaves the planned inputs too few degrees
    # of freedom and the KKT system is (nearly) singular; auto then solves
    # with OSQP, exactly as osqp does, and linear refuses.
    sys, data = lti_data(T=300)
    kw = dict(t_ini=10, horizon=10, rank=15)
    auto = DeePCProblem(data, DT, DeePCConfig(**kw))
    osqp = DeePCProblem(data, DT, DeePCConfig(solver="osqp", **kw))
    assert not auto.exact and auto.describe()["exact_map"] is False
    for past in _pasts(3):
        np.testing.assert_array_equal(auto.solve(*past), osqp.solve(*past))
    assert auto.stats.qp == 3 and auto.stats.exact == 0
    with pytest.raises(ParameterError, match="rank=15 keeps 15"):
        DeePCProblem(data, DT, DeePCConfig(solver="linear", **kw))
    assert DeePCProblem(data, DT, DeePCConfig(t_ini=10, horizon=10, rank=20)).exact
