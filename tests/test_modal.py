import numpy as np
import pytest

from mjsat import modal
from mjsat.errors import ParameterError
from mjsat.params import Params

# Clamped-free and pinned-free beam roots (Blevins, Formulas for Natural Frequency).
CLAMPED_FREE = [1.87510407, 4.69409113, 7.85475744, 10.99554073]
PINNED_FREE = [3.92660231, 7.06858275, 10.21017612, 13.35176878]


def test_paper_values_match_notes():
    omega = modal.frequencies(Params(), 4)
    assert omega == pytest.approx([0.58650, 2.21604, 6.06509, 11.8561], rel=2e-5)


def test_limit_infinite_hub_inertia_is_clamped_free():
    b = modal.wavenumbers(Params(J=1e12), 4)
    assert b == pytest.approx(CLAMPED_FREE, rel=1e-6)


def test_limit_zero_hub_inertia_is_pinned_free():
    b = modal.wavenumbers(Params(J=1e-12), 4)
    assert b == pytest.approx(PINNED_FREE, rel=1e-6)


def test_hub_beam_lies_between_limits_and_is_monotone_in_J():
    b = [modal.wavenumbers(Params(J=J), 3) for J in (1e-3, 100.0, 400.0, 4000.0, 1e6)]
    for lower, upper in zip(b[1:], b[:-1], strict=True):
        assert np.all(lower < upper)  # more hub inertia, lower frequencies
    assert np.all(np.asarray(CLAMPED_FREE[:3]) < b[-1] + 1e-6)


def test_scaling_with_stiffness_and_length():
    p = Params()
    base = modal.frequencies(p, 3)
    # omega ~ sqrt(EI / rho) at fixed mu = J / (rho L^3)
    assert modal.frequencies(p.replace(EI=4 * p.EI), 3) == pytest.approx(2 * base, rel=1e-9)
    # doubling L with J scaled by 8 keeps mu: omega scales as 1/L^2
    assert modal.frequencies(p.replace(L=2 * p.L, J=8 * p.J), 3) == pytest.approx(
        base / 4, rel=1e-9
    )


def test_twenty_modes_match_a_fine_fe_model():
    """High modes too: against a 400-element FE model (an independent discretization)."""
    from mjsat.plants.fe import FEModel

    p = Params()
    exact = modal.frequencies(p, 20)
    fe = FEModel.build(p.replace(segments=400)).frequencies(20)
    assert fe == pytest.approx(exact, rel=2e-5)
    # and the modes do not depend on how many are asked for
    assert modal.frequencies(p, 12)[:11] == pytest.approx(modal.frequencies(p, 11), rel=1e-12)


@pytest.mark.parametrize("count", [0, -1, 2.0, True])
def test_bad_count(count):
    with pytest.raises(ParameterError, match="count"):
        modal.frequencies(Params(), count)
