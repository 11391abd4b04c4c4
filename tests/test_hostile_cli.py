"""Hostile input through the real command line: every bad input is exit 2 and one line,
a run-time failure exit 1, Ctrl-C exit 130; nothing prints a traceback."""

from __future__ import annotations

import contextlib
import glob
import io
import itertools
import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjsat import budget, cli, mjcf
from mjsat.params import RANGES, Params
from mjsat.spec import CONTROLLERS, MAX_SPEC_BYTES, PLANTS, PRESETS, make_spec
from mjsat.sweep import specfile
from tests.support import mjsat_command, run_mjsat


def run_main(*args: str) -> tuple[int, str, str]:
    """``mjsat ARGS`` in this process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(list(args))
        except SystemExit as exc:  # argparse: --help, --version, a bad flag
            status = exc.code if isinstance(exc.code, int) else 2
    return status, out.getvalue(), err.getvalue()


def run_process(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return run_mjsat(*args, timeout=60, **kwargs)


def assert_one_line(err: str) -> None:
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "internal error" not in err, err


def refused(*args: str) -> str:
    """The stderr of ``mjsat ARGS`` run in this process, which must exit 2 with one line
    and no traceback."""
    status, _, err = run_main(*args)
    assert status == 2
    assert_one_line(err)
    return err


def write_json(path, data) -> str:
    path.write_text(json.dumps(data))
    return str(path)


# -- stacked --spec files layer ---------------------------------------------------------
def test_stacked_specs_override_only_the_fields_they_name(tmp_path):
    first = write_json(
        tmp_path / "a.json",
        {"controller": "lyapunov", "duration": 10, "params": {"EI": 80}, "config": {"k1": 0.2}},
    )
    second = write_json(tmp_path / "s.json", {"seed": 5, "params": {"J": 800}})
    status, out, err = run_main("run", "--spec", first, "--spec", second, "--json")
    assert status == 0, err
    got = json.loads(out)
    # The independent reference: the same run described by flags in one go.
    want = make_spec(controller="lyapunov", duration=10, seed=5, EI=80, J=800, **{"config.k1": 0.2})
    assert got["key"] == want.key
    assert got["spec"]["config"]["curvature"] == "none"  # the reproduce preset's, kept


def test_a_later_spec_with_another_controller_starts_from_its_config(tmp_path):
    first = write_json(tmp_path / "a.json", {"controller": "lyapunov", "duration": 2})
    second = write_json(tmp_path / "b.json", {"controller": "pd", "config": {"kp": 5}})
    status, out, err = run_main("run", "--spec", first, "--spec", second, "--json")
    assert status == 0, err
    assert json.loads(out)["key"] == make_spec(controller="pd", duration=2, **{"config.kp": 5}).key


# -- --save writes exactly the path given ---------------------------------------------
def test_save_writes_exactly_the_path_and_score_reads_it(tmp_path):
    target = tmp_path / "traj"  # no .npz: written as given, not as traj.npz
    status, out, err = run_main("run", "--duration", "3", "--impulse", "2", "--save", str(target))
    assert status == 0, err
    assert sorted(os.listdir(tmp_path)) == ["traj"]
    status, scored, err = run_main("score", str(target), "--json")
    assert status == 0, err
    run = run_main("run", "--duration", "3", "--impulse", "2", "--json")[1]
    assert json.loads(scored)["cost"] == json.loads(run)["cost"]


@pytest.mark.parametrize("flag", ["--save", "--rerun"])
def test_empty_output_path_is_refused(flag):
    err = refused("run", "--duration", "1", flag, "")
    assert f"{flag} path is empty" in err


# -- what an input costs ------------------------------------------------------------------
@pytest.mark.parametrize(
    "args,what",
    [
        (["--param", "segments=2000", "--duration", "1"], "GB of memory"),
        (["--param", "segments=300", "--param", "fe_substeps=50000"], "mostly plant"),
        (["--plant", "mujoco", "--param", "segments=400", "--duration", "150"], "mostly steps"),
    ],
)
def test_a_run_beyond_the_budget_is_refused_with_its_estimate(args, what):
    start = time.perf_counter()
    status, _, err = run_main("run", *args)
    assert status == 2 and time.perf_counter() - start < 5  # refused before it starts
    assert_one_line(err)
    assert what in err and "MJSAT_MAX_SECONDS" in err


def test_data_samples_from_a_spec_file_are_budgeted(tmp_path):
    path = write_json(tmp_path / "big.json", {"controller": "deepc", "data": {"samples": 10**12}})
    err = refused("run", "--spec", path)
    assert "mostly data" in err


def test_modes_count_is_budgeted():
    err = refused("modes", "--count", "1000000")
    assert "--count 1000000" in err


def test_limits_are_raised_by_environment(monkeypatch):
    spec = make_spec(segments=300, fe_substeps=50000)
    with pytest.raises(ValueError, match="MJSAT_MAX_SECONDS"):
        budget.check_budget(spec)
    monkeypatch.setenv("MJSAT_MAX_SECONDS", "1e6")
    assert budget.check_budget(spec).seconds > budget.MAX_SECONDS
    monkeypatch.setenv("MJSAT_MAX_MEMORY_MB", "1")
    with pytest.raises(ValueError, match="MJSAT_MAX_MEMORY_MB"):
        budget.check_budget(spec)
    monkeypatch.setenv("MJSAT_MAX_MEMORY_MB", "lots")
    with pytest.raises(ValueError, match="MJSAT_MAX_MEMORY_MB='lots'"):
        budget.check_budget(spec)


@pytest.mark.parametrize(
    "params",
    [
        Params(),
        Params(segments=100),
        Params(EI=50.0, J=100.0, rho=5.0, L=3.0),
        Params(segments=5, control_dt=0.1),
    ],
)
def test_budget_predicts_mujocos_automatic_step(params):
    # The budget's closed form for the stiffest mode against the compiled model's own modes
    # (to the whole sub-step: the closed form is within 1 % of omega_max).
    assert budget.mujoco_substeps(params) == mjcf.substeps(params)


def test_budget_bounds_the_fe_build_memory():
    # numpy reports its buffers to tracemalloc: the peak while the FE plant of 200 segments
    # is built (its 1203 x 1203 period map and the step's temporaries) against the estimate.
    import tracemalloc

    from mjsat.plants.fe import FEPlant

    params = Params(segments=200)
    tracemalloc.start()
    try:
        FEPlant(params)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    _, _, estimate = budget.plant_cost("fe", params)
    assert peak <= estimate <= 3 * peak


def test_every_study_and_preset_fits_the_budget():
    for path in sorted(glob.glob(os.path.join(os.path.dirname(__file__), "..", "studies", "*"))):
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
        box = data.get("random", {})
        if box:  # 20 samples stand for the study's (building 2000 specs takes 6 s)
            box["samples"] = min(box["samples"], 20)
            corners = itertools.product(*(box[n] for n in ("EI", "J", "rho")))
            for EI, J, rho in corners:  # and the box's corners, on the heavier plant
                budget.check_budget(
                    make_spec(plant="mujoco", controller="deepc", EI=EI, J=J, rho=rho)
                )
        for episode in specfile.parse(data, text="", default_name="study").episodes:
            budget.check_budget(episode.spec)
    for plant, controller, preset in itertools.product(PLANTS, CONTROLLERS, PRESETS):
        budget.check_budget(make_spec(plant=plant, controller=controller, preset=preset))


# -- spec files ------------------------------------------------------------------------
def test_endless_spec_file_is_refused_unread():
    start = time.perf_counter()
    status, _, err = run_main("run", "--spec", "/dev/zero")
    assert status == 2 and time.perf_counter() - start < 2
    assert_one_line(err)
    assert "/dev/zero" in err and str(MAX_SPEC_BYTES) in err


def test_long_values_are_cut_in_the_message(tmp_path):
    path = write_json(tmp_path / "long.json", {"plant": "x" * 500_000})
    err = refused("run", "--spec", path)
    assert len(err) < cli.MAX_MESSAGE + 100 and "unknown plant 'xxx" in err


def test_deeply_nested_spec_is_refused(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text('{"a":' * 100_000 + "1" + "}" * 100_000)
    err = refused("run", "--spec", str(path))
    assert "nests deeper" in err


@pytest.mark.parametrize("text", ['{"plant":', '{"seed": 1' + "0" * 5000 + "}"])
def test_json_errors_name_the_file(tmp_path, text):
    path = tmp_path / "broken.json"
    path.write_text(text)
    err = refused("run", "--spec", str(path))
    assert "broken.json" in err and "not valid JSON" in err


# -- parameter ranges ----------------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("item", ["EI=1e308", "control_dt=1e308", "L=1e308", "J=-1e308"])
def test_extreme_parameters_name_their_range(plant, item):
    err = refused("run", "--plant", plant, "--duration", "1", "--param", item)
    name = item.partition("=")[0]
    lo, hi, unit = RANGES[name]
    assert f"{name}=" in err and f"[{lo:g}, {hi:g}]" in err and unit in err


@pytest.mark.parametrize(
    "flag,value,unit", [("--reference", "1e308", "rad"), ("--impulse", "-1e12", "N·m")]
)
def test_extreme_reference_and_impulse_name_their_range(flag, value, unit):
    err = refused("run", "--duration", "1", f"{flag}={value}", "--json")
    assert "outside its accepted range" in err and unit in err


def test_linearize_is_budgeted(monkeypatch):
    # 300 links at the auto step: 2173 products of 602 x 602 matrices (137 s measured).
    monkeypatch.setenv("MJSAT_MAX_SECONDS", "60")
    err = refused("linearize", "--plant", "mujoco", "--param", "segments=300")
    assert "linearizing the mujoco plant" in err


def test_existing_parameter_sets_lie_in_the_ranges():
    from tests.support import OTHER_PARAMS

    # The extremes the other tests use: the analytic limits, a rigid beam, a diverging plant.
    for params in OTHER_PARAMS + [Params(J=1e12), Params(J=1e-12), Params(EI=1e9)]:
        assert Params.from_dict(params.to_dict()) == params
    Params(EI=2.0, J=1.0, rho=2.0, fe_substeps=40, segments=400)


def test_the_corners_of_the_ranges_run_or_fail_cleanly():
    # A few control periods at each corner of (EI, J, rho, L, control_dt) on the FE plant:
    # either the run completes, or it is detected as diverging (exit 1), never an overflow.
    names = ("EI", "J", "rho", "L", "control_dt")
    outcomes = set()
    for corner in itertools.product(*((RANGES[n][0], RANGES[n][1]) for n in names)):
        args = ["run", "--controller", "pd", "--duration", repr(3 * corner[-1]), "--json"]
        for name, value in zip(names, corner, strict=True):
            args += ["--param", f"{name}={value!r}"]
        status, out, err = run_main(*args)
        assert status in (0, 1), err
        assert "Traceback" not in err and "internal error" not in err
        assert "error" not in err.splitlines()[0] if status == 0 and err else True
        if status == 0:
            assert np.isfinite(json.loads(out)["cost"])
        outcomes.add(status)
    assert outcomes == {0, 1}


def test_too_light_mujoco_links_are_refused():
    status, _, err = run_main(
        "run", "--plant", "mujoco", "--duration", "0.001", "--param", "rho=0.001",
        "--param", "L=0.01", "--param", "control_dt=0.0001",
    )  # fmt: skip
    assert status == 2
    assert_one_line(err)
    assert "too light" in err


# -- hostile trajectories for score ---------------------------------------------------------
@pytest.fixture
def saved(tmp_path):
    path = tmp_path / "good.npz"
    assert run_main("run", "--duration", "1", "--save", str(path))[0] == 0
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize(
    "change,message",
    [
        ({"settings": np.array("[1, 2]")}, "'settings' must be a JSON object"),
        ({"params": np.array("not json")}, "'params' is not valid JSON"),
        ({"tip_angle": np.array(["a", "b"])}, "'tip_angle' holds <U1 values"),
        ({"tip_angle": np.zeros((20, 2))}, "'tip_angle' has shape (20, 2)"),
        ({"beam_points": np.zeros((20, 21))}, "'beam_points' has shape (20, 21)"),
        ({"time": np.arange(3.0)}, "unequal length"),
    ],
)
def test_score_refuses_hand_edited_trajectories(tmp_path, saved, change, message):
    path = tmp_path / "edited.npz"
    np.savez(path, **(saved | change))
    err = refused("score", str(path))
    assert message in err


def test_score_refuses_a_device():
    start = time.perf_counter()
    status, _, err = run_main("score", "/dev/zero")
    assert status == 2 and time.perf_counter() - start < 2
    assert_one_line(err)
    assert "not a regular file" in err


def test_score_refuses_a_text_file_named_npz(tmp_path):
    path = tmp_path / "text.npz"
    path.write_text("hello\n")
    err = refused("score", str(path))
    assert "not a .npz archive" in err and "pickle" not in err


# -- broken output, warnings, other messages -----------------------------------------------
def test_stdout_full_or_closed_is_one_line_and_exit_1():
    with open("/dev/full", "w") as full:
        out = subprocess.run(
            mjsat_command("modes", "--json"),
            stdout=full, stderr=subprocess.PIPE, text=True, timeout=60,
        )  # fmt: skip
    assert out.returncode == 1
    assert_one_line(out.stderr)
    assert "No space left" in out.stderr
    closed = subprocess.run(
        mjsat_command("modes"),
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=lambda: os.close(1),  # the child starts with stdout closed
    )
    assert closed.returncode == 1
    assert_one_line(closed.stderr)
    assert "stdout is closed" in closed.stderr


def test_ascii_stdout_replaces_what_it_cannot_show():
    out = run_process("linearize", env={**os.environ, "PYTHONIOENCODING": "ascii"})
    assert out.returncode == 0 and out.stderr == ""
    assert "hub torque tau [N?m]" in out.stdout


def test_many_analytic_modes_warn_nothing():
    # Past mode 226 (beta L > 710) cosh overflows: the characteristic function must not warn.
    status, out, err = run_main("modes", "--count", "300", "--json")
    assert status == 0 and err == ""
    omega = json.loads(out)["omega"]
    assert len(omega) == 300 and np.all(np.diff(omega) > 0)


def test_figures_on_a_file_says_it_is_a_file(tmp_path):
    path = tmp_path / "afile"
    path.write_text("")
    err = refused("figures", str(path))
    assert "is a file, not a folder" in err


# -- Ctrl-C ---------------------------------------------------------------------------------
@pytest.mark.parametrize("error", [SystemError, ImportError, OSError])
def test_an_error_that_follows_a_ctrl_c_is_the_interrupt(monkeypatch, capsys, error):
    # A KeyboardInterrupt that crosses C code (an extension module's import under way, as
    # on a loaded machine at the moment of the Ctrl-C) can come back as another error.
    def interrupted(args, params):
        monkeypatch.setitem(cli._interrupt, "received", True)  # the SIGINT handler's mark
        raise error("returned a result with an exception set")

    monkeypatch.setitem(cli.COMMANDS, "modes", (interrupted, print))
    assert cli.main(["modes"]) == 130
    err = capsys.readouterr().err
    assert err == "mjsat: interrupted\n"


@pytest.mark.parametrize(
    "args",
    [
        ["run", "--duration", "40000"],  # in the Python loop
        ["run", "--duration", "0.05", "--param", "segments=500"],  # inside BLAS for seconds
        ["table"],  # runs on threads, which an orderly stop would wait for
    ],
    ids=["loop", "blas", "threads"],
)
def test_ctrl_c_stops_a_command_within_a_second(args):
    process = subprocess.Popen(
        mjsat_command(*args),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(2.0)  # imports done, the run under way
    assert process.poll() is None
    sent = time.perf_counter()
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=10)
    # Within a second on a quiet machine (mjsat.cli ends the process 0.8 s after the signal at
    # the latest); CI runs five suites at once on two cores, so the test allows 3 s.
    assert time.perf_counter() - sent < 3.0
    assert process.returncode == 130
    assert err == "mjsat: interrupted\n" and out == ""


@pytest.mark.parametrize(
    "argv0,handler", [("-m", "interrupted"), ("/bin/other", "default_int_handler")]
)
def test_ctrl_c_while_the_command_loads_is_handled_only_for_the_command(argv0, handler):
    # "-m" is argv[0] while `python -m mjsat` imports the package; a program that imports
    # mjsat keeps Python's own Ctrl-C.
    code = (
        f"import signal, sys; sys.argv[0] = {argv0!r}; import mjsat; "
        "print(signal.getsignal(signal.SIGINT).__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == handler, out.stderr


# -- any input ------------------------------------------------------------------------------
WORDS = st.sampled_from(
    ["0", "1", "-1", "2.5", "1e308", "-1e308", "nan", "inf", "", " ", "x" * 300, "é·m²",
     "fe", "mujoco", "analytic", "none", "pd", "lyapunov", "deepc", "noise", "auto", "0.01"]
)  # fmt: skip
PARAMS = st.builds(
    "{}={}".format,
    st.sampled_from(sorted(RANGES) + ["mujoco_model", "bogus", ""]),
    WORDS,
)
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | WORDS,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(WORDS, inner, max_size=3),
    max_leaves=8,
)
SPEC_FIELDS = st.sampled_from(
    ["plant", "controller", "scenario", "duration", "seed", "reference", "impulse", "preset",
     "params", "config", "data", "torque_limit", "bogus"]
)  # fmt: skip
SPECS = st.dictionaries(SPEC_FIELDS, JSON_VALUES, max_size=4) | JSON_VALUES


@st.composite
def command_lines(draw):
    """A command line: a command, some of its flags with hostile values."""
    command = draw(st.sampled_from(["run", "modes", "score", "linearize", "mjcf", "bogus"]))
    flags = {
        "run": ["--plant", "--controller", "--scenario", "--reference", "--duration",
                "--impulse", "--seed", "--torque-limit", "--preset", "--data-from", "--spec",
                "--save"],
        "modes": ["--plant", "--count"],
        "linearize": ["--plant"],
        "mjcf": ["-o"],
    }.get(command, [])  # fmt: skip
    args = [command]
    if command == "score":
        args.append(draw(st.sampled_from(["SPEC", "GOOD", "/dev/null", "/nonexistent", "."])))
    for flag in draw(st.lists(st.sampled_from(flags), max_size=4)) if flags else []:
        value = draw(WORDS)
        if flag in ("--spec", "--save", "-o"):
            value = draw(st.sampled_from(["SPEC", "OUT", "", "/dev/zero", "/nonexistent/x"]))
        args += [flag, value]
    args += [a for p in draw(st.lists(PARAMS, max_size=2)) for a in ("--param", p)]
    if draw(st.booleans()):
        args.append("--json")
    if command == "run" and "--duration" not in args:
        args += ["--duration", draw(st.sampled_from(["0.05", "1", "10"]))]
    return args, draw(SPECS)


@pytest.fixture(scope="module")
def good_trajectory(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.npz"
    assert run_main("run", "--duration", "1", "--save", str(path))[0] == 0
    return str(path)


@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(command_lines())
def test_any_command_line_exits_cleanly(tmp_path, monkeypatch, good_trajectory, case):
    # Each example is bounded by the budget itself: at most 2 s and 1 GB estimated.
    monkeypatch.setenv("MJSAT_MAX_SECONDS", "2")
    monkeypatch.setenv("MJSAT_MAX_MEMORY_MB", "1024")
    monkeypatch.chdir(tmp_path)  # `mjsat mjcf` without -o writes assets/ under the cwd
    args, spec = case
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(spec, allow_nan=True))
    names = {"SPEC": str(spec_path), "GOOD": good_trajectory, "OUT": str(tmp_path / "out")}
    args = [names.get(a, a) for a in args]
    status, out, err = run_main(*args)
    assert status in (0, 1, 2, 130), (args, err)
    assert err.count("\n") <= 1 and "Traceback" not in err, (args, err)
    assert "internal error" not in err, (args, err)
    if "--json" in args and status == 0:
        assert isinstance(json.loads(out), dict) and out.count("\n") == 1, args
    elif "--json" in args:
        assert out == "", (args, out)
