import numpy as np
import pytest

from mjsat.control.base import ZeroTorque
from mjsat.errors import DataError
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
