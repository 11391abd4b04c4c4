"""Reliability: every bad input through the CLI, failures detected, runs repeatable."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjsat import experiment
from mjsat.control import CONTROLLERS
from mjsat.control.hankel import hankel
from mjsat.params import Params
from mjsat.plants import PLANTS, make_plant
from mjsat.scenarios import SCENARIOS
from mjsat.spec import RunSpec, make_spec
from mjsat.trajectory import ARRAYS, Trajectory

BAD_CLI = [
    (["run", "--param", "rho"], "'rho'"),  # malformed --param
    (["run", "--param", "EI=abc"], "EI='abc'"),
    (["run", "--param", "zeta=1"], "'zeta'"),  # unknown name (valid listed)
    (["run", "--param", "L=-5"], "L=-5"),  # non-positive physical value
    (["run", "--param", "EI=inf"], "EI=inf"),  # non-finite
    (["run", "--param", "segments=0"], "segments=0"),
    (["run", "--duration", "-1"], "duration=-1"),
    (["run", "--controller", "hinf"], "'hinf'"),
    (["run", "--scenario", "storm"], "'storm'"),
    (["run", "--plant", "abaqus"], "'abaqus'"),
    (["run", "--reference", "nan"], "'nan'"),
    (["run", "--impulse=-inf"], "'-inf'"),
    (["run", "--seed", "-3"], "seed=-3"),
    (["run", "--rerun", "/no/such/folder/r.rrd"], "/no/such/folder/r.rrd"),
    (["table", "--plants", "fe,ansys"], "'ansys'"),
    (["mjcf", "-o", "/no/such/folder/m.xml"], "/no/such/folder/m.xml"),
    (["run", "--save", "/no/such/folder/x.npz"], "/no/such/folder/x.npz"),
    (["modes", "--param", "J=nan"], "J=nan"),
    (["modes", "--param", "rho=0"], "rho=0"),
    (["modes", "--plant", "abaqus"], "abaqus"),
    (["modes", "--count", "0"], "'0'"),
    (["modes", "--plant", "fe", "--count", "1000"], "count=1000"),
    (["run", "--duration", "inf"], "'inf'"),
    (["run", "--duration", "1e9"], "duration=1000000000.0"),
    (["run", "--torque-limit", "0"], "torque_limit=0.0"),
    (["run", "--torque-limit=-2"], "torque_limit=-2.0"),
    (["run", "--torque-limit", "nan"], "--torque-limit"),
    (["run", "--torque-limit", "inf"], "--torque-limit"),
]


@pytest.mark.parametrize("args,named", BAD_CLI, ids=[" ".join(a) for a, _ in BAD_CLI])
def test_bad_input_exits_2_naming_the_value(run_cli, args, named):
    out = run_cli(*args)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""


@pytest.mark.parametrize(
    "kind,named",
    [
        ("controller", "none, pd, lyapunov, deepc"),
        ("scenario", "nominal, uncertainty, noise"),
        ("plant", "fe, mujoco"),
    ],
)
def test_unknown_names_list_valid_choices(run_cli, kind, named):
    out = run_cli("run", f"--{kind}", "bogus")
    assert out.returncode == 2 and named in out.stderr


def test_output_path_is_checked_before_the_run(run_cli, tmp_path):
    # a 40,000 s run would take minutes: failing at once shows the check comes first
    out = run_cli("run", "--duration", "40000", "--save", str(tmp_path))
    assert out.returncode == 2 and "is a directory" in out.stderr


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 not really a zip", b"\x93NUMPY garbage"])
def test_corrupted_npz_through_cli(run_cli, tmp_path, content):
    path = tmp_path / "broken.npz"
    path.write_bytes(content)
    out = run_cli("score", str(path))
    assert out.returncode == 2 and "broken.npz" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


@pytest.mark.parametrize("damage", ["npy", "nan", "empty"])
def test_damaged_trajectories_through_cli(run_cli, tmp_path, damage):
    traj = experiment.run(make_spec(duration=1.0)).trajectory
    if damage == "npy":
        path = tmp_path / "run.npy"
        np.save(path, traj.tip_angle)
    else:
        path = tmp_path / "run.npz"
        if damage == "nan":
            traj.tip_angle[3] = np.nan
        else:
            for name in ARRAYS:
                setattr(traj, name, getattr(traj, name)[:0])
        traj.save(path)
    out = run_cli("score", str(path))
    assert out.returncode == 2 and str(path) in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_foreign_npz_through_cli(run_cli, tmp_path):
    path = tmp_path / "foreign.npz"
    np.savez(path, time=np.arange(3.0), hub_angle=np.zeros(3))
    out = run_cli("score", str(path))
    assert out.returncode == 2 and "not an mjsat trajectory" in out.stderr


def test_diverging_closed_loop_exits_1_with_the_time(run_cli):
    # The printed Lyapunov law under a 0.05 s hold diverges (docs/REPRODUCTION.md §3).
    out = run_cli("run", "--controller", "lyapunov", "--preset", "as_written", "--json")
    assert out.returncode == 1 and out.stdout == ""
    # the tip deflection passes L/2 (the run's physical bound) after 1.05 s
    assert "diverged at t=1.05 s" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_forced_osqp_failure_still_completes_with_finite_torque():
    from mjsat.control.deepc import DeePC
    from mjsat.datapolicy import deepc_data

    spec = make_spec(controller="deepc", duration=20.0)
    ctrl = DeePC.build(
        deepc_data(spec),
        0.05,
        spec.config.replace(solver="osqp"),
        osqp_settings={"max_iter": 1, "eps_abs": 1e-12, "eps_rel": 1e-12},
    )
    plant = make_plant("fe", Params())
    plant.reset()
    traj = experiment.simulate(plant, ctrl, 20.0)
    assert np.all(np.isfinite(traj.torque))
    diagnostics = ctrl.diagnostics()
    assert diagnostics["solver_failures"] > 0
    assert diagnostics["solver_failures"] == diagnostics["solves"]


def _same(a: Trajectory, b: Trajectory) -> None:
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize(
    "plant,controller,scenario", list(itertools.product(PLANTS, CONTROLLERS, SCENARIOS))
)
def test_same_seed_bit_identical(plant, controller, scenario):
    spec = make_spec(
        plant=plant,
        controller=controller,
        scenario=scenario,
        duration=10.0,
        seed=7,
        **{"data.samples": 1200},
    )
    a = experiment.run(spec).trajectory
    b = experiment.run(RunSpec.from_json(spec.to_json())).trajectory
    _same(a, b)
    if scenario == "noise" or controller == "deepc":
        c = experiment.run(make_spec(spec, seed=8)).trajectory
        assert not np.array_equal(a.tip_angle, c.tip_angle)


def test_reused_controller_repeats_its_run_bit_for_bit():
    from mjsat.control.deepc import DeePC
    from mjsat.datapolicy import deepc_data
    from mjsat.experiment import simulate

    spec = make_spec(controller="deepc", **{"config.sample_period": 0.5, "data.samples": 1200})
    ctrl = DeePC.build(deepc_data(spec), 0.05, spec.config)
    runs = []
    for _ in range(2):
        plant = make_plant("fe", Params())
        plant.reset()
        runs.append(simulate(plant, ctrl, 20.0))
    _same(*runs)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(st.floats(-20.0, 20.0), st.sampled_from(PLANTS))
def test_bounded_torque_keeps_plants_finite(amplitude, plant):
    sim = make_plant(plant, Params())
    rng = np.random.default_rng(0)
    for tau in amplitude * rng.uniform(-1, 1, 200):
        meas = sim.step(tau)
    assert np.all(np.isfinite(sim.beam_points(5))) and np.isfinite(meas.tip_angle)
    assert np.isfinite(sim.energy())


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(1, 6), st.integers(8, 20), st.integers(0, 2**31))
def test_hankel_svd_reduction_keeps_the_range(order, depth, seed):
    """Data of an order-`order` recurrence: rank H = order, and H V1 spans range(H)."""
    rng = np.random.default_rng(seed)
    roots = rng.uniform(-0.95, 0.95, order)
    coeffs = np.poly(roots)  # w_k = -sum c_i w_{k-i}
    w = list(rng.standard_normal(order))
    for _ in range(200):
        w.append(-np.dot(coeffs[1:], w[-1 : -order - 1 : -1]))
    H = hankel(np.array(w), depth)
    W, s, Vt = np.linalg.svd(H, full_matrices=False)
    r = int(np.sum(s > 1e-9 * s[0]))
    assert r == order
    reduced = H @ Vt[:r].T
    # every column of H is a combination of the reduced columns, and vice versa
    coef, *_ = np.linalg.lstsq(reduced, H, rcond=None)
    assert np.allclose(reduced @ coef, H, atol=1e-8 * np.abs(H).max())
    assert np.linalg.matrix_rank(reduced, tol=1e-9 * s[0]) == r
