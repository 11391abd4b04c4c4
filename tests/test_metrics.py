import numpy as np
import pytest

from mjsat import experiment, metrics
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS
from mjsat.trajectory import Trajectory


def make(y, torque=None, ref=0.1, dt=0.05):
    y = np.asarray(y, dtype=float)
    k = y.size
    zeros = np.zeros(k)
    # The hub and the tip at angle y, every other measured signal 0.
    signals = {name: zeros for name in MEASUREMENT_FIELDS[1:]}
    return Trajectory(
        time=np.arange(k) * dt,
        **{**signals, "hub_angle": y, "tip_angle": y},
        torque=zeros if torque is None else np.asarray(torque, float),
        reference=np.full(k, ref),
        beam_points=np.zeros((k, 2, 3)),
        params=Params(),
    )


def test_cost_is_the_papers_sum():
    traj = make([0.0, 0.05, 0.1], torque=[2.0, -1.0, 0.0])
    expected = 1000 * (0.1**2 + 0.05**2 + 0) + 0.25e-3 * (4 + 1)
    assert metrics.cost(traj) == pytest.approx(expected, rel=1e-12)


def test_settling_time_is_last_exit_from_band():
    # band is 2 % of the 0.1 step: |e| <= 0.002
    y = [0.0, 0.05, 0.099, 0.1025, 0.0999, 0.1001, 0.1]
    assert metrics.settling_time(make(y)) == pytest.approx(4 * 0.05)
    assert metrics.settling_time(make([0.0, 0.05, 0.09])) is None
    assert metrics.settling_time(make([0.1, 0.1], ref=0.1)) == 0.0


def test_settling_without_a_step_uses_the_largest_excursion():
    # regulation: r = y_0; the band is 2 % of max |y − r| = 0.01
    y = [0.1, 0.11, 0.09, 0.1001, 0.1, 0.1]
    assert metrics.settling_time(make(y, ref=0.1)) == pytest.approx(3 * 0.05)
    assert metrics.settling_time(make([0.1, 0.1, 0.12], ref=0.1)) is None  # drifting away


def test_overshoot():
    assert metrics.overshoot(make([0.0, 0.12, 0.1])) == pytest.approx(0.2)
    assert metrics.overshoot(make([0.0, 0.05, 0.1])) == 0.0


def test_exponential_approach_settles_at_analytic_time():
    # y = r (1 − e^{−t/τ}) leaves the 2 % band at t = τ ln 50.
    t = np.arange(0, 100, 0.05)
    y = 0.1 * (1 - np.exp(-t / 5.0))
    s = metrics.settling_time(make(y))
    assert s == pytest.approx(5.0 * np.log(50), abs=0.05)


def test_tail_rms_is_the_residual_vibration_of_the_last_30_s():
    # 150 s: a decaying transient, then a 2.3 rad/s ringing of amplitude A over
    # the last 30 s (a whole number of periods there: RMS A / sqrt 2).
    dt, A = 0.05, 3e-4
    t = np.arange(3000) * dt
    w = 2 * np.pi / (30.0 / 11)  # 11 periods in 30 s
    ring = np.where(t >= 120.0, A * np.sin(w * (t - 120.0)), 0.5 * np.exp(-t))
    traj = make(np.zeros(3000), torque=2 * ring)
    traj.tip_deflection = ring
    assert metrics.tail_rms(traj, "tip_deflection") == pytest.approx(A / np.sqrt(2), rel=1e-6)
    assert metrics.tail_rms(traj, "torque") == pytest.approx(2 * A / np.sqrt(2), rel=1e-6)
    summary = metrics.summary(traj)
    assert summary["tip_rms_tail"] == metrics.tail_rms(traj, "tip_deflection")
    assert summary["torque_rms_tail"] == metrics.tail_rms(traj, "torque")
    # a run shorter than the window: the whole run
    short = make(np.zeros(4), torque=[1.0, -1.0, 1.0, -1.0])
    assert metrics.tail_rms(short, "torque") == 1.0


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"EI": 240.0, "J": 200.0, "rho": 10.0},  # a corner of the robustness box
    ],
)
def test_modal_energy_is_the_fe_models_own_modal_energy(params):
    """The residual modal energy from the recorded beam points (analytic
    continuous modes) against the FE state projected on the FE model's own
    eigenvectors, in free vibration after an impulse.  The trapezoidal rule
    (rho_inf = 1) conserves each mode's energy, and 10 substeps make its
    period error (ωh)²/12 negligible, so the tail mean is the final energy;
    what is left is Simpson's rule on 21 points and the FE discretization:
    3e-4 relative on the third mode here, so 1e-3."""
    import scipy.linalg

    from mjsat.control import build_controller
    from mjsat.linearize import fe_continuous
    from mjsat.plants.fe import FEPlant
    from mjsat.spec import NoneConfig

    p = Params(rho_inf=1.0, fe_substeps=10, **params)
    plant = FEPlant(p)
    plant.reset()
    traj = experiment.simulate(
        plant, build_controller(NoneConfig(), p, None, None), 60.0, reference=0.0, impulse=20.0
    )
    model = fe_continuous(p)
    omega2, phi = scipy.linalg.eigh(model.K, model.M)
    n = model.M.shape[0]
    state = plant.state
    eta, rate = phi.T @ model.M @ state[:n], phi.T @ model.M @ state[n : 2 * n]
    fe_energy = 0.5 * (rate**2 + np.abs(omega2) * eta**2)[1:4]
    np.testing.assert_allclose(metrics.modal_energy_tail(traj), fe_energy, rtol=1e-3)
    # most of the impulse's elastic energy is in the modes kept
    assert fe_energy.sum() > 0.99 * (0.5 * (rate**2 + np.abs(omega2) * eta**2))[1:].sum()


def test_modal_energy_of_a_rigid_rotation_is_zero():
    """A hub turning with a straight appendage excites no flexible mode: the
    rigid rotation is orthogonal to them (and the hub frame removes it)."""
    p = Params()
    K = 200
    t = np.arange(K) * p.control_dt
    theta = 0.3 * t
    xs = np.linspace(0.0, p.L, 21)
    points = np.zeros((K, 21, 3))
    points[:, :, 0] = np.cos(theta)[:, None] * xs
    points[:, :, 1] = np.sin(theta)[:, None] * xs
    zeros = np.zeros(K)
    traj = Trajectory(t, theta, zeros + 0.3, zeros, theta, zeros, zeros, zeros, zeros, points, p)
    np.testing.assert_allclose(metrics.modal_energy_tail(traj), 0.0, atol=1e-20)
