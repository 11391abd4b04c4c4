"""The MuJoCo physics step: ``mujoco_timestep="auto"`` against the stability
limit it is derived from, the explicit-step check, and a property test over
a box of plants (modes against the analytic ones, closed-loop runs whose
energy equals the hub torque's work)."""

from __future__ import annotations

import json
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # dm_control: no display, never GLFW

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjsat import cli, experiment, mjcf, mjmodes, modal, suite
from mjsat.errors import ParameterError, SimulationError
from mjsat.params import Params
from mjsat.plants.mujoco import (
    MujocoPlant,
    frequencies,
    mujoco_initial_states,
    rollout_mujoco,
)
from mjsat.spec import make_spec
from mjsat.trajectory import Trajectory

#: A light, short plant whose stiffest mode (1246 rad/s) needs a step below
#: 1.44 ms, where the paper's 0.005 s is unstable.
SMALL = {"EI": 50.0, "J": 100.0, "rho": 5.0, "L": 3.0}
KINDS = ("links", "flexcomp")


def _omega_max(params: Params) -> float:
    return float(mjmodes.linear_modes(mjcf.build_spec(params).compile())[-1])


# ------------------------------------------------------------ auto step
@pytest.mark.parametrize("kind", KINDS)
def test_auto_is_the_papers_step_for_the_papers_plant(kind):
    params = Params(mujoco_model=kind)
    assert params.mujoco_timestep == "auto"
    plant = MujocoPlant(params)
    assert plant.model.opt.timestep == 0.005
    assert plant.params.mujoco_timestep == 0.005 and plant.nstep == 10
    assert mjcf.resolve_timestep(params) == params.replace(mujoco_timestep=0.005)


@pytest.mark.parametrize("kind", KINDS)
def test_auto_for_a_small_plant_is_the_largest_stable_divisor(kind):
    """control_dt / n for the fewest n with the step below 0.9 · 2/ω_max,
    ω_max from the model's own eigenvalues (independently of the code under
    test's arithmetic)."""
    params = Params(mujoco_model=kind, **SMALL)
    limit = mjmodes.STABILITY_MARGIN * 2.0 / _omega_max(params)
    plant = MujocoPlant(params)
    dt, n = plant.params.mujoco_timestep, plant.nstep
    assert dt == plant.model.opt.timestep
    assert n * dt == pytest.approx(params.control_dt, rel=1e-12)
    assert dt <= limit < params.control_dt / (n - 1)
    expected = {"links": 35, "flexcomp": 16}[kind]  # 1.43 ms; 3.125 ms
    assert n == expected
    # the explicit check agrees: the auto step passes, the next larger fails
    mjcf.build_model(params.replace(mujoco_timestep=dt))
    with pytest.raises(ParameterError, match="too large"):
        mjcf.build_model(params.replace(mujoco_timestep=params.control_dt / (n - 1)))


@pytest.mark.parametrize(
    "control_dt,limit,expected",
    [
        (0.05, 0.0051788, 10),
        (0.05, 0.00144, 35),
        (0.05, 0.005, 10),
        (0.05, 1.0, 10),
        (0.03, 0.03 / 7, 7),
        (0.03, 0.004, 8),
        (0.002, 1.0, 1),
        (0.05, 0.0049999, 11),
    ],
)
def test_auto_substeps(control_dt, limit, expected):
    """The fewest n with control_dt/n at most the limit and 0.005 s."""
    n = mjmodes.auto_substeps(control_dt, limit)
    assert n == expected
    bound = min(limit, mjmodes.MAX_AUTO_TIMESTEP)
    assert control_dt / n <= bound
    assert n == 1 or control_dt / (n - 1) > bound


def test_auto_never_exceeds_the_papers_step():
    """Softer plants would allow a coarser step; auto stays at 0.005 s (the
    uncertainty scenario's plant allows 7.3 ms, flexcomp 11.5 ms)."""
    for params in (Params(rho=40.0, J=800.0), Params(mujoco_model="flexcomp")):
        assert mjmodes.STABILITY_MARGIN * 2.0 / _omega_max(params) > 0.007
        assert mjcf.resolve_timestep(params).mujoco_timestep == 0.005


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("changes", [{}, SMALL])
def test_the_limit_is_the_models_stability_limit(kind, changes):
    """Bypassing the check, 200 control periods of free motion from a tip
    deflection: 3 % below 2/ω_max the energy stays within 1 % of its
    initial value, 3 % above it grows more than 100-fold or the plant stops
    with a SimulationError (links: within 16 periods).  The flexcomp rod too:
    its soft edge constraints do not lower the limit, and above it its
    energy grows 10³–10⁴-fold and then stays bounded, below the plant's
    velocity check, so only the step check guards it."""
    params = Params(mujoco_model=kind, **changes)
    edge = 2.0 / _omega_max(params)
    for factor in (0.97, 1.03):
        plant = MujocoPlant(params)
        plant.model.opt.timestep = factor * edge
        plant.reset(tip_deflection=0.02 * params.L)
        initial, peak = plant.energy(), 0.0
        try:
            for _ in range(200):
                plant.step(0.0)
                peak = max(peak, abs(plant.energy() / initial - 1.0))
        except SimulationError:
            peak = math.inf
        if factor < 1.0:
            assert peak < 0.01, (factor, peak)
        else:
            assert peak > 100.0, (factor, peak)


@pytest.mark.parametrize("kind", KINDS)
def test_written_mjcf_carries_the_auto_step(kind, tmp_path):
    """``mjsat mjcf`` writes the resolved step (to MuJoCo's 6 digits)."""
    params = Params(mujoco_model=kind, **SMALL)
    n = {"links": 35, "flexcomp": 16}[kind]
    path = mjcf.write_mjcf(params, str(tmp_path / "small.xml"))
    model = mujoco.MjModel.from_xml_path(path)
    assert model.opt.timestep == pytest.approx(0.05 / n, rel=1e-6)
    assert model.opt.timestep <= mjmodes.max_stable_timestep(model)


def test_suite_physics_steps_at_the_auto_step():
    """The dm_control environment of the small plant sub-steps at the plant's
    resolved step and follows the plant driven by the same torques."""
    params = Params(**SMALL)
    env = suite.load("flexsat", "slew", task_kwargs={"params": params, "time_limit": 1.0})
    assert env.physics.timestep() == pytest.approx(0.05 / 35, rel=1e-15)
    assert env.physics.params.mujoco_timestep == env.physics.timestep()
    plant = MujocoPlant(params)
    env.reset()
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, size=20)
    for a in actions:
        env.step(np.array([a]))
        expected = plant.step(a * env.task.max_torque)
    assert env.physics.tip_angle() == pytest.approx(expected.tip_angle, rel=1e-12, abs=1e-15)
    assert env.physics.data.time == pytest.approx(1.0, rel=1e-12)


# ------------------------------------------------------ explicit steps
def test_an_explicit_step_wins_and_is_checked():
    plant = MujocoPlant(Params(mujoco_timestep=0.0025))
    assert plant.model.opt.timestep == 0.0025 and plant.nstep == 20
    with pytest.raises(ParameterError, match=r"mujoco_timestep=0\.005 is too large.*< 0\.00144 s"):
        MujocoPlant(Params(mujoco_timestep=0.005, **SMALL))


def _cli(capsys, *argv) -> tuple[int, str, str]:
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_cli_small_plant_runs_with_auto_and_records_the_step(capsys, tmp_path):
    small = [a for k, v in SMALL.items() for a in ("--param", f"{k}={v:g}")]
    path = tmp_path / "run.npz"
    status, out, err = _cli(
        capsys,
        "run",
        "--plant",
        "mujoco",
        *small,
        "--duration",
        "5",
        "--impulse",
        "1",
        "--save",
        str(path),
        "--json",
    )
    assert status == 0, err
    assert json.loads(out)["plant"] == "mujoco"
    traj = Trajectory.load(path)
    assert traj.params.mujoco_timestep == pytest.approx(0.05 / 35, rel=1e-15)
    status, out, err = _cli(
        capsys, "run", "--plant", "mujoco", *small, "--param", "mujoco_timestep=0.005"
    )
    assert status == 2 and "mujoco_timestep=0.005" in err and err.count("\n") == 1


def test_timestep_strings_parse():
    assert Params.from_strings(["mujoco_timestep=auto"]).mujoco_timestep == "auto"
    p = Params.from_strings(["mujoco_timestep=0.002"])
    assert p.mujoco_timestep == 0.002 and isinstance(p.mujoco_timestep, float)
    assert Params.from_dict(p.to_dict()) == p
    assert Params.from_dict(Params().to_dict()) == Params()


@pytest.mark.parametrize("value", ["fast", "Auto", "", "0.005s"])
def test_bad_timestep_strings_name_the_value(value):
    with pytest.raises(
        ParameterError, match=f"mujoco_timestep={value!r} must be a number > 0 or 'auto'"
    ):
        Params(mujoco_timestep=value)
    if value:
        with pytest.raises(ParameterError, match=f"mujoco_timestep={value!r}"):
            Params.from_strings([f"mujoco_timestep={value}"])


@pytest.mark.parametrize("value", [0.0, -0.005, math.inf, True])
def test_bad_timestep_numbers_name_the_value(value):
    with pytest.raises(ParameterError, match=f"mujoco_timestep={value!r}"):
        Params(mujoco_timestep=value)


def test_rollout_rejects_models_with_different_steps():
    """One substeps count for all episodes: auto steps that differ are refused."""
    models, X0 = mujoco_initial_states([Params(), Params(**SMALL)])
    assert models[0].opt.timestep != models[1].opt.timestep
    with pytest.raises(ParameterError, match=r"differ \(0\.00142857, 0\.005 s\)"):
        rollout_mujoco(models, X0, np.zeros((2, 3)), 10)


# ------------------------------------------------------ property test
PAPER = Params()
box = st.builds(
    Params,
    EI=st.floats(0.25 * PAPER.EI, 4.0 * PAPER.EI),
    J=st.floats(0.25 * PAPER.J, 4.0 * PAPER.J),
    rho=st.floats(0.25 * PAPER.rho, 4.0 * PAPER.rho),
    L=st.floats(0.25 * PAPER.L, 4.0 * PAPER.L),
)


@settings(
    max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(box)
def test_default_plant_over_a_box_of_parameters(params):
    """EI, J, ρ, L within ×¼…×4 of the paper's, default numerics: the model
    builds, its first three modes are within 1 % of the analytic ones (the
    links model's error depends only on J/(ρL³) and N; the worst over the box,
    0.36 % on mode 3 at J/(ρL³) ≈ 0.011, is at the paper's level), and a 20 s
    Lyapunov run stays bounded: replayed open loop, the plant's energy at the
    end equals the hub torque's work Σ τ_k Δθ_k to 25 %.  Semi-implicit Euler
    conserves a modified energy, so the measured one reads the stiffest modes'
    share off by O((ω·dt)²) without drifting: 0.85 % at the box's corners,
    4.3 % at EI 30, J 100, ρ 5, L 3; a step 3 % above the stability limit
    grows the energy over 100-fold (test_the_limit_is_the_models_stability_limit)."""
    analytic = modal.frequencies(params, 3)
    np.testing.assert_allclose(frequencies(params, 3), analytic, rtol=0.01)
    traj = experiment.run(
        make_spec(plant="mujoco", controller="lyapunov", params=params, duration=20.0)
    ).trajectory
    dt = traj.params.mujoco_timestep
    assert dt <= mjmodes.STABILITY_MARGIN * 2.0 / _omega_max(params)
    plant = MujocoPlant(traj.params)
    plant.reset()
    theta = [plant.measure().hub_angle]
    for tau in traj.torque:
        theta.append(plant.step(tau).hub_angle)
    np.testing.assert_array_equal(theta[:-1], traj.hub_angle)
    work = float(np.sum(traj.torque * np.diff(theta)))
    assert work > 0
    assert plant.energy() == pytest.approx(work, rel=0.25)
