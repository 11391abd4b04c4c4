import numpy as np
import pytest

from mjsat.control.pd import PD
from mjsat.errors import ParameterError
from mjsat.experiment import simulate
from mjsat.params import Params
from mjsat.plants.base import Measurement
from mjsat.plants.fe import FEModel, FEPlant
from tests.support import OTHER_PARAMS


def _meas(theta, rate, tip=0.0):
    return Measurement(0.0, theta, rate, 0.0, tip, 0.0, 0.0)


def test_pd_law():
    pd = PD(kp=20.0, kd=200.0)
    assert pd(_meas(0.03, -0.01), 0.1) == pytest.approx(-20 * (0.03 - 0.1) + 200 * 0.01)
    assert PD(3.0, 4.0, output="tip")(_meas(0.0, 0.0, tip=0.5), 0.1) == pytest.approx(-1.2)


@pytest.mark.parametrize(
    "kw", [dict(kp=0.0), dict(kd=-1.0), dict(kp=float("nan")), dict(output="elbow")]
)
def test_pd_rejects_bad_settings(kw):
    with pytest.raises(ParameterError):
        PD(**kw)


@pytest.mark.parametrize("params", [Params(), *OTHER_PARAMS], ids=["paper", "small", "large"])
def test_pd_loop_is_stable_and_ends_at_the_setpoint(params):
    # Continuous-time closed loop from the FE state space: every pole in the
    # open left half plane (collocated PD), and the rigid-body pair close to
    # the roots of (J + rho L^3/3) s^2 + kd s + kp.
    model = FEModel.build(params)
    A, B = model.state_space()
    n = model.size
    K = np.zeros(2 * n)
    K[n - 1], K[2 * n - 1] = -20.0, -200.0
    poles = np.linalg.eigvals(A + B @ K[None, :])
    # The stiffest FE modes barely move the hub, so their damping is ~1e-14 of their
    # frequency: the sign of that real part is LAPACK round-off (it flips between
    # OpenBLAS builds). Allow round-off relative to the largest pole, no more.
    assert poles.real.max() < 1e-12 * abs(poles).max()
    # The slowest rigid-body root of (J + rho L^3/3) s^2 + kd s + kp is a pole
    # of the flexible loop to within 10 % (the beam is not rigid).
    rigid = min(np.roots([params.total_inertia, 200.0, 20.0]), key=abs)
    assert min(abs(p - rigid) for p in poles) < 0.10 * abs(rigid)
    plant = FEPlant(params)
    plant.reset()
    traj = simulate(plant, PD(), 400.0, reference=0.1)
    assert traj.hub_angle[-1] == pytest.approx(0.1, abs=2e-3)
