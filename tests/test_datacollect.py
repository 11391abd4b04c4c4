import numpy as np
import pytest

from mjsat.control.hankel import check_persistent_excitation
from mjsat.datacollect import collect, excitation_report, setpoint_schedule
from mjsat.errors import DataError, ParameterError
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.scenarios import process_noise
from mjsat.spec import DataSpec


def test_same_seed_same_data_bit_for_bit():
    a = collect(FEPlant(Params()), DataSpec(samples=600), hold=2, seed=7)
    b = collect(FEPlant(Params()), DataSpec(samples=600), hold=2, seed=7)
    c = collect(FEPlant(Params()), DataSpec(samples=600), hold=2, seed=8)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.y, b.y)
    assert not np.array_equal(a.u, c.u)
    assert a.sample_period == pytest.approx(0.1)


def test_paper_size_data_are_persistently_exciting():
    # T = 4000 samples: u exciting of order L = 40 and of order L + n
    # (n = 2 (2 segments + 1) = 82 FE states), rank [U; Y] = 2L = 80 = min(2L, L + n).
    data = collect(FEPlant(Params()), DataSpec(samples=4000), hold=10, seed=0)
    report = excitation_report(data, 40, state_dim=82)
    assert report["rank_u"] == report["rank_u_needed"] == 40
    assert report["rank_uy"] == report["rank_uy_lemma"] == 80
    assert report["rank_u_order_L_plus_n"] == report["order_L_plus_n"] == 122
    assert report["columns"] == 3961


def test_setpoints_cover_several_angles():
    rng = np.random.default_rng(0)
    sp = setpoint_schedule(4000, 0.5, rng)
    levels = np.unique(sp)
    assert len(levels) >= 20 and sp.min() >= -0.1 and sp.max() <= 0.2


def test_not_exciting_inputs_raise_with_ranks():
    with pytest.raises(DataError, match=r"rank H_10\(u\) = 1, needed 10"):
        check_persistent_excitation(np.tile([1.0, -1.0], 50), 10)
    with pytest.raises(DataError, match="at least 19"):
        check_persistent_excitation(np.ones(10), 10)
    # Without dither and with a single setpoint the PD data are one smooth
    # transient: numerically not exciting of order 40.
    flat = collect(FEPlant(Params()), DataSpec(samples=400, dither=0.0, angles=(0.1, 0.1),
                                               dwell=(1e4, 1e4)), hold=10)
    with pytest.raises(DataError, match=r"rank H_40\(u\) = \d+, needed 40"):
        check_persistent_excitation(flat.u, 40)


def test_bad_arguments():
    plant = FEPlant(Params())
    for kw in (dict(samples=1), dict(dither=-1.0), dict(angles=(0.2, 0.1)), dict(dwell=(0, 1))):
        with pytest.raises(ParameterError, match=next(iter(kw))):
            collect(plant, DataSpec(**{"samples": 100, **kw}))
    for kw in (dict(hold=0), dict(disturbances=np.zeros((3, 2)))):
        with pytest.raises(ParameterError):
            collect(plant, DataSpec(samples=100), **kw)


def test_noisy_collection_differs_and_is_reproducible():
    dist = process_noise(400, seed=0, stream=3)
    a = collect(FEPlant(Params()), DataSpec(samples=400), seed=1, disturbances=dist)
    b = collect(FEPlant(Params()), DataSpec(samples=400), seed=1, disturbances=dist)
    c = collect(FEPlant(Params()), DataSpec(samples=400), seed=1)
    assert np.array_equal(a.y, b.y) and not np.array_equal(a.y, c.y)
    assert a.settings["noisy"] and not c.settings["noisy"]


def test_hold_steps():
    from mjsat.control.hankel import hold_steps
    from mjsat.errors import ParameterError
    assert hold_steps(0.55, 0.05) == 11 and hold_steps(0.05, 0.05) == 1
    for bad in (0.07, 0.02):
        with pytest.raises(ParameterError, match=f"sample_period={bad}"):
            hold_steps(bad, 0.05)
