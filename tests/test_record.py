"""mjsat.record: rerun files read back with rerun.chunk.RrdReader.

Every value is compared with the Trajectory it came from, every row count
with the number of control steps, and the blueprints are read back from the
file's blueprint store.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from mjsat import experiment, metrics, record
from mjsat.errors import DataError, ParameterError
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS
from mjsat.spec import make_spec
from mjsat.trajectory import Trajectory

SCALARS = ("hub_angle", "tip_angle", "tip_deflection", "torque", "reference")
TABS, HORIZONTAL, VERTICAL, GRID = 1, 2, 3, 4  # ContainerBlueprint:container_kind


@pytest.fixture(autouse=True)
def strict_mode():
    """Logging mistakes raise instead of warning."""
    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


def make_traj(K=37, n=7, seed=0, **settings) -> Trajectory:
    """A hand-made trajectory with distinct random values in every field."""
    rng = np.random.default_rng(seed)
    time = 0.05 * np.arange(K)
    # Every measured signal after the time, and the torque.
    fields = {name: rng.normal(size=K) for name in (*MEASUREMENT_FIELDS[1:], "torque")}
    beam = rng.normal(size=(K, n, 3))
    base = {"plant": "fe", "controller": "deepc", "scenario": "nominal"}
    return Trajectory(
        time=time,
        **fields,
        reference=np.full(K, 0.1),
        beam_points=beam,
        params=Params(),
        settings={**base, **settings},
    )


def read_columns(path) -> dict[str, dict[str, np.ndarray]]:
    """{entity: {column: values}} of the temporal data in ``path``, the chunks
    of an entity concatenated and sorted by sim_time [ns]."""
    rows: dict[str, dict[str, list]] = collections.defaultdict(
        lambda: collections.defaultdict(list)
    )
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name == "sim_time":
                rows[chunk.entity_path][name] += batch.column(name).cast("int64").to_pylist()
            elif ":" in name:
                rows[chunk.entity_path][name] += batch.column(name).to_pylist()
    result = {}
    for entity, columns in rows.items():
        order = np.argsort(columns["sim_time"], kind="stable")
        result[entity] = {name: [values[i] for i in order] for name, values in columns.items()}
    return result


def read_static(path) -> dict[str, dict[str, list]]:
    """{entity: {column: first row}} of the static data in ``path``."""
    result: dict[str, dict[str, list]] = collections.defaultdict(dict)
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static:
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if ":" in name:
                    result[chunk.entity_path][name] = batch.column(name).to_pylist()[0]
    return result


def read_blueprint(path) -> tuple[list[dict], list[dict]]:
    """(views, containers) of the file's one blueprint, as dicts of columns."""
    reader = RrdReader(path)
    stores = reader.blueprints()
    assert len(stores) == 1
    entities: dict[str, dict] = collections.defaultdict(dict)
    for chunk in reader.stream(store=stores[0]).to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                entities[chunk.entity_path][name.split(":")[1]] = batch.column(name).to_pylist()[-1]
    views = []
    for entity, columns in entities.items():
        if entity.startswith("/view/") and entity.count("/") == 2:
            views.append(
                {**columns, "query": entities[entity + "/ViewContents"]["query"], "entity": entity}
            )
    containers = [
        dict(c, id=e.lstrip("/")) for e, c in entities.items() if e.startswith("/container/")
    ]
    return views, containers


def one(values):
    """The single element of a one-element list (a row holding one instance)."""
    assert len(values) == 1
    return values[0]


def check_run(columns: dict, root: str, traj: Trajectory) -> None:
    """Rows = control steps and values = the trajectory's, under ``root``."""
    K = len(traj)
    for name in SCALARS:
        entity = columns[f"{root}/{name}"]
        assert len(entity["sim_time"]) == K
        np.testing.assert_array_equal(entity["sim_time"], np.round(traj.time * 1e9))
        np.testing.assert_array_equal(
            [one(v) for v in entity["Scalars:scalars"]], getattr(traj, name)
        )
    strips = np.array([one(v) for v in columns[f"{root}/beam"]["LineStrips3D:strips"]])
    assert strips.shape == traj.beam_points.shape
    np.testing.assert_allclose(strips, traj.beam_points, rtol=1e-6, atol=1e-6)  # float32
    quaternion = np.array([one(v) for v in columns[f"{root}/hub"]["Transform3D:quaternion"]])
    assert quaternion.shape == (K, 4)
    np.testing.assert_allclose(quaternion[:, :2], 0.0)  # about z only
    np.testing.assert_allclose(
        2 * np.arctan2(quaternion[:, 2], quaternion[:, 3]), traj.hub_angle, atol=1e-6
    )


def test_record_run_paths_rows_and_values(tmp_path):
    traj = make_traj()
    path = tmp_path / "run.rrd"
    record.record_run(traj, path)
    root = "/fe/deepc/nominal"
    paths = set(RrdReader(path).stream().collect().schema().entity_paths())
    expected = {f"{root}/{n}" for n in SCALARS + ("beam", "hub", "info")}
    assert expected <= paths
    assert all(p.startswith(root) for p in paths)
    assert len(RrdReader(path).recordings()) == 1
    check_run(read_columns(path), root, traj)


def test_record_run_info_document_and_blueprint(tmp_path):
    traj = make_traj(K=20)
    path = tmp_path / "run.rrd"
    record.record_run(traj, path)
    info = read_static(path)["/fe/deepc/nominal/info"]
    assert one(info["TextDocument:media_type"]) == "text/markdown"
    text = one(info["TextDocument:text"])
    assert f"| cost | {metrics.cost(traj):.6g} |" in text
    assert "| EI | 120 |" in text and '| controller | "deepc" |' in text
    views, _ = read_blueprint(path)
    classes = collections.Counter(v["class_identifier"][0] for v in views)
    assert classes["TimeSeries"] == 3 and classes["3D"] == 1 and classes["TextDocument"] == 1


def test_record_run_of_a_simulated_run(tmp_path):
    """A real FE free response (default settings: controller none)."""
    traj = experiment.run(make_spec(plant="fe", duration=2.0, impulse=5.0)).trajectory
    path = tmp_path / "fe.rrd"
    record.record_run(traj, path)
    columns = read_columns(path)
    check_run(columns, "/fe/none/nominal", traj)
    assert len(traj) == 40


def test_record_validation_one_recording_overlaid(tmp_path):
    trajs = {
        "fe": make_traj(seed=1, plant="fe", controller="none"),
        "mujoco": make_traj(seed=2, plant="mujoco", controller="none"),
        "flexcomp": make_traj(seed=3, plant="mujoco", controller="none"),
    }
    path = tmp_path / "validate.rrd"
    record.record_validation(trajs, path)
    assert len(RrdReader(path).recordings()) == 1
    columns = read_columns(path)
    for label, traj in trajs.items():
        check_run(columns, f"/{label}/none/nominal", traj)
    views, _ = read_blueprint(path)
    queries = [set(v["query"]) for v in views]
    for name in ("hub_angle", "tip_deflection", "torque"):  # overlaid in one plot
        assert {f"/{label}/none/nominal/{name}" for label in trajs} in queries
    origins = sorted(v["space_origin"][0] for v in views if v["class_identifier"][0] == "3D")
    assert origins == sorted(f"/{label}/none/nominal" for label in trajs)  # side by side


def test_record_table_grid_tabs_and_overlays(tmp_path):
    trajs = [
        make_traj(K=11, seed=i, plant=p, controller=c, scenario=s)
        for i, (p, c, s) in enumerate(
            (p, c, s)
            for s in ("nominal", "uncertainty", "noise")
            for p in ("fe", "mujoco")
            for c in ("lyapunov", "deepc")
        )
    ]
    path = tmp_path / "table.rrd"
    record.record_table(trajs, path)
    assert len(RrdReader(path).recordings()) == 1
    columns = read_columns(path)
    for traj in trajs:
        check_run(columns, record.run_root(traj.settings), traj)
    views, containers = read_blueprint(path)
    by_id = {c["id"]: c for c in containers}
    tabs = [c for c in containers if c["container_kind"] == [TABS]]
    assert len(tabs) == 1
    names = [by_id[child]["display_name"][0] for child in tabs[0]["contents"]]
    assert names == ["nominal", "uncertainty", "noise"]
    grids = [c for c in containers if c["container_kind"] == [GRID]]
    assert len(grids) == 3 and all(
        g["grid_columns"] == [2] and len(g["contents"]) == 4 for g in grids
    )
    queries = [set(v["query"]) for v in views]
    for plant in ("fe", "mujoco"):
        for scenario in ("nominal", "uncertainty", "noise"):
            overlay = {f"/{plant}/{c}/{scenario}/tip_deflection" for c in ("lyapunov", "deepc")}
            assert overlay in queries


def test_recordings_do_not_interfere(tmp_path):
    """Each call writes its own stream: no global recording, no leaks."""
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    record.record_run(make_traj(seed=1, plant="fe"), a)
    record.record_run(make_traj(seed=2, plant="mujoco"), b)
    assert rr.get_global_data_recording() is None
    paths_a = RrdReader(a).stream().collect().schema().entity_paths()
    paths_b = RrdReader(b).stream().collect().schema().entity_paths()
    assert all(p.startswith("/fe/") for p in paths_a)
    assert all(p.startswith("/mujoco/") for p in paths_b)


@pytest.mark.parametrize(
    "call, error, words",
    [
        (
            lambda p: record.record_table([make_traj(), make_traj()], p),
            ParameterError,
            "/fe/deepc/nominal",
        ),
        (lambda p: record.record_table([make_traj(scenario=None)], p), ParameterError, "None"),
        (lambda p: record.record_validation({"a/b": make_traj()}, p), ParameterError, "a/b"),
        (lambda p: record.record_validation({}, p), ParameterError, "at least one"),
        (lambda p: record.record_run(make_traj(K=0), p), DataError, "0 control steps"),
    ],
)
def test_bad_input_names_the_value_and_writes_nothing(tmp_path, call, error, words):
    path = tmp_path / "bad.rrd"
    with pytest.raises(error, match=words):
        call(path)
    assert not path.exists()


def test_table_settings_must_name_plant_controller_scenario(tmp_path):
    traj = make_traj()
    del traj.settings["scenario"]
    with pytest.raises(ParameterError, match="scenario"):
        record.record_table([traj], tmp_path / "t.rrd")


def read_view_properties(path) -> dict[str, dict]:
    """{view entity: {property archetype: its last row, as an Arrow array}}
    from the blueprint store, e.g. ``/view/<id>`` → ``TimeAxis`` → the
    ``TimeAxis:view_range`` list array."""
    reader = RrdReader(path)
    properties: dict[str, dict] = collections.defaultdict(dict)
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        parts = chunk.entity_path.split("/")
        if len(parts) != 4 or parts[1] != "view":
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                properties["/".join(parts[:3])][name] = batch.column(name)[-1].values
    return properties


def boundary(union) -> tuple[str, int | None]:
    """(kind, value [ns]) of a TimeRangeBoundary stored as a one-row dense
    union (Absolute, CursorRelative or Infinite)."""
    code = union.type_codes[0].as_py()
    child = list(union.type.type_codes).index(code)
    kind = union.type.field(child).name
    value = union.field(child)[union.offsets[0].as_py()].as_py()
    return kind, value


def check_whole_run(path, start: float, end: float) -> int:
    """Every time-series view of ``path`` opens on a fixed range covering
    [start, end] s (not the viewer's default, a window behind the time
    cursor); returns how many views were checked."""
    views, _ = read_blueprint(path)
    properties = read_view_properties(path)
    count = 0
    for view in views:
        if view["class_identifier"][0] != "TimeSeries":
            continue
        view_range = properties[view["entity"]].get("TimeAxis:view_range")
        assert view_range is not None, f"{view['display_name']} has no fixed time range"
        assert len(view_range) == 1
        low = boundary(view_range.field("start"))
        high = boundary(view_range.field("end"))
        assert low[0] == "Infinite" or (low[0] == "Absolute" and low[1] <= round(start * 1e9))
        assert high[0] == "Infinite" or (high[0] == "Absolute" and high[1] >= round(end * 1e9))
        count += 1
    return count


def test_every_time_series_view_opens_on_the_whole_run(tmp_path):
    """run, validate and table: each plot's x axis is fixed on the runs'
    span, first sample to one control step past the last."""
    a, b = make_traj(K=37, seed=1, plant="fe"), make_traj(K=51, seed=2, plant="mujoco")
    path = tmp_path / "run.rrd"
    record.record_run(a, path)
    assert check_whole_run(path, 0.0, 37 * 0.05) == 3
    path = tmp_path / "validate.rrd"
    record.record_validation({"fe": a, "mujoco": b}, path)
    assert check_whole_run(path, 0.0, 51 * 0.05) == 4  # the longer run's span
    trajs = [
        make_traj(K=40, seed=i, plant=p, controller=c, scenario=s)
        for i, (p, c, s) in enumerate(
            (p, c, s)
            for s in ("nominal", "noise")
            for p in ("fe", "mujoco")
            for c in ("lyapunov", "deepc")
        )
    ]
    path = tmp_path / "table.rrd"
    record.record_table(trajs, path)
    # per scenario: 4 cells × (angle, torque) + 2 plants × 3 overlays
    assert check_whole_run(path, 0.0, 40 * 0.05) == 2 * (4 * 2 + 2 * 3)


def test_whole_run_range_of_a_150_s_run(tmp_path):
    """The range that a default run opens on is [0, 150] s exactly."""
    traj = make_traj(K=3000)
    path = tmp_path / "run.rrd"
    record.record_run(traj, path)
    properties = read_view_properties(path)
    ranges = [
        props["TimeAxis:view_range"]
        for props in properties.values()
        if "TimeAxis:view_range" in props
    ]
    assert len(ranges) == 3
    for view_range in ranges:
        assert boundary(view_range.field("start")) == ("Absolute", 0)
        assert boundary(view_range.field("end")) == ("Absolute", 150_000_000_000)


def test_3d_views_open_on_the_whole_appendage(tmp_path):
    """The camera of every 3D view looks at the hub and appendage from above
    with every beam point of every step, and the hub's corners, within 27°
    of its axis: inside the viewer's field of view (about 55-60° vertically,
    measured on a screenshot of the web viewer), whatever the view's shape;
    and a 1 m grid is drawn as a scale."""
    traj = make_traj(K=50, n=9)
    traj.beam_points[..., 0] = np.linspace(0.0, 5.0, 9) + 0.1 * traj.beam_points[..., 0]
    traj.beam_points[..., 2] = 0.0
    path = tmp_path / "run.rrd"
    record.record_run(traj, path)
    properties = read_view_properties(path)
    eyes = [p for p in properties.values() if "EyeControls3D:position" in p]
    assert len(eyes) == 1
    position = np.array(eyes[0]["EyeControls3D:position"][0].as_py())
    target = np.array(eyes[0]["EyeControls3D:look_target"][0].as_py())
    assert position[2] > 0 and target[2] == 0
    hx, hy, _ = record.HUB_HALF_SIZES
    points = np.vstack(
        [
            traj.beam_points.reshape(-1, 3),
            [(sx * hx, sy * hy, 0.0) for sx in (-1, 1) for sy in (-1, 1)],
        ]
    )
    axis = (target - position) / np.linalg.norm(target - position)
    rays = (points - position) / np.linalg.norm(points - position, axis=1)[:, None]
    angles = np.degrees(np.arccos(np.clip(rays @ axis, -1.0, 1.0)))
    assert angles.max() < 27.0
    assert angles.max() > 15.0  # and not a speck far away
    grids = [p for p in properties.values() if "LineGrid3D:spacing" in p]
    assert len(grids) == 1 and grids[0]["LineGrid3D:spacing"][0].as_py() == 1.0
