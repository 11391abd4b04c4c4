"""The batched paths reproduce the one-at-a-time loop (a batched FEPlant, MuJoCo rollouts)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mjsat import experiment, metrics, mjcf
from mjsat.control.lyapunov import Lyapunov
from mjsat.control.pd import PD
from mjsat.errors import ParameterError, SimulationError
from mjsat.loop import BEAM_POINTS
from mjsat.params import Params
from mjsat.plants.base import MEASUREMENT_FIELDS, Disturbance
from mjsat.plants.fe import FEPlant
from mjsat.plants.mujoco import (
    MujocoBatch,
    MujocoPlant,
    measurement,
    mujoco_initial_states,
    planar_chain,
    planar_tips,
    rollout_mujoco,
)
from tests.support import PATHS, assert_same_path

FIELDS = [f for f in MEASUREMENT_FIELDS if f != "time"]


def _loop(params: Params, duration: float, disturbances=None, **reset):
    plant = FEPlant(params)
    plant.reset(**reset)
    return experiment.simulate(
        plant, PD(), duration, reference=0.1, impulse=2.0, disturbances=disturbances
    )


def _assert_same(bt, i: int, traj) -> None:
    """Kind 2 of the tolerance policy (tests/support.py): a matrix-matrix product sums in
    another order than the loop's matrix-vector product.  The root curvature rate is 6/ℓ²
    = 96 m⁻² times nodal velocities, so its rounding is the largest (seen: 3e-12 of its
    range after 3000 steps; the other fields stay below 3e-13)."""
    assert_same_path(bt.time, traj.time, err_msg="time")
    for name in FIELDS + ["torque"]:
        assert_same_path(getattr(bt, name)[i], getattr(traj, name), err_msg=f"episode {i}, {name}")
    assert metrics.cost(bt)[i] == pytest.approx(metrics.cost(traj), rel=PATHS)
    assert_same_path(bt.beam_points[i], traj.beam_points, err_msg=f"episode {i}, beam points")
    one = bt.episode(i)
    np.testing.assert_array_equal(one.tip_angle, bt.tip_angle[i])
    assert one.params == bt.params[i]


def test_fe_batch_noise_seeds_equal_the_loop():
    """Same parameters, different process noise and initial states: one
    shared Φ and one matrix product per period."""
    p, duration, B = Params(), 20.0, 4
    K = experiment.steps_for(duration, p.control_dt)
    noise = np.random.default_rng(7).normal(scale=[0.5, 0.05], size=(B, K, 2))
    tips = np.linspace(0.0, 0.3, B)
    fb = FEPlant(p, episodes=B)
    assert fb._rows.shared  # the path under test: one shared Φ
    fb.reset(tip_deflection=tips, hub_angle=0.01)
    bt = experiment.simulate(
        fb, PD(), duration, reference=0.1, impulse=2.0, disturbances=noise, points=BEAM_POINTS
    )
    for i in range(B):
        _assert_same(bt, i, _loop(p, duration, noise[i], tip_deflection=tips[i], hub_angle=0.01))


@pytest.mark.parametrize(
    ("make", "duration"),
    [
        # The law as printed, with the sensed root curvature, chatters between the torque
        # limits (docs/REPRODUCTION.md) and so amplifies rounding: the batch and the loop
        # differ by 3e-15 of the tip angle's range after 5 s, 1e-13 after 10 s and 2e-12
        # after 20 s (measured); 10 s keeps it 1e4 below the kind-2 tolerance.
        (lambda: Lyapunov(curvature="sensor", torque_limit=0.5), 10.0),
        (lambda: Lyapunov(curvature="none", torque_limit=0.5), 20.0),
        (lambda: PD(torque_limit=0.5), 20.0),
    ],
    ids=["lyapunov-sensor", "lyapunov-limited", "pd-limited"],
)
def test_fe_batch_runs_arithmetic_controllers_unchanged(make, duration):
    """The module's claim: a controller built from arithmetic (PD, the Lyapunov law with
    sensed curvature, either with its torque clip) takes (B,) measurements as they are."""
    p, B = Params(), 3
    K = experiment.steps_for(duration, p.control_dt)
    noise = np.random.default_rng(3).normal(scale=[0.5, 0.05], size=(B, K, 2))
    fb = FEPlant(p, episodes=B)
    fb.reset()
    bt = experiment.simulate(
        fb, make(), duration, reference=0.1, disturbances=noise, points=BEAM_POINTS
    )
    for i in range(B):
        plant = FEPlant(p)
        plant.reset()
        traj = experiment.simulate(plant, make(), duration, reference=0.1, disturbances=noise[i])
        _assert_same(bt, i, traj)
    assert np.max(np.abs(bt.torque[1] - bt.torque[0])) > 1e-3  # the noise made them differ


def test_fe_batch_parameter_perturbations_equal_the_loop():
    """Different J, rho, EI per episode: a stacked Φ."""
    base, duration = Params(), 20.0
    plist = [base, base.replace(J=800.0), base.replace(rho=40.0, EI=90.0)]
    fb = FEPlant(plist)
    assert not fb._rows.shared  # a stacked Φ
    fb.reset(tip_deflection=0.1)
    bt = experiment.simulate(fb, PD(), duration, reference=0.1, impulse=2.0, points=BEAM_POINTS)
    for i, p in enumerate(plist):
        _assert_same(bt, i, _loop(p, duration, tip_deflection=0.1))
    # The perturbations matter: the episodes differ by far more than rounding.
    assert np.max(np.abs(bt.tip_angle[1] - bt.tip_angle[0])) > 1e-3


def test_fe_batch_rejects_bad_input():
    with pytest.raises(ParameterError, match="segments"):
        FEPlant([Params(), Params(segments=10)])
    with pytest.raises(ParameterError, match="episodes"):
        FEPlant(Params(), episodes=0)
    fb = FEPlant(Params(), episodes=3)
    with pytest.raises(ParameterError, match=r"torque has shape \(2,\)"):
        fb.step(np.zeros(2))
    with pytest.raises(ParameterError, match="torque must be finite"):
        fb.step(np.array([0.0, np.nan, 0.0]))


def _sequential_states(params_list, torques, **reset):
    """Full physics states after every control period, stepping each
    episode's MujocoPlant one period at a time."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = []
    for p, tq in zip(params_list, torques, strict=True):
        plant = MujocoPlant(p)
        plant.reset(**reset)
        rows = []
        for tau in tq:
            plant.step(tau)
            s = np.empty(mujoco.mj_stateSize(plant.model, spec))
            mujoco.mj_getState(plant.model, plant.data, s, spec)
            rows.append(s)
        out.append(rows)
    return np.array(out)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
def test_rollout_equals_sequential_mujoco_stepping(kind):
    """Perturbed models, random torques, a chunk size that does not divide
    the episode: bit-identical to MujocoPlant.step one period at a time
    (flexcomp too, whose equality constraints go through the solver)."""
    base = Params(mujoco_model=kind)
    plist = [base, base.replace(J=800.0), base.replace(rho=30.0)]
    torques = np.random.default_rng(3).normal(scale=5.0, size=(3, 57))
    models, X0 = mujoco_initial_states(plist, tip_deflection=0.05)
    nstep = mjcf.substeps(base)
    states = rollout_mujoco(models, X0, torques, nstep, chunk=20)
    expected = _sequential_states(plist, torques, tip_deflection=0.05)
    assert states.shape == expected.shape
    np.testing.assert_array_equal(states, expected)
    # The models differ: the same torques give different motions.
    assert np.max(np.abs(states[1, -1] - states[0, -1])) > 1e-3


def test_rollout_rejects_bad_input():
    models, X0 = mujoco_initial_states(Params(), 2)
    with pytest.raises(ParameterError, match="same B"):
        rollout_mujoco(models[0], X0, np.zeros((3, 5)), 10)
    with pytest.raises(ParameterError, match="finite"):
        rollout_mujoco(models[0], X0, np.full((2, 5), np.inf), 10)


@pytest.mark.parametrize("kind", ["links", "flexcomp"])
@pytest.mark.parametrize("threads", [1, 2])
def test_mujoco_batch_equals_single_plants_with_disturbances_and_restarts(kind, threads):
    """MujocoBatch (one rollout call per period) against B MujocoPlants:
    the physics states bit for bit (the same mj_step calls, disturbances
    held over the period), the measurements and beam points to rounding
    (kind 2, the vectorized measurement), after restarting some rows too."""
    p = Params(mujoco_model=kind)
    rng = np.random.default_rng(4)
    plants = [MujocoPlant(p) for _ in range(4)]
    mb = MujocoBatch(p, 4, threads=threads)
    assert mb.params == (plants[0].params,) * 4
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    for k in range(12):
        if k == 5:
            mb.reset_episodes([0, 2], tip_deflection=[0.05, -0.03], hub_rate=0.01)
            plants[0].reset(tip_deflection=0.05, hub_rate=0.01)
            plants[2].reset(tip_deflection=-0.03, hub_rate=0.01)
        tau, hub, load = rng.normal(size=4), 0.1 * rng.normal(size=4), 0.05 * rng.normal(size=4)
        meas = mb.step(tau, hub, load)
        expected = [
            plant.step(float(t), Disturbance(float(h), float(w)))
            for plant, t, h, w in zip(plants, tau, hub, load, strict=True)
        ]
    for i, plant in enumerate(plants):
        state = np.empty(mujoco.mj_stateSize(plant.model, spec))
        mujoco.mj_getState(plant.model, plant.data, state, spec)
        np.testing.assert_array_equal(mb.state[i, 1:], state[1:])  # time counts from reset
        np.testing.assert_allclose(mb.beam_points(9)[i], plant.beam_points(9), rtol=0, atol=1e-14)
    for name in FIELDS:
        assert_same_path(getattr(meas, name), [getattr(m, name) for m in expected], err_msg=name)
    with pytest.raises(ParameterError, match="episodes"):
        mb.reset_episodes([4])
    mb.close()
    with pytest.raises(SimulationError, match="close"):
        mb.step(0.0)


def test_mujoco_batch_sends_only_the_loads_a_period_has():
    """Periods without loads, with the hub load alone and with both, in
    turn: rollout zeroes the inputs a period does not send, so each state is
    the single plant's bit for bit (the last period's loads never linger)."""
    p = Params()
    plants = [MujocoPlant(p) for _ in range(3)]
    mb = MujocoBatch(p, 3, threads=2)
    zero = np.zeros(3)
    loads = [(None, None), (np.array([0.1, -0.2, 0.0]), zero), (zero, np.array([0.0, 0.05, -0.1]))]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    for k in range(9):
        hub, load = loads[(2 * k) % 3]
        tau = np.array([0.3, -0.1, 0.2]) * (k + 1)
        mb.step(tau, hub, load)
        for i, plant in enumerate(plants):
            d = None if hub is None else Disturbance(float(hub[i]), float(load[i]))
            plant.step(float(tau[i]), d)
    for i, plant in enumerate(plants):
        state = np.empty(mujoco.mj_stateSize(plant.model, spec))
        mujoco.mj_getState(plant.model, plant.data, state, spec)
        np.testing.assert_array_equal(mb.state[i, 1:], state[1:])
    mb.close()


def test_planar_chain_tips_equal_mujocos_kinematics():
    """The links model's tip in the hub frame from its hinge angles equals
    MuJoCo's kinematics to rounding; flexcomp is no hinge chain."""
    p = Params()
    plant = MujocoPlant(p)
    chain = planar_chain(plant.model, plant.layout)
    assert chain is not None and chain[0].size == p.segments
    flex = MujocoPlant(Params(mujoco_model="flexcomp"))
    assert planar_chain(flex.model, flex.layout) is None
    rng = np.random.default_rng(2)
    qpos, expected = [], []
    for _ in range(5):
        plant.reset(hub_angle=rng.normal(), tip_deflection=rng.normal(scale=0.5))
        plant.step(rng.normal())
        meas = measurement(plant.model, plant.data, p, layout=plant.layout)
        qpos.append(plant.data.qpos.copy())
        expected.append((meas.tip_deflection, meas.tip_angle - meas.hub_angle))
    tips = planar_tips(np.array(qpos), chain)
    # two code paths of the same geometry: the tolerance policy's PATHS
    assert_same_path(tips[:, 1], [e[0] for e in expected])
    assert_same_path(np.arctan2(tips[:, 1], tips[:, 0]), [e[1] for e in expected])


def test_mujoco_batch_rejects_bad_threads():
    with pytest.raises(ParameterError, match="threads=0"):
        MujocoBatch(Params(), 2, threads=0)


def test_fe_batch_restarts_single_episodes_and_draws_their_beams():
    """reset_episodes restarts only the given rows, as FEPlant.reset would
    (then they step as fresh plants); beam_points equals each plant's."""
    params = [Params(), Params(J=2 * Params().J), Params(), Params(rho=30.0)]
    plants = [FEPlant(p) for p in params]
    fb = FEPlant(params)
    fb.reset(tip_deflection=0.2)
    for plant in plants:
        plant.reset(tip_deflection=0.2)
    for _ in range(5):
        fb.step(np.arange(4.0))
        for i, plant in enumerate(plants):
            plant.step(float(i))
    fb.reset_episodes([1, 3], hub_rate=[0.01, -0.02], tip_rate=0.1)
    plants[1].reset(hub_rate=0.01, tip_rate=0.1)
    plants[3].reset(hub_rate=-0.02, tip_rate=0.1)
    for _ in range(3):
        meas = fb.step(1.0)
        expected = [plant.step(1.0) for plant in plants]
    for i, plant in enumerate(plants):
        for name in FIELDS:
            assert getattr(meas, name)[i] == pytest.approx(
                getattr(expected[i], name), rel=1e-11, abs=1e-13
            ), name
        np.testing.assert_allclose(fb.beam_points(9)[i], plant.beam_points(9), rtol=0, atol=1e-13)
    with pytest.raises(ParameterError, match="episodes"):
        fb.reset_episodes([4])


def test_fe_batch_limits_torque_measures_energy_and_refuses_one_plant_methods():
    """A batch clips each episode's torque at the actuator limit as one
    plant does, gives one energy per episode, and refuses what is one
    plant's (hold, rollout, period_map, linear_state)."""
    p = Params()
    fb = FEPlant(p, 0.5, episodes=3)
    plants = [FEPlant(p, 0.5) for _ in range(3)]
    torques = np.array([-2.0, 0.2, 3.0])
    for _ in range(4):
        meas = fb.step(torques, Disturbance(np.array([0.1, 0.0, -0.1]), 0.02))
        expected = [
            plant.step(float(t), Disturbance(h, 0.02))
            for plant, t, h in zip(plants, torques, (0.1, 0.0, -0.1), strict=True)
        ]
    for name in FIELDS:
        assert_same_path(getattr(meas, name), [getattr(m, name) for m in expected], err_msg=name)
    assert_same_path(fb.energy(), [plant.energy() for plant in plants])
    for call in (
        lambda: fb.hold(0.0, 2),
        lambda: fb.rollout(np.zeros(3)),
        fb.period_map,
        fb.linear_state,
    ):
        with pytest.raises(ParameterError, match="batch of 3 episodes"):
            call()
    with pytest.raises(ParameterError, match=r"disturbances of shape \(3, 5, 2\)"):
        experiment.simulate(fb, PD(), 1.0, disturbances=np.zeros((3, 5, 2)))


def test_single_fe_plant_restarts_its_one_episode_and_keeps_time():
    plant, fresh = FEPlant(), FEPlant()
    plant.step(1.0)
    plant.reset_episodes([0], tip_deflection=0.1)
    fresh.reset(tip_deflection=0.1)
    np.testing.assert_array_equal(plant.state, fresh.state)
    assert plant.time == pytest.approx(0.05)
    with pytest.raises(ParameterError, match="episodes"):
        plant.reset_episodes([1])


def test_a_batch_disturbance_holds_one_load_per_episode_and_must_be_finite():
    d = Disturbance(np.array([0.1, -0.2]), np.zeros(2))
    assert d.hub_torque.shape == (2,)
    with pytest.raises(ParameterError, match="disturbance beam_load"):
        Disturbance(np.zeros(2), np.array([0.0, np.inf]))
    with pytest.raises(ParameterError, match=r"hub_torque has shape \(3,\)"):
        FEPlant(Params(), episodes=2).step(0.0, Disturbance(np.zeros(3), 0.0))


def test_simulate_drives_a_mujoco_batch_as_single_plants():
    """The one driver steps a MujocoBatch as B MujocoPlants (impulse, noise,
    torque limit): every field, the cost and the final energies to kind 2
    (the vectorized measurement rounds otherwise, and feeds back)."""
    p, duration, B = Params(), 3.0, 3
    K = experiment.steps_for(duration, p.control_dt)
    noise = np.random.default_rng(9).normal(scale=[0.5, 0.05], size=(B, K, 2))
    mb = MujocoBatch(p, B, threads=1, torque_limit=0.5)
    mb.reset(tip_deflection=0.02)
    bt = experiment.simulate(
        mb, PD(), duration, reference=0.1, impulse=2.0, disturbances=noise, points=BEAM_POINTS
    )
    energies = []
    for i in range(B):
        plant = MujocoPlant(p, 0.5)
        plant.reset(tip_deflection=0.02)
        traj = experiment.simulate(
            plant, PD(), duration, reference=0.1, impulse=2.0, disturbances=noise[i]
        )
        _assert_same(bt, i, traj)
        energies.append(plant.energy())
    assert_same_path(mb.energy(), energies)
    assert np.abs(bt.torque[:, 1:]).max() == 0.5
    with pytest.raises(ParameterError, match="batch of 3 episodes"):
        mb.rollout(np.zeros(2))
    mb.close()


def test_a_batch_records_beam_points_only_when_asked():
    """By default a batched run keeps no beam points (B·K·21·3 floats, 150 MB at B = 100
    over 150 s); asked for, they are each episode's own, as one plant records them."""
    p, B = Params(), 2
    fb = FEPlant(p, episodes=B)
    fb.reset(tip_deflection=0.1)
    K = experiment.steps_for(1.0, p.control_dt)
    assert experiment.simulate(fb, PD(), 1.0).beam_points.shape == (B, K, 0, 3)
    fb.reset(tip_deflection=0.1)
    asked = experiment.simulate(fb, PD(), 1.0, points=5).beam_points
    plant = FEPlant(p)
    plant.reset(tip_deflection=0.1)
    one = experiment.simulate(plant, PD(), 1.0, points=5).beam_points
    assert asked.shape == (B, K, 5, 3) and one.shape == (K, 5, 3)
    assert_same_path(asked[1], one)
    with pytest.raises(ParameterError):
        experiment.simulate(plant, PD(), 1.0, points=1)
