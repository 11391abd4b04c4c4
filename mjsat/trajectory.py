"""A closed-loop run on the control grid, saved to and loaded from ``.npz``."""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from typing import Any

import numpy as np

from mjsat.errors import DataError, ParameterError, shown
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS

FORMAT = "mjsat-trajectory/1"
ARRAYS = MEASUREMENT_FIELDS + ("torque", "reference", "beam_points")
#: Largest unpacked trajectory file read [B] (a run of mjsat.spec.MAX_STEPS is about 0.6 GB).
MAX_BYTES = 2**30


@dataclasses.dataclass
class Trajectory:
    """Arrays on the control grid, k = 0 … K−1, in SI units.

    Row k holds the measurement taken at ``time[k]``, the ``torque[k]``
    [N·m] then held over [time[k], time[k] + control_dt) and the reference
    [rad] in force.  ``beam_points`` is (K, n, 3) [m] in the inertial frame.
    B episodes of a batched plant add a leading episode axis to every array
    but ``time`` (K,): (B, K) columns, (B, K, n, 3) beam points.

    Attributes:
        params: The plant's parameters; a batch's tuple, one per episode.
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
    params: Any = dataclasses.field(default_factory=Params)
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.time.shape[0])

    @property
    def episodes(self) -> int | None:
        """Number of episodes B of a batched run; None for one run."""
        return None if np.ndim(self.torque) == 1 else int(np.shape(self.torque)[0])

    def episode(self, i: int) -> Trajectory:
        """Episode ``i`` of a batched run as a one-run trajectory (views)."""
        if self.episodes is None:
            raise ParameterError("episode(i) is a batched trajectory's; this holds one run")
        if (
            isinstance(i, bool)
            or not isinstance(i, (int, np.integer))
            or not 0 <= i < self.episodes
        ):
            raise ParameterError(f"episode i={i!r} must be an integer in [0, {self.episodes})")
        rows = {name: getattr(self, name)[i] for name in ARRAYS if name != "time"}
        return Trajectory(
            time=self.time, **rows, params=self.params[i], settings=dict(self.settings)
        )

    def save(self, path: str | os.PathLike) -> None:
        """Write the arrays, the parameters and the settings to exactly ``path``
        (a compressed ``.npz`` archive, whatever the name ends with)."""
        arrays = {name: np.asarray(getattr(self, name)) for name in ARRAYS}
        with open(path, "wb") as handle:  # a file object: numpy adds no ".npz" to its name
            np.savez_compressed(
                handle,
                allow_pickle=True,  # numpy's default, given so that ``arrays`` cannot fill it
                **arrays,
                format=np.array(FORMAT),
                params=np.array(_params_json(self.params)),
                settings=np.array(json.dumps(self.settings, sort_keys=True)),
            )

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a trajectory written by :meth:`save`; a foreign, corrupted or
        hand-edited file raises :class:`DataError` naming the path."""
        name = shown(os.fspath(path))
        try:
            if not os.path.exists(path):
                raise DataError(f"trajectory file {name} does not exist")
            if not os.path.isfile(path):  # /dev/zero, a FIFO: zipfile would read without end
                raise DataError(f"{name} is not a regular file")
            if not zipfile.is_zipfile(path):
                raise DataError(f"{name} is not an mjsat trajectory (not a .npz archive)")
            with np.load(path, allow_pickle=False) as data:
                _check_members(data, name)
                arrays = {key: data[key] for key in ARRAYS}
                params = _params_of(data["params"], name)
                settings = _json_object(data["settings"], "settings", name)
        except DataError:
            raise
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            raise DataError(f"{name} is not a readable mjsat trajectory: {exc}") from None
        return cls(**_checked_arrays(arrays, name), params=params, settings=settings)


def _params_json(params: Params | tuple[Params, ...]) -> str:
    """The parameters as JSON: an object, or a batch's list of them."""
    if isinstance(params, Params):
        return params.to_json()
    return json.dumps([p.to_dict() for p in params], sort_keys=True)


def _params_of(value: np.ndarray, name: str) -> Params | tuple[Params, ...]:
    """The parameters stored by :func:`_params_json`, or a DataError."""
    obj = _json_value(value, "params", name)
    if isinstance(obj, list) and obj and all(isinstance(p, dict) for p in obj):
        return tuple(Params.from_dict(p) for p in obj)
    return Params.from_dict(_json_object(value, "params", name))


def _check_members(data: np.lib.npyio.NpzFile, name: str) -> None:
    """DataErrors unless ``data`` is an mjsat trajectory of a size that can be read."""
    if "format" not in data or data["format"].shape != () or str(data["format"]) != FORMAT:
        raise DataError(f"{name} is not an mjsat trajectory (expected format {FORMAT})")
    missing = [key for key in (*ARRAYS, "params", "settings") if key not in data]
    if missing:
        raise DataError(f"{name} lacks the arrays {missing}")
    archive = data.zip
    size = sum(info.file_size for info in archive.infolist()) if archive is not None else 0
    if size > MAX_BYTES:
        raise DataError(f"{name} unpacks to {size} bytes, more than a trajectory's {MAX_BYTES}")


def _json_value(value: np.ndarray, key: str, name: str) -> Any:
    """The JSON value stored as the string scalar ``value``, or a DataError."""
    if value.shape != () or value.dtype.kind != "U":
        raise DataError(f"{name}: {key!r} is not a JSON string")
    try:
        return json.loads(str(value))
    except (json.JSONDecodeError, RecursionError):
        raise DataError(f"{name}: {key!r} is not valid JSON") from None


def _json_object(value: np.ndarray, key: str, name: str) -> dict[str, Any]:
    """The JSON object stored as the string scalar ``value``, or a DataError."""
    obj = _json_value(value, key, name)
    if not isinstance(obj, dict):
        raise DataError(f"{name}: {key!r} must be a JSON object, not {shown(obj)}")
    return obj


#: The shapes a trajectory's arrays have, by (batched, beam points).
_SHAPES = {
    (False, False): "(K,)",
    (False, True): "(K, n, 3)",
    (True, False): "(B, K)",
    (True, True): "(B, K, n, 3)",
}


def _checked_arrays(arrays: dict[str, np.ndarray], name: str) -> dict[str, np.ndarray]:
    """The arrays as float64, or a DataError unless each is real, finite and of the shape
    a trajectory has: (K,) columns and (K, n, 3) beam points for one K >= 1, or a batch's
    (B, K) columns and (B, K, n, 3) beam points beside the (K,) time."""
    batch = arrays["torque"].shape[:1] if arrays["torque"].ndim == 2 else ()
    out = {}
    for key, value in arrays.items():
        if value.dtype.kind not in "fiu":
            raise DataError(f"{name}: array {key!r} holds {value.dtype} values, not numbers")
        lead = () if key == "time" else batch
        ndim = len(lead) + (3 if key == "beam_points" else 1)
        if (
            value.ndim != ndim
            or value.shape[: len(lead)] != lead
            or (key == "beam_points" and value.shape[-1] != 3)
        ):
            expected = _SHAPES[bool(lead), key == "beam_points"]
            raise DataError(f"{name}: array {key!r} has shape {value.shape}, not {expected}")
        out[key] = value.astype(float)
    lengths = {key: value.shape[len(batch) if key != "time" else 0] for key, value in out.items()}
    if len(set(lengths.values())) != 1:
        raise DataError(f"{name} has arrays of unequal length {lengths}")
    if lengths["time"] == 0:
        raise DataError(f"{name} holds an empty trajectory")
    for key, value in out.items():
        if not np.all(np.isfinite(value)):
            raise DataError(f"{name}: array {key!r} is not finite")
    return out
