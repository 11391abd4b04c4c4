"""The MuJoCo plant against independent references: the analytic modes, the
FE plant, conservation of energy, rigid-body momentum, exact kinematics."""

from __future__ import annotations

import json
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # dm_control: no display, never GLFW

import mujoco
import numpy as np
import pytest

from mjsat import mjcf, modal
from mjsat.errors import ParameterError, SimulationError
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Disturbance
from mjsat.plants.fe import FEPlant
from mjsat.plants.mujoco import MujocoPlant, beam_points, frequencies, measurement
from mjsat.validate import nrmse

HERE = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(HERE, "data", "mujoco_reference.json"), encoding="utf-8") as _f:
    REFERENCE = json.load(_f)

# The paper's parameters and three other sets with different inertia ratios
# J/(ρL³) (which, with N, fixes the relative errors): a heavier hub, a stiffer
# shorter beam on a light hub, and an almost pinned-free beam.
PARAMETER_SETS = [{}, {"J": 800.0}, {"EI": 300.0, "J": 100.0, "L": 4.0}, {"J": 50.0}]


@pytest.mark.parametrize("changes", PARAMETER_SETS)
def test_links_modes_within_half_a_percent_of_analytic(changes):
    params = Params(**changes)
    analytic = modal.frequencies(params, 3)
    omega = frequencies(params, 3)
    assert np.all(np.abs(omega / analytic - 1) < 0.005), omega / analytic - 1


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_mode_errors_match_the_measured_reference(kind):
    """Regression: the measured mode errors (tests/data) at N = 20 and the
    convergence study; a change of model layout shows here."""
    params = Params(mujoco_model=kind)
    analytic = modal.frequencies(params, 4)
    key = "mujoco" if kind == "links" else "flexcomp"
    errors = frequencies(params, 4) / analytic - 1
    assert errors == pytest.approx(REFERENCE["mode_relative_error"][key], rel=1e-3, abs=1e-7)
    conv = REFERENCE["convergence"]
    n, expected = conv["segments"][0], conv[kind][0]
    errors = frequencies(params.replace(segments=n), 3) / modal.frequencies(params, 3) - 1
    assert errors == pytest.approx(expected, rel=1e-3)


def test_flexcomp_errors_are_the_reported_ones():
    """The flexcomp rod is measurably worse than the links model: modes 1-3
    at N = 20 are 0.17 / 1.06 / 2.2 % low (second order: 4x better at 40)."""
    err = REFERENCE["mode_relative_error"]["flexcomp"][:3]
    assert err == pytest.approx([-0.00172, -0.0106, -0.0222], rel=0.01)
    conv = REFERENCE["convergence"]["flexcomp"]
    ratio = np.array(conv[2]) / np.array(conv[3])
    assert np.all((ratio > 3.5) & (ratio < 4.5))


@pytest.fixture(scope="module")
def free_runs():
    """60 s after a 5 N·m impulse over one control period, FE and MuJoCo."""
    params = Params()
    runs = {}
    for name, plant in (
        ("fe", FEPlant(params)),
        ("links", MujocoPlant(params)),
        ("flexcomp", MujocoPlant(params.replace(mujoco_model="flexcomp"))),
    ):
        plant.reset()
        rows = [plant.step(5.0 if k == 0 else 0.0) for k in range(1200)]
        runs[name] = {
            f: np.array([getattr(r, f) for r in rows])
            for f in ("time", "hub_angle", "hub_rate", "tip_deflection", "root_curvature")
        }
    return runs


def test_free_response_matches_fe(free_runs):
    fe, mj = free_runs["fe"], free_runs["links"]
    assert nrmse(mj["hub_angle"], fe["hub_angle"]) < 0.005
    assert nrmse(mj["tip_deflection"], fe["tip_deflection"]) < 0.02
    ref = REFERENCE["free_response"]
    for kind, key in (("links", "mujoco"), ("flexcomp", "flexcomp")):
        for name in ("hub_angle", "tip_deflection", "root_curvature"):
            got = nrmse(free_runs[kind][name], fe[name])
            assert got == pytest.approx(ref[key][f"nrmse_{name}"], rel=0.02), (kind, name)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_impulse_gives_the_angular_momentum(kind):
    """5 N·m over one 0.05 s control period: the angular momentum about the
    hub axis, (M(q) q̇)_θ, is 0.25 N·m·s and stays so while the beam rings."""
    plant = MujocoPlant(Params(mujoco_model=kind))
    m, d = plant.model, plant.data
    hub = m.jnt_dofadr[m.joint("hub").id]
    M = np.zeros((m.nv, m.nv))
    momenta = []
    for k in range(400):
        plant.step(5.0 if k == 0 else 0.0)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        momenta.append((M @ d.qvel)[hub])
    assert momenta == pytest.approx([0.25] * 400, rel=2e-3)


def test_energy_drift_below_one_percent_over_600_s():
    plant = MujocoPlant(Params())
    plant.reset(tip_deflection=0.1)
    e0 = plant.energy()
    # elastic energy of the tip-loaded cantilever, 3EIδ²/(2L³) = 0.0144 J
    assert e0 == pytest.approx(3 * 120 * 0.01 / (2 * 125), rel=0.01)
    energies = []
    for k in range(12000):
        plant.step(0.0)
        if k % 200 == 199:
            energies.append(plant.energy())
    drift = np.max(np.abs(np.array(energies) / e0 - 1))
    assert plant.time == pytest.approx(600.0)
    assert drift < 0.01, drift


def test_flexcomp_energy_conserved_over_60_s():
    plant = MujocoPlant(Params(mujoco_model="flexcomp"))
    plant.reset(tip_deflection=0.1, hub_rate=0.01)
    e0 = plant.energy()
    for _ in range(1200):
        plant.step(0.0)
    assert plant.energy() == pytest.approx(e0, rel=0.01)


def test_mujoco_counts_the_rods_bending_energy_as_the_plant_assumes():
    """At rest with a 0.1 m tip deflection the rod's energy is all bending. MuJoCo's
    mj_energyPos counts it (4.2 and later: equal to the plant's own sum of the discrete
    rod's bending records, to rounding) or counts none of it (before 4.2, where the model
    has no joint springs), and ENERGY_COUNTS_FLEX_BENDING says which: a release that
    changes this fails here rather than doubling or dropping the plant's energy."""
    import mujoco

    from mjsat.plants.mujoco import ENERGY_COUNTS_FLEX_BENDING, flex_bending_energy

    plant = MujocoPlant(Params(mujoco_model="flexcomp"))
    plant.reset(tip_deflection=0.1)
    mujoco.mj_forward(plant.model, plant.data)
    mujoco.mj_energyPos(plant.model, plant.data)
    bending = flex_bending_energy(plant.model, plant.data)
    assert bending > 1e-3  # J: the deflected rod stores energy
    counted = bending if ENERGY_COUNTS_FLEX_BENDING else 0.0
    assert plant.data.energy[0] == pytest.approx(counted, rel=1e-9, abs=1e-12)
    assert plant.energy() == pytest.approx(bending, rel=1e-9)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_reset_state_and_measurement(kind):
    params = Params(mujoco_model=kind)
    plant = MujocoPlant(params)
    m = plant.reset(hub_angle=0.3, hub_rate=0.02, tip_deflection=0.05)
    assert (m.time, m.hub_angle, m.hub_rate) == (0.0, 0.3, pytest.approx(0.02))
    assert m.tip_deflection == pytest.approx(0.05, rel=1e-6)
    assert m.tip_angle == pytest.approx(0.3 + math.atan2(0.05, params.L), abs=1e-4)
    # the static tip-load curvature 3δ(L − x)/L³, at x = ℓ/2 (links) or 0
    x = params.element_length / 2 if kind == "links" else 0.0
    assert m.root_curvature == pytest.approx(3 * 0.05 * (params.L - x) / params.L**3, rel=0.03)
    assert m.root_curvature_rate == 0.0
    pts = plant.beam_points(11)
    assert pts.shape == (11, 3) and np.allclose(pts[:, 2], 0.0)
    assert np.allclose(pts[0], 0.0)
    assert np.allclose(pts[-1], plant.data.site("tip").xpos)
    # in the hub frame the points follow the cantilever curve
    c, s = math.cos(0.3), math.sin(0.3)
    local = pts[:, :2] @ np.array([[c, -s], [s, c]])
    xs = np.linspace(0, params.L, 11)
    curve = 0.05 * xs**2 * (3 * params.L - xs) / (2 * params.L**3)
    assert np.max(np.abs(local[:, 1] - curve)) < 2e-3
    # a moving start: the tip moves at tip_rate
    plant.reset(tip_rate=0.01)
    d = plant.data
    mujoco.mj_forward(plant.model, d)
    jac = np.zeros((3, plant.model.nv))
    mujoco.mj_jacSite(plant.model, d, jac, None, plant.model.site("tip").id)
    assert (jac @ d.qvel)[1] == pytest.approx(0.01, rel=1e-6)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_curvature_rate_is_the_derivative_of_the_curvature(kind):
    plant = MujocoPlant(Params(mujoco_model=kind))
    plant.reset(tip_deflection=0.05, tip_rate=0.02)
    before = plant.measure().root_curvature
    mujoco.mj_step(plant.model, plant.data, 1)  # q1 = q0 + dt·v1 (Euler)
    after = plant.measure()
    dt = plant.model.opt.timestep
    assert (after.root_curvature - before) / dt == pytest.approx(
        after.root_curvature_rate, rel=1e-9 if kind == "links" else 1e-3
    )


def test_hub_torque_disturbance_equals_control_torque():
    a, b = MujocoPlant(Params()), MujocoPlant(Params())
    for _ in range(5):
        ma = a.step(2.0)
        mb = b.step(0.5, Disturbance(hub_torque=1.5))
    assert np.allclose(a.data.qpos, b.data.qpos, rtol=1e-12, atol=1e-15)
    assert ma.tip_deflection == pytest.approx(mb.tip_deflection, rel=1e-12)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_beam_load_matches_fe(kind):
    """A uniform transverse load, held: the same response as the FE plant's
    load vector (to discretization error)."""
    params = Params(mujoco_model=kind)
    fe, mj = FEPlant(params), MujocoPlant(params)
    rows = []
    for _ in range(400):
        load = Disturbance(beam_load=0.2)
        rows.append((fe.step(0.0, load), mj.step(0.0, load)))
    for name, tol in (("hub_angle", 0.005), ("tip_deflection", 0.02)):
        x_fe = np.array([getattr(r[0], name) for r in rows])
        x_mj = np.array([getattr(r[1], name) for r in rows])
        assert nrmse(x_mj, x_fe) < tol, (name, nrmse(x_mj, x_fe))


def test_beam_points_follow_fe_in_a_slew():
    """Small torques (0.1 N·m, tip deflection ~1.5 cm) keep the linear FE
    plant's geometry valid: the points agree to 1 % of the tip deflection.
    (The gap grows with the square of the torque: foreshortening, which the
    linear FE model lacks; 0.9 % at 0.5 N·m, 9 % at 5 N·m.)"""
    params = Params()
    fe, mj = FEPlant(params), MujocoPlant(params)
    worst = tip = 0.0
    for k in range(200):
        tau = 0.1 if k < 100 else -0.1
        tip = max(tip, abs(fe.step(tau).tip_deflection))
        mj.step(tau)
        gap = np.linalg.norm(fe.beam_points(21) - mj.beam_points(21), axis=1)
        worst = max(worst, float(np.max(gap)))
    assert worst < 0.01 * tip, (worst, tip)


def test_helpers_work_on_a_dm_control_physics():
    """measurement() and beam_points() on a dm_control Physics loaded from the
    written MJCF agree with the plant in the same state."""
    from dm_control import mujoco as dm_mujoco

    params = Params()
    plant = MujocoPlant(params)
    plant.reset(hub_angle=0.1, tip_deflection=0.03, tip_rate=0.01)
    physics = dm_mujoco.Physics.from_xml_string(mjcf.to_xml(params))
    with physics.reset_context():
        physics.data.qpos[:] = plant.data.qpos
        physics.data.qvel[:] = plant.data.qvel
    a = measurement(physics.model, physics.data, params)
    b = plant.measure()
    for field in (
        "hub_angle",
        "hub_rate",
        "tip_deflection",
        "tip_angle",
        "root_curvature",
        "root_curvature_rate",
    ):
        assert getattr(a, field) == pytest.approx(getattr(b, field), rel=1e-5, abs=1e-9)
    assert np.allclose(
        beam_points(physics.model, physics.data, params, 7), plant.beam_points(7), atol=1e-6
    )
    assert np.allclose(
        physics.named.data.sensordata["tip_pos"], plant.data.site("tip").xpos, atol=1e-6
    )


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_a_too_large_timestep_diverges_with_an_error(kind):
    """Bypass the parameter check by editing the compiled model's time step:
    explicit Euler explodes and the plant says so (time, cause)."""
    plant = MujocoPlant(Params(mujoco_model=kind))
    plant.model.opt.timestep = 0.025  # 2·dt·ω_max ≫ 2
    plant.reset(tip_deflection=0.01)
    with pytest.raises(
        SimulationError, match=r"diverged by t=\d+\.\d+ s.*time step 0\.025 s.*segments=20"
    ):
        for _ in range(100):
            plant.step(0.0)


def test_mujoco_warning_is_an_error():
    """A NaN in the state (MuJoCo's bad-qacc warning path) raises."""
    plant = MujocoPlant(Params())
    plant.data.qvel[3] = np.nan
    with pytest.raises(SimulationError, match="diverged"):
        plant.step(0.0)


def test_bad_inputs():
    plant = make_plant("mujoco", Params())
    assert plant.name == "mujoco"
    with pytest.raises(ParameterError, match="torque"):
        plant.step(float("nan"))
    with pytest.raises(ParameterError, match="n=1"):
        plant.beam_points(1)
    with pytest.raises(ParameterError, match="mujoco_timestep=0.01"):
        MujocoPlant(Params(mujoco_timestep=0.01))
    with pytest.raises(ParameterError, match="mujoco_timestep=0.003 must divide"):
        MujocoPlant(Params(mujoco_timestep=0.003))
    with pytest.raises(ParameterError, match="count=30 exceeds the 20"):
        frequencies(Params(), 30)
    with pytest.raises(ParameterError, match="count=0"):
        frequencies(Params(), 0)


@pytest.mark.parametrize("noisy", [False, True])
def test_hold_and_rollout_are_the_steps(noisy):
    """hold is that many steps, rollout forecasts them from the current
    state and restores it: the same physics steps, bit for bit."""
    rng = np.random.default_rng(6)
    torques = rng.normal(size=12)
    noise = rng.normal(scale=[0.5, 0.05], size=(12, 2)) if noisy else np.zeros((12, 2))
    held, stepped = MujocoPlant(Params(), 0.5), MujocoPlant(Params(), 0.5)
    for plant in (held, stepped):
        plant.reset(tip_deflection=0.05)
    held.hold(0.3, 4, noise[:4] if noisy else None)
    for h, w in noise[:4]:
        last = stepped.step(0.3, Disturbance(h, w))
    assert held.hub_and_tip() == (last.hub_angle, last.hub_rate, last.tip_angle)
    assert held.time == stepped.time
    before = held.measure()
    forecast = held.rollout(torques, noise if noisy else None)
    assert held.measure() == before
    for row, (tau, (h, w)) in zip(forecast, zip(torques, noise, strict=True), strict=True):
        m = stepped.step(tau, Disturbance(h, w))
        assert tuple(row) == (m.hub_angle, m.hub_rate, m.tip_angle)


def test_linear_state_is_the_tangent_at_rest():
    plant = MujocoPlant()
    plant.reset(hub_angle=0.2)
    x = plant.linear_state()
    assert x.shape == (2 * plant.model.nv + plant.model.na,)
    assert x[plant.layout.hub_dof] == pytest.approx(0.2)
    with pytest.raises(ParameterError, match="periods"):
        plant.hold(0.0, 1.5)
