import numpy as np
import pytest

from mjsat.control.base import ZeroTorque
from mjsat.errors import DataError, ParameterError
from mjsat.experiment import simulate
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.trajectory import ARRAYS, Trajectory


@pytest.fixture
def traj():
    plant = FEPlant(Params(J=500.0))
    return simulate(plant, ZeroTorque(), 2.0, impulse=5.0, settings={"scenario": "nominal"})


def test_save_load_round_trip(tmp_path, traj):
    path = tmp_path / "run.npz"
    traj.save(path)
    back = Trajectory.load(path)
    for name in ARRAYS:
        assert np.array_equal(getattr(back, name), getattr(traj, name)), name
    assert back.params == traj.params
    assert back.settings == traj.settings
    assert back.settings["plant"] == "fe" and back.settings["impulse"] == 5.0


def test_grid_and_shapes(traj):
    assert len(traj) == 40
    assert np.allclose(np.diff(traj.time), 0.05)
    assert traj.beam_points.shape == (40, 21, 3)
    assert traj.torque[0] == 5.0 and np.all(traj.torque[1:] == 0.0)
    # row k is measured before torque k acts: the first row is the initial rest state
    assert traj.hub_angle[0] == 0.0 and traj.hub_angle[1] > 0.0


def test_foreign_npz_is_rejected(tmp_path):
    path = tmp_path / "foreign.npz"
    np.savez(path, x=np.arange(3))
    with pytest.raises(DataError, match="not an mjsat trajectory"):
        Trajectory.load(path)


def test_corrupted_file_is_rejected(tmp_path, traj):
    path = tmp_path / "bad.npz"
    traj.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="bad.npz"):
        Trajectory.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        Trajectory.load(tmp_path / "nope.npz")


def test_batched_trajectory_round_trip_and_episodes(tmp_path):
    """A batched run has an episode axis on every array but time; save and
    load keep it and the per-episode parameters; episode(i) is one run."""
    plist = (Params(J=500.0), Params(J=700.0))
    traj = simulate(FEPlant(plist), ZeroTorque(), 2.0, impulse=5.0, points=21)
    assert traj.episodes == 2 and len(traj) == 40
    assert traj.time.shape == (40,) and traj.torque.shape == (2, 40)
    assert traj.beam_points.shape == (2, 40, 21, 3)
    path = tmp_path / "batch.npz"
    traj.save(path)
    back = Trajectory.load(path)
    for name in ARRAYS:
        assert np.array_equal(getattr(back, name), getattr(traj, name)), name
    assert back.params == plist
    one = back.episode(1)
    assert one.episodes is None and one.params == plist[1]
    np.testing.assert_array_equal(one.hub_angle, traj.hub_angle[1])
    with pytest.raises(ParameterError, match="episode i=2"):
        back.episode(2)
    with pytest.raises(ParameterError, match="batched"):
        one.episode(0)


def test_batched_file_with_a_short_row_is_rejected(tmp_path):
    traj = simulate(FEPlant(Params(), episodes=2), ZeroTorque(), 1.0)
    traj.hub_angle = traj.hub_angle[:1]
    path = tmp_path / "bad.npz"
    traj.save(path)
    with pytest.raises(DataError, match=r"'hub_angle' has shape \(1, 20\), not \(B, K\)"):
        Trajectory.load(path)
