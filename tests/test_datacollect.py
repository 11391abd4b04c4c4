import numpy as np
import pytest

from mjsat.collection import collect, setpoint_schedule
from mjsat.control.hankel import check_persistent_excitation, excitation_report
from mjsat.errors import DataError, ParameterError
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.scenarios import process_noise
from mjsat.spec import DataSpec
from tests.support import assert_same_path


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
    flat = collect(
        FEPlant(Params()),
        DataSpec(samples=400, dither=0.0, angles=(0.1, 0.1), dwell=(1e4, 1e4)),
        hold=10,
    )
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


@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noise"])
@pytest.mark.parametrize("limit", [None, 0.5], ids=["free", "limited"])
def test_fast_fe_collection_equals_the_step_by_step_one(noisy, limit):
    # The FE plant's affine sample map (and, without noise or limit, the
    # loop's convolution form) against the driver's period-by-period loop.
    hold = 11
    dist = process_noise(500 * hold, seed=2, stream=3) if noisy else None
    spec = DataSpec(samples=500)
    step = collect(FEPlant(Params(), limit), spec, hold, seed=4, disturbances=dist, method="step")
    fast = collect(FEPlant(Params(), limit), spec, hold, seed=4, disturbances=dist)
    for a, b in ((fast.u, step.u), (fast.y, step.y)):
        assert_same_path(a, b)  # kind 2 (tests/support.py): the same sums, reordered
    if limit:
        assert np.abs(fast.u).max() == limit == np.abs(step.u).max()
    assert fast.settings == step.settings


@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noise"])
def test_fast_mujoco_collection_is_the_step_by_step_one(noisy):
    # One mj_step call per sample does the same physics steps: bit for bit.
    from mjsat.plants.mujoco import MujocoPlant

    hold = 3
    dist = process_noise(120 * hold, seed=2, stream=3) if noisy else None
    spec = DataSpec(samples=120, dwell=(1.0, 3.0))
    step = collect(MujocoPlant(Params(), 0.5), spec, hold, seed=4, disturbances=dist, method="step")
    fast = collect(MujocoPlant(Params(), 0.5), spec, hold, seed=4, disturbances=dist)
    np.testing.assert_array_equal(fast.u, step.u)
    np.testing.assert_array_equal(fast.y, step.y)
    assert np.abs(fast.u).max() == 0.5


@pytest.mark.parametrize("plant", ["fe", "mujoco"])
@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noise"])
def test_fast_pulse_response_equals_the_step_by_step_one(plant, noisy):
    from mjsat.plants import make_plant
    from mjsat.pulse import pulse_response

    dist = process_noise(400, seed=1, stream=4) if noisy else None
    step = pulse_response(make_plant(plant), 400, 10.0, dist, method="step")
    fast = pulse_response(make_plant(plant), 400, 10.0, dist)
    assert_same_path(fast, step)  # kind 2: FE's convolution against its loop
    if plant == "mujoco":  # the same physics steps (rollout or one call per period)
        np.testing.assert_array_equal(fast, step)


def test_data_cache_is_bounded_and_keyed_by_the_data_spec():
    from mjsat.datapolicy import CACHE, DataCache, deepc_data
    from mjsat.spec import make_spec

    CACHE.clear()
    spec = make_spec(controller="deepc", **{"data.samples": 300, "data.pulse_duration": 60.0})
    first = deepc_data(spec)
    assert deepc_data(spec) is first and CACHE.hits == 1
    other = deepc_data(make_spec(spec, **{"data.dither": 0.4}))
    assert other is not first and len(CACHE) == 2
    limited = deepc_data(make_spec(spec, scenario="saturation"))
    assert np.abs(limited.u).max() == 0.5 and limited.settings["torque_limit"] == 0.5
    small = DataCache(size=2, budget=3 * first.u.nbytes * 2)
    for key in "abc":
        small.put(key, first)
    assert len(small) == 2 and small.get("a") is None and small.get("c") is first
    tight = DataCache(size=10, budget=first.u.nbytes)  # no set fits: none is kept
    assert tight.put("a", first) is first and len(tight) == 0
