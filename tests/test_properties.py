"""Property-based tests over wide parameter ranges (hypothesis)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjsat import modal
from mjsat.params import Params
from mjsat.plants.fe import FEModel, FEPlant

physical = st.builds(
    Params,
    EI=st.floats(1.0, 1e4),
    J=st.floats(1.0, 1e5),
    rho=st.floats(0.5, 100.0),
    L=st.floats(0.5, 20.0),
)

SETTINGS = settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


@SETTINGS
@given(physical)
def test_frequencies_positive_ascending_and_agreeing(params):
    exact = modal.frequencies(params, 3)
    fe = FEModel.build(params).frequencies(3)
    assert np.all(exact > 0) and np.all(np.diff(exact) > 0)
    assert np.all(fe > 0) and np.all(np.diff(fe) > 0)
    np.testing.assert_allclose(fe, exact, rtol=2e-4)


@SETTINGS
@given(physical, st.lists(st.floats(-50.0, 50.0), min_size=20, max_size=20))
def test_bounded_torques_keep_fe_finite_and_energy_equals_work(params, torques):
    plant = FEPlant(params.replace(rho_inf=1.0))
    work = 0.0
    for tau in torques:
        before = plant.measure().hub_angle
        meas = plant.step(tau)
        work += tau * (meas.hub_angle - before)
        assert np.all(np.isfinite(plant.state))
    # The trapezoidal rule (rho_inf = 1) is exactly energy-consistent: the energy gained
    # equals the work of the hub torque held over each step, sum tau_k (theta_k+1 - theta_k).
    assert plant.energy() == pytest.approx(work, rel=1e-7, abs=1e-14)
