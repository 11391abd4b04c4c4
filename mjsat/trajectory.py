"""A closed-loop run on the control grid, saved to and loaded from ``.npz``."""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from typing import Any

import numpy as np

from mjsat.errors import DataError
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS

FORMAT = "mjsat-trajectory/1"
ARRAYS = MEASUREMENT_FIELDS + ("torque", "reference", "beam_points")


@dataclasses.dataclass
class Trajectory:
    """Arrays on the control grid, k = 0 … K−1, in SI units.

    Row k holds the measurement taken at ``time[k]``, the ``torque[k]``
    [N·m] then held over [time[k], time[k] + control_dt) and the reference
    [rad] in force.  ``beam_points`` is (K, n, 3) [m] in the inertial frame.

    Attributes:
        params: The plant's parameters.
        settings: What produced the run: plant, controller, scenario, seed,
            controller settings (JSON-serializable).
    """

    time: np.ndarray
    hub_angle: np.ndarray
    hub_rate: np.ndarray
    tip_deflection: np.ndarray
    tip_angle: np.ndarray
    root_curvature: np.ndarray
    root_curvature_rate: np.ndarray
    torque: np.ndarray
    reference: np.ndarray
    beam_points: np.ndarray
    params: Params = dataclasses.field(default_factory=Params)
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def save(self, path: str | os.PathLike) -> None:
        """Write the arrays, the parameters and the settings to ``path``."""
        arrays = {name: np.asarray(getattr(self, name)) for name in ARRAYS}
        np.savez_compressed(
            path,
            allow_pickle=True,  # numpy's default, given so that ``arrays`` cannot fill it
            **arrays,
            format=np.array(FORMAT),
            params=np.array(self.params.to_json()),
            settings=np.array(json.dumps(self.settings, sort_keys=True)),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a trajectory written by :meth:`save`; a foreign or corrupted
        file raises :class:`DataError` naming the path."""
        try:
            foreign = DataError(
                f"{os.fspath(path)!r} is not an mjsat trajectory (expected format {FORMAT})"
            )
            data = np.load(path, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):  # a bare .npy array
                raise foreign
            with data:
                if "format" not in data or str(data["format"]) != FORMAT:
                    raise foreign
                missing = [name for name in ARRAYS if name not in data]
                if missing:
                    raise DataError(f"{os.fspath(path)!r} lacks the arrays {missing}")
                arrays = {name: data[name] for name in ARRAYS}
                params = Params.from_dict(json.loads(str(data["params"])))
                settings = json.loads(str(data["settings"]))
        except DataError:
            raise
        except FileNotFoundError:
            raise DataError(f"trajectory file {os.fspath(path)!r} does not exist") from None
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
            raise DataError(
                f"{os.fspath(path)!r} is not a readable mjsat trajectory: {exc}"
            ) from None
        lengths = {name: arrays[name].shape[0] if arrays[name].ndim else None for name in ARRAYS}
        if len(set(lengths.values())) != 1 or None in lengths.values():
            raise DataError(f"{os.fspath(path)!r} has arrays of unequal length {lengths}")
        if lengths["time"] == 0:
            raise DataError(f"{os.fspath(path)!r} holds an empty trajectory")
        for name in ARRAYS:
            if not np.all(np.isfinite(arrays[name])):
                raise DataError(f"{os.fspath(path)!r}: array {name!r} is not finite")
        return cls(**arrays, params=params, settings=settings)
