import numpy as np
import pytest

from mjsat.control.lyapunov import (
    Lyapunov,
    LyapunovGains,
    admissible_gains,
    conditions,
    control_law,
    k2_bound,
    paper_construction,
)
from mjsat.errors import ParameterError, SimulationError
from mjsat.experiment import run as run_spec
from mjsat.params import Params
from mjsat.plants.base import Measurement
from mjsat.plants.fe import FEModel
from mjsat.spec import make_spec


def run(plant, controller, scenario, **fields):
    """The trajectory of experiment.run for the spec of these fields."""
    return run_spec(
        make_spec(plant=plant, controller=controller, scenario=scenario, **fields)
    ).trajectory


PAPER = LyapunovGains()


def test_law_as_printed():
    # tau = (-EI yxx + a2 yxxt - a1 a2 th_t) - EI/a2 th_t - k1 Delta
    #       + k2 (J th_t + a2 yxx - a1 a2 e), Delta = J th_t + a2 (-yxx + a1 e)
    e, tht, yxx, yxxt = 0.02, -0.003, 0.004, -0.001
    EI, J, a1, a2, k1, k2 = 120.0, 400.0, 0.0428, 3000.0, 0.1, 2.1e-10
    delta = J * tht + a2 * (-yxx + a1 * e)
    expected = (
        -EI * yxx
        + a2 * yxxt
        - a1 * a2 * tht
        - EI / a2 * tht
        - k1 * delta
        + k2 * (J * tht + a2 * yxx - a1 * a2 * e)
    )
    assert control_law(PAPER, EI, J, e, tht, yxx, yxxt) == pytest.approx(expected, rel=1e-14)
    m = Measurement(1.0, 0.1 + e, tht, 0.0, 0.0, yxx, yxxt)
    assert Lyapunov(Params())(m, 0.1) == pytest.approx(expected, rel=1e-14)


def test_uses_assumed_parameters_not_the_plants():
    m = Measurement(0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0)
    nominal = Lyapunov(Params())(m, 0.1)
    heavy = Lyapunov(Params(J=800.0))(m, 0.1)
    assert heavy - nominal == pytest.approx(-PAPER.k1 * 400.0 * 0.01 + PAPER.k2 * 400 * 0.01)
    traj = run("fe", "lyapunov", "uncertainty", duration=1.0)
    assert traj.settings["assumed_J"] == 400.0 and traj.settings["plant_params"]["J"] == 800.0
    assert traj.settings["plant_params"]["rho"] == 40.0


def test_paper_gains_are_admissible():
    # The paper's own route (Appendix B): a4 = 2 k2 a1 a2^2 / EI, a3 = 2 k2 a2^2 / (L EI).
    found = paper_construction(PAPER)
    assert found is not None
    assert found["a3"] == pytest.approx(6.3e-6) and found["a4"] == pytest.approx(1.3482e-6)
    assert found["delta_min"] == pytest.approx(9.845e-5, rel=1e-3)
    assert found["delta_max"] == pytest.approx(0.0288, rel=1e-6)
    for delta in (1.1 * found["delta_min"], 0.01, 0.9 * found["delta_max"]):
        for eta in (1e-3, 1.0, 1e3):
            assert admissible_gains(PAPER, found["a3"], found["a4"], delta, eta)
    # Outside the delta interval a condition fails.
    assert not admissible_gains(PAPER, found["a3"], found["a4"], 1.1 * found["delta_max"], 1.0)
    assert not admissible_gains(PAPER, found["a3"], found["a4"], 0.9 * found["delta_min"], 1.0)
    # Another admissible point off the paper's route, by hand: eta large.
    assert admissible_gains(PAPER, 1e-5, 2e-6, 0.01, 100.0)


def test_k2_matches_the_papers_bound():
    # k2 = 2.1e-10 is 1 % of the bound at delta = 0.01, and a1 = 0.0428 is
    # below (1 - L delta) / (4 L) = 0.0475 there.
    assert k2_bound(PAPER.a1, PAPER.a2, 0.01) * 0.01 == pytest.approx(2.1e-10, rel=2e-3)
    assert PAPER.a1 < (1 - 5 * 0.01) / 20


def test_inadmissible_gains_are_rejected():
    # a2 so large that J EI / a2 < rho L^2 a3 / (2 delta) for any delta in (0, 1/L).
    big = LyapunovGains(a2=3e6)
    assert paper_construction(big) is None
    c = conditions(PAPER, 0.5, 0.1, 0.01, 1.0)
    assert c["c1_kinetic"] < 0 and not admissible_gains(PAPER, 0.5, 0.1, 0.01, 1.0)
    with pytest.raises(ParameterError):
        LyapunovGains(a1=0.0)
    with pytest.raises(ParameterError, match="sensor"):
        Lyapunov(curvature="guess")


def _closed_loop(params, EI=120.0, J=400.0):
    model = FEModel.build(params)
    A, B = model.state_space()
    n, g, r = model.size, PAPER, model.root_curvature_row
    K = np.zeros(2 * n)
    K[:n] += (-EI + g.k1 * g.a2 + g.k2 * g.a2) * r
    K[n:] += g.a2 * r
    K[2 * n - 1] += -g.a1 * g.a2 - EI / g.a2 - g.k1 * J + g.k2 * J
    K[n - 1] += -(g.k1 + g.k2) * g.a1 * g.a2
    return A + B @ K[None, :]


def test_continuous_law_matches_its_rigid_limit():
    # Rigid limit: EI y_xx(0) = -(rho L^3 / 3) theta_tt, so the law gives
    # a2 b s^3 + (J + (k1 + k2) a2 b) s^2 + D s + P = 0 with b = rho L^3 / (3 EI).
    p, g = Params(), PAPER
    beam = p.rho * p.L**3 / 3 / p.EI
    D = g.a1 * g.a2 + p.EI / g.a2 + g.k1 * p.J - g.k2 * p.J
    cubic = np.roots(
        [g.a2 * beam, p.J + (g.k1 + g.k2) * g.a2 * beam, D, (g.k1 + g.k2) * g.a1 * g.a2]
    )
    poles = np.linalg.eigvals(_closed_loop(p))
    assert poles.real.max() < 1e-8  # stable (the highest FE mode is undamped)
    slow = sorted(poles, key=abs)[:3]
    for root in cubic:
        assert min(abs(s - root) for s in slow) < 0.05 * abs(root)
    # The dominant pair: -0.0087 +- 0.076j, i.e. settling in ~4/0.0087 s.
    dominant = max(slow, key=lambda s: s.real)
    assert dominant.real == pytest.approx(-0.0087, rel=0.02)


def test_printed_law_diverges_under_the_papers_hold():
    with pytest.raises(SimulationError, match="diverged"):
        run("fe", "lyapunov", "nominal", duration=60.0, **{"config.curvature": "sensor"})


@pytest.mark.parametrize("curvature", ["hub_balance", "difference"])
def test_curvature_estimates_track_the_sensor(curvature):
    # Under a slow smooth motion (the law without root terms) the estimates
    # of y_xx(0) follow the FE shape-function value: hub balance to 3 %
    # (a different discretization of the same moment), difference exactly.
    traj = run("fe", "lyapunov", "nominal", duration=20.0, **{"config.curvature": "none"})
    ctrl = Lyapunov(Params(), curvature=curvature)
    est = []
    for k in range(len(traj)):
        m = Measurement(
            traj.time[k],
            traj.hub_angle[k],
            traj.hub_rate[k],
            traj.tip_deflection[k],
            traj.tip_angle[k],
            traj.root_curvature[k],
            traj.root_curvature_rate[k],
        )
        ctrl._previous_torque = traj.torque[k - 1] if k else 0.0
        est.append(ctrl._root(m))
        ctrl._previous = m
    est = np.array(est)
    window = slice(40, None)
    scale = np.abs(traj.root_curvature[window]).max()
    tol = 0.03 if curvature == "hub_balance" else 1e-12
    if curvature == "hub_balance":
        # The estimate is the average over the last period: compare with the
        # midpoint of the sensor's values.
        ref = 0.5 * (traj.root_curvature[39:-1] + traj.root_curvature[40:])
    else:
        ref = traj.root_curvature[window]
    assert np.abs(est[window, 0] - ref).max() < tol * scale + 1e-15
    if curvature == "difference":
        # its rate: the backward difference of the sensor over one period
        rate = np.diff(traj.root_curvature) / Params().control_dt
        assert est[window, 1] == pytest.approx(rate[39:], rel=1e-9, abs=1e-15)
