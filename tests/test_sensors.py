"""The sensor_noise scenario: noisy measurements, true plant."""

from __future__ import annotations

import numpy as np
import pytest

from mjsat import collection, experiment, pulse
from mjsat.control.pd import PD
from mjsat.errors import ParameterError
from mjsat.loop import drive
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.scenarios import (
    SENSED,
    SENSOR_NOISE,
    make_scenario,
    sensed_columns,
    sensor_noise,
    signal_errors,
)
from mjsat.sensors import NoisySensors, sensed
from mjsat.spec import DataSpec, make_spec
from tests.support import assert_same_path


def test_noise_model_is_seeded_and_of_the_documented_size():
    a, b = sensor_noise(20000, 3), sensor_noise(20000, 3)
    assert np.array_equal(a, b) and not np.array_equal(a, sensor_noise(20000, 4))
    assert a.shape == (20000, len(SENSED)) and SENSED == tuple(SENSOR_NOISE)
    np.testing.assert_allclose(a.std(axis=0), [SENSOR_NOISE[n] for n in SENSED], rtol=0.03)
    assert np.abs(np.corrcoef(a.T) - np.eye(len(SENSED))).max() < 0.03  # independent
    with pytest.raises(ParameterError, match="seed=-1"):
        sensor_noise(10, -1)
    scenario = make_scenario("sensor_noise")
    assert scenario.sensed and not scenario.noisy and scenario.plant_params == Params()


def test_only_the_measurements_change():
    # Without control the plant's motion is the nominal one, bit for bit.
    free = dict(impulse=5.0, duration=20.0)
    quiet = experiment.run(make_spec(**free)).trajectory
    noisy = experiment.run(make_spec(scenario="sensor_noise", **free)).trajectory
    assert np.array_equal(quiet.tip_angle, noisy.tip_angle)
    # Under control the torques differ, and the recorded motion is the true
    # response of the nominal plant to them (replayed open loop).
    run = experiment.run(
        make_spec(controller="lyapunov", scenario="sensor_noise", duration=30.0)
    ).trajectory
    nominal = experiment.run(make_spec(controller="lyapunov", duration=30.0)).trajectory
    assert not np.array_equal(run.torque, nominal.torque)
    plant = FEPlant(Params())
    plant.reset()
    replay = [plant.measure().tip_angle] + [plant.step(tau).tip_angle for tau in run.torque]
    np.testing.assert_array_equal(replay[:-1], run.tip_angle)
    assert run.settings["sensor_noise"] is True


@pytest.mark.parametrize("controller", ["lyapunov", "deepc"])
def test_sensor_noise_runs_are_deterministic_for_a_seed(controller):
    spec = make_spec(
        controller=controller, scenario="sensor_noise", duration=20.0, **{"data.samples": 600}
    )
    a, b = experiment.run(spec), experiment.run(make_spec(spec))
    c = experiment.run(make_spec(spec, seed=1))
    assert np.array_equal(a.trajectory.torque, b.trajectory.torque)
    assert not np.array_equal(a.trajectory.torque, c.trajectory.torque)


def test_controller_sees_measurement_plus_error():
    seen = []

    class Spy:
        name = "spy"

        def reset(self):
            seen.clear()

        def __call__(self, measurement, reference):
            seen.append(measurement)
            return 0.0

        def settings(self):
            return {"controller": "spy"}

    errors = sensor_noise(5, 0)
    sensors = NoisySensors(Spy(), errors)
    plant = FEPlant(Params())
    plant.reset(tip_deflection=0.01)
    truth = []
    drive(plant, sensors, 5, observers=[lambda k, before, tau, after: truth.append(before)])
    for k in range(5):
        for j, name in enumerate(SENSED):
            assert getattr(seen[k], name) == getattr(truth[k], name) + errors[k, j]
        assert seen[k].time == truth[k].time
    with pytest.raises(ParameterError, match="sensor errors of shape"):
        NoisySensors(Spy(), np.zeros((3, 2)))


def test_one_rule_adds_the_errors_to_a_measurement_and_to_rows_of_signals():
    """sensed (a Measurement), sensed_columns (rows of named signals, as the
    vector environment observes them) and signal_errors (one signal's column)
    add the same error to the same signal."""
    plant = FEPlant(Params())
    plant.reset(tip_deflection=0.01)
    m = plant.measure()
    errors = sensor_noise(4, 1)
    names = ("reference", *reversed(SENSED))
    values = np.array([[0.1, *(getattr(m, n) for n in reversed(SENSED))]] * 4)
    rows = sensed_columns(values, errors, names)
    assert np.array_equal(rows[:, 0], values[:, 0]) and rows is not values
    for k in range(4):
        seen = sensed(m, errors[k])
        for name in SENSED:
            assert rows[k, names.index(name)] == getattr(seen, name)
            assert getattr(seen, name) == getattr(m, name) + signal_errors(errors, name)[k]
    with pytest.raises(ParameterError, match="'time'"):
        signal_errors(errors, "time")


def _sensed_collection(spec: DataSpec, hold: int, seed: int, errors: np.ndarray):
    """DeePC's data the long way: the dithered PD law behind noisy sensors in
    the driver, the outputs read through the sensors."""
    rng = np.random.default_rng(seed)
    targets = collection.setpoint_schedule(spec.samples, hold * 0.05, rng, spec.angles, spec.dwell)
    dither = spec.dither * rng.standard_normal(spec.samples)
    policy = NoisySensors(
        collection.DitheredPD(PD(spec.kp, spec.kd), targets, dither, hold), errors
    )
    u, y = np.empty(spec.samples), np.empty(spec.samples)

    def record(k, before, torque, after):
        if (k + 1) % hold == 0:
            u[k // hold] = torque
            y[k // hold] = sensed(after, errors[k + 1]).tip_angle

    plant = FEPlant(Params())
    plant.reset()
    drive(plant, policy, spec.samples * hold, observers=[record])
    return u, y


@pytest.mark.parametrize("method", ["fast", "step"])
def test_collection_through_noisy_sensors_equals_the_sensed_loop(method):
    spec, hold, seed = DataSpec(samples=300), 3, 5
    errors = sensor_noise(spec.samples * hold + 1, 9)
    data = collection.collect(
        FEPlant(Params()), spec, hold=hold, seed=seed, sensor=errors, method=method
    )
    u, y = _sensed_collection(spec, hold, seed, errors)
    # Kind 2 (tests/support.py): the fast path's products sum in another order; under the
    # Haswell kernel one of these 300 samples differs by 2.6e-13 of the signal's range.
    assert_same_path(data.u, u, err_msg="u")
    assert_same_path(data.y, y, err_msg="y")
    clean = collection.collect(FEPlant(Params()), spec, hold=hold, seed=seed)
    assert np.abs(data.y - clean.y).max() > 1e-4 and data.settings["sensed"]


def test_pulse_response_through_noisy_sensors():
    # dominant_period reads the measured elastic tip angle: the true one plus
    # the tip-angle error minus the hub-angle error after each period.
    steps, dt = 400, 0.05
    errors = 20 * sensor_noise(steps + 1, 2)  # loud enough to move the peak
    signal = pulse.pulse_response(FEPlant(Params()), steps)
    measured = (
        signal + errors[1:, SENSED.index("tip_angle")] - errors[1:, SENSED.index("hub_angle")]
    )
    windowed = (measured - measured.mean()) * np.hanning(steps)
    spectrum = np.abs(np.fft.rfft(windowed, 8 * steps))
    freqs = np.fft.rfftfreq(8 * steps, dt)
    expected = 1.0 / freqs[int(np.argmax(spectrum[1:])) + 1]
    period = pulse.dominant_period(FEPlant(Params()), steps * dt, sensor=errors)
    assert period == pytest.approx(expected, rel=1e-12)


def test_table_rows_and_cli(run_cli):
    import json

    out = run_cli("table", "--plants", "fe", "--scenarios", "sensor_noise", "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["rows"]
    assert [(r["controller"], r["scenario"]) for r in rows] == [
        ("lyapunov", "sensor_noise"),
        ("deepc", "sensor_noise"),
    ]
    assert all(r["paper_cost"] is None and r["cost"] > 0 for r in rows)
