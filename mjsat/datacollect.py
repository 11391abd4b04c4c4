"""DeePC's offline data: a PD law tracking several desired angles, plus a
dither, and a report of its ranks (paper, Sec. III-A, IV-A).  The data type
and the Hankel and persistency-of-excitation checks DeePC itself needs live
in :mod:`mjsat.control.hankel`, which knows nothing of plants.

Conventions:

- One *sample* is ``hold`` control periods long (the DeePC sampling
  period); the input u_j is held over sample j.
- y_j is the tip angle measured at the *end* of sample j, i.e. the first
  measurement the input u_j has influenced.  In closed loop the latest
  measurement then belongs to the past (y_ini) and nothing measured is
  thrown away.

The setpoints are piecewise constant, drawn uniformly in ``angles`` [rad]
and held for a uniform random ``dwell`` [s]; the dither is white Gaussian
with standard deviation ``dither`` [N·m], added to the PD torque.  Both come
from ``numpy.random.default_rng(seed)``: same seed, same data, bit for bit.

Two ways to the same samples (``method``): ``step`` drives the plant one
control period at a time through :func:`mjsat.loop.drive`, the reference;
``fast`` (the default) uses what each plant offers.  The FE plant is linear
and time invariant, so one *sample* is the affine map
x' = Φʰ x + τ c_h (+ the noise's Σ Φ^(h−1−i) (w_τ,i c_τ + w_q,i c_w)) built
from :meth:`~mjsat.plants.fe.FEPlant.period_map`: one matrix-vector product
per sample instead of ``hold`` plant steps and Measurements (the same data
to round-off, ~1e-15; tests/test_datacollect.py).  On MuJoCo a sample is one
``mj_step`` call of hold·substeps physics steps
(:meth:`~mjsat.plants.mujoco.MujocoPlant.hold`; one per control period with
noise) and one kinematics pass; the physics is the same, step for step.
The pulse response behind ``sample_period="auto"`` goes the same way, and
on MuJoCo without noise through ``mujoco.rollout`` (:mod:`mjsat.batch`).
"""

from __future__ import annotations

import collections
import functools
import threading
from collections.abc import Callable

import numpy as np

from mjsat.control.hankel import RANK_RTOL, Dataset, hankel, hold_steps, numerical_rank
from mjsat.control.pd import PD
from mjsat.errors import ParameterError, SimulationError, check_choice
from mjsat.loop import ProgressObserver, drive
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Measurement, Plant
from mjsat.scenarios import (
    SENSED,
    STREAM_DATA,
    STREAM_DATA_NOISE,
    STREAM_DATA_SENSOR,
    STREAM_PERIOD_NOISE,
    STREAM_PERIOD_SENSOR,
    make_scenario,
    process_noise,
    sensor_noise,
)
from mjsat.spec import DataSpec, RunSpec

#: Default design of the collection run (see the module docstring).
SAMPLES = DataSpec.samples
ANGLES = DataSpec().angles
DWELL = DataSpec().dwell
DITHER = DataSpec.dither

#: Samples of the DeePC horizon that span one period of the first mode
#: under ``sample_period="auto"``.
AUTO_HORIZON = 20

#: Collected data sets kept per process (each about 64 kB at T = 4000) ...
CACHE_SIZE = 32
#: ... and at most this many bytes of them [B].
CACHE_BYTES = 64 * 2**20

#: How a collection or pulse response is computed (module docstring).
METHODS = ("fast", "step")


def excitation_report(
    data: Dataset, depth: int, state_dim: int | None = None, rtol: float = RANK_RTOL
) -> dict:
    """Ranks of the data's Hankel matrices for DeePC of depth L = ``depth``.

    Returns rank H_L(u) (needed: L), rank [H_L(u); H_L(y)] against the
    fundamental lemma's m·L + n (capped by the 2L rows) when the state
    dimension n is given, and whether u is exciting of order L + n.
    """
    Hu, Hy = hankel(data.u, depth), hankel(data.y, depth)
    report = {
        "depth": depth,
        "rank_u": numerical_rank(Hu, rtol),
        "rank_u_needed": depth,
        "rank_uy": numerical_rank(np.vstack([Hu, Hy]), rtol),
        "rows": 2 * depth,
        "columns": Hu.shape[1],
        "rtol": rtol,
    }
    if state_dim is not None:
        report["state_dim"] = state_dim
        report["rank_uy_lemma"] = min(depth + state_dim, 2 * depth)
        order = depth + state_dim
        if data.u.size >= 2 * order - 1:
            report["rank_u_order_L_plus_n"] = numerical_rank(hankel(data.u, order), rtol)
            report["order_L_plus_n"] = order
    return report


def setpoint_schedule(
    count: int,
    sample_period: float,
    rng: np.random.Generator,
    angles: tuple[float, float] = ANGLES,
    dwell: tuple[float, float] = DWELL,
) -> np.ndarray:
    """Piecewise-constant desired angles [rad], one per sample: values
    uniform in ``angles``, each held for a uniform time in ``dwell`` [s]."""
    out = np.empty(count)
    k = 0
    while k < count:
        length = max(1, int(round(rng.uniform(*dwell) / sample_period)))
        out[k : k + length] = rng.uniform(*angles)
        k += length
    return out


def dominant_period(
    plant: Plant,
    duration: float = 300.0,
    impulse: float = 10.0,
    disturbances: np.ndarray | None = None,
    method: str = "fast",
    sensor: np.ndarray | None = None,
) -> float:
    """The period [s] of the strongest oscillation of the elastic tip angle
    (tip angle − hub angle) after a hub torque pulse of ``impulse`` N·m over
    one control period (a disturbance, beside the actuator), from the plant
    at rest: the peak of a Hann-windowed, 8× zero-padded FFT over
    ``duration`` [s].  A data-driven estimate of the first flexible mode's
    period (the plant is reset here; ``method``: module docstring).  With
    ``sensor`` errors (steps + 1, 6) the signal is the measured one."""
    dt = plant.params.control_dt
    steps = int(round(duration / dt))
    signal = pulse_response(plant, steps, impulse, disturbances, method)
    if sensor is not None:
        signal = signal + _sensed_elastic_error(sensor, steps)
    signal = (signal - signal.mean()) * np.hanning(steps)
    spectrum = np.abs(np.fft.rfft(signal, 8 * steps))
    freqs = np.fft.rfftfreq(8 * steps, dt)
    peak = int(np.argmax(spectrum[1:])) + 1
    return float(1.0 / freqs[peak])


def pulse_response(
    plant: Plant,
    steps: int,
    impulse: float = 10.0,
    disturbances: np.ndarray | None = None,
    method: str = "fast",
) -> np.ndarray:
    """The elastic tip angle (tip angle − hub angle) [rad] after each of
    ``steps`` control periods of zero torque from rest, with ``impulse``
    [N·m] on the hub in the first and the optional (steps, 2) process noise
    ``disturbances``."""
    check_choice("collection method", method, METHODS)
    plant.reset()
    if method == "fast" and plant.name == "fe":
        return _fe_pulse(plant, steps, impulse, disturbances)
    if method == "fast" and plant.name == "mujoco":
        return _mujoco_pulse(plant, steps, impulse, disturbances)
    signal = np.empty(steps)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        signal[k] = after.tip_angle - after.hub_angle

    drive(
        plant,
        lambda meas, reference: 0.0,
        steps,
        impulse=impulse,
        disturbances=disturbances,
        observers=[record],
    )
    return signal


def _fe_pulse(plant, steps: int, impulse: float, disturbances: np.ndarray | None) -> np.ndarray:
    """:func:`pulse_response` on the FE plant: from rest, the tip deflection
    after period k is Σ_l m_(k−l) · w_l with the Markov parameters
    m_i = e_tip Φⁱ [c_τ, c_w] and the loads w_l (the impulse in w_0)."""
    phi, c_tau, c_w = plant.period_map()
    n, L = plant.model.size, plant.params.L
    markov = markov_parameters(phi, np.eye(3 * n)[n - 3], np.stack([c_tau, c_w], axis=1), steps)
    if disturbances is None:
        tip = impulse * markov[:, 0, 0]
    else:
        loads = np.array(disturbances, dtype=float)
        loads[0, 0] += impulse
        tip = convolve(markov, loads)[:, 0]
    _check_finite(tip, "pulse response")
    return np.arctan2(tip, L)


def markov_parameters(
    A: np.ndarray, C: np.ndarray, B: np.ndarray, count: int, block: int = 64
) -> np.ndarray:
    """(count, p, m) Markov parameters C Aⁱ B, i = 0..count−1, of the
    (s, s) matrix A, (p, s) outputs C and (s, m) inputs B, in blocks of
    ``block`` lags: one product by the stacked C Aⁱ (i < block) and one by
    A^block per block, instead of a matrix-vector product per lag."""
    C, B = np.atleast_2d(C), np.array(B, dtype=float).reshape(A.shape[0], -1)
    p = C.shape[0]
    rows = np.empty((block, p, A.shape[0]))
    rows[0] = C
    for i in range(1, block):
        rows[i] = rows[i - 1] @ A
    stacked = rows.reshape(block * p, -1)
    jump = np.linalg.matrix_power(A, block)
    out = np.empty((count, p, B.shape[1]))
    for start in range(0, count, block):
        stop = min(count, start + block)
        out[start:stop] = (stacked[: (stop - start) * p] @ B).reshape(stop - start, p, -1)
        B = jump @ B
    return out


def convolve(kernels: np.ndarray, signals: np.ndarray) -> np.ndarray:
    """Causal convolutions of equal-length columns, by FFT: out[k, o] =
    Σ_c Σ_(l ≤ k) kernels[k − l, o, c] · signals[l, c] (length of the inputs)."""
    count = signals.shape[0]
    size = 1 << (2 * count - 1).bit_length()
    spectra = np.einsum(
        "foc,fc->fo", np.fft.rfft(kernels, size, axis=0), np.fft.rfft(signals, size, axis=0)
    )
    return np.fft.irfft(spectra, size, axis=0)[:count]


def _mujoco_pulse(plant, steps: int, impulse: float, disturbances: np.ndarray | None) -> np.ndarray:
    """:func:`pulse_response` on MuJoCo: the pulse period stepped, the rest
    through ``mujoco.rollout`` (without noise) or one ``mj_step`` call per
    period (the beam load's direction follows the hub)."""
    import mujoco  # here: FE-only work never loads MuJoCo (0.3 s)

    from mjsat.plants.mujoco import rollout_mujoco

    signal = np.empty(steps)
    first = np.zeros((1, 2)) if disturbances is None else np.array(disturbances[:1], float)
    first[0, 0] += impulse
    plant.hold(0.0, 1, first)
    theta, _, tip = plant.hub_and_tip()
    signal[0] = tip - theta
    if disturbances is not None:
        for k in range(1, steps):
            plant.hold(0.0, 1, disturbances[k : k + 1])
            theta, _, tip = plant.hub_and_tip()
            signal[k] = tip - theta
        return signal
    if steps > 1:
        m, d = plant.model, plant.data
        kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, state, kind)
        states = rollout_mujoco(m, state[None], np.zeros((1, steps - 1)), plant.nstep)[0]
        for k, x in enumerate(states, 1):
            mujoco.mj_setState(m, d, x, kind)
            theta, _, tip = plant.hub_and_tip()
            signal[k] = tip - theta
    return signal


def _check_finite(values: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(values)):
        raise SimulationError(f"the {what} is not finite: the plant diverged")


def _sensed_pd_error(
    sensor: np.ndarray, samples: int, hold: int, kp: float, kd: float
) -> np.ndarray:
    """The collection PD law's torque error [N·m] at each sample's start from
    the measurement errors: −kp e_θ − kd e_θt (the law feeds back the hub)."""
    starts = sensor[0 : samples * hold : hold]
    return -kp * starts[:, SENSED.index("hub_angle")] - kd * starts[:, SENSED.index("hub_rate")]


def _sensed_elastic_error(sensor: np.ndarray, steps: int) -> np.ndarray:
    """The measured elastic tip angle's error after each of ``steps``
    control periods [rad]."""
    after = sensor[1 : steps + 1]
    return after[:, SENSED.index("tip_angle")] - after[:, SENSED.index("hub_angle")]


class DitheredPD:
    """The collection policy: the PD law tracking one setpoint per sample
    plus that sample's dither [N·m], held for ``hold`` control periods."""

    name = "pd"

    def __init__(self, pd: PD, targets: np.ndarray, dither: np.ndarray, hold: int) -> None:
        self.pd, self.targets, self.dither, self.hold = pd, targets, dither, hold
        self._k = 0
        self._torque = 0.0

    def __call__(self, measurement: Measurement, reference: float) -> float:
        k = self._k
        self._k += 1
        if k % self.hold == 0:
            j = k // self.hold
            self._torque = self.pd(measurement, self.targets[j]) + self.dither[j]
        return self._torque


def collect(
    plant: Plant,
    spec: DataSpec | None = None,
    hold: int = 1,
    seed: int = 0,
    disturbances: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
    method: str = "fast",
    sensor: np.ndarray | None = None,
) -> Dataset:
    """Run the PD law with a dither on ``plant`` (reset here, at rest) and
    record ``spec.samples`` input/output pairs, one per ``hold`` control
    periods; the inputs are the torques the actuator applied (saturated at
    the plant's ``torque_limit``, if any).

    Args:
        spec: The collection's design (:class:`mjsat.spec.DataSpec`; its
            ``source`` and ``pulse_duration`` are not used here).
        seed: Seed of the setpoints and the dither.
        disturbances: Optional (samples·hold, 2) process noise (hub torque
            [N·m], beam load [N/m]) per control period.
        progress: Called as ``progress(k, samples·hold)`` per control period
            (per sample on the fast path).
        method: ``fast`` or ``step`` (module docstring); the fast FE path
            leaves the plant where it was reset.
        sensor: Optional (samples·hold + 1, 6) measurement errors
            (:func:`mjsat.scenarios.sensor_noise`), row k on the measurement
            of control step k: the PD law and the recorded outputs see the
            measured signals.  The law is linear, so its errors are an extra
            dither, −kp e_θ − kd e_θt, and the outputs' the tip-angle
            errors at the samples' ends (tests/test_sensors.py checks this
            against the sensed step-by-step loop).
    """
    spec = spec or DataSpec()
    check_choice("collection method", method, METHODS)
    _check_design(spec, hold, disturbances)
    samples, steps = spec.samples, spec.samples * hold
    rng = np.random.default_rng(seed)
    period = hold * plant.params.control_dt
    targets = setpoint_schedule(samples, period, rng, spec.angles, spec.dwell)
    noise = spec.dither * rng.standard_normal(samples)
    if sensor is not None:
        noise = noise + _sensed_pd_error(sensor, samples, hold, spec.kp, spec.kd)
    plant.reset()
    design = (targets, noise, hold, spec.kp, spec.kd)
    if method == "fast" and plant.name == "fe":
        u, y = _fe_collect(plant, design, disturbances, progress)
    elif method == "fast" and plant.name == "mujoco":
        u, y = _mujoco_collect(plant, design, disturbances, progress)
    else:
        u, y = _step_collect(plant, design, disturbances, progress)
    if sensor is not None:
        y = y + sensor[hold : steps + 1 : hold, SENSED.index("tip_angle")]
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise SimulationError("collected data are not finite: the PD loop diverged")
    settings = _settings(plant, spec, hold, seed, disturbances is not None, sensor is not None)
    return Dataset(u, y, period, settings)


def _check_design(spec: DataSpec, hold: int, disturbances: np.ndarray | None) -> None:
    """ParameterErrors for a bad ``hold`` or a noise array of the wrong shape."""
    if isinstance(hold, bool) or not isinstance(hold, (int, np.integer)) or hold < 1:
        raise ParameterError(f"hold={hold!r} must be an integer >= 1 (control periods)")
    steps = spec.samples * hold
    if disturbances is not None and np.shape(disturbances) != (steps, 2):
        raise ParameterError(
            f"disturbances of shape {np.shape(disturbances)} do not match ({steps}, 2)"
        )


def _settings(
    plant: Plant, spec: DataSpec, hold: int, seed: int, noisy: bool, sensed: bool
) -> dict:
    """How a data set was made (JSON-serializable)."""
    settings = {
        "samples": int(spec.samples),
        "hold": int(hold),
        "seed": int(seed),
        "kp": spec.kp,
        "kd": spec.kd,
        "angles": list(spec.angles),
        "dwell": list(spec.dwell),
        "dither": spec.dither,
        "noisy": noisy,
        "sensed": sensed,
        "plant": plant.name,
        "params": plant.params.to_dict(),
    }
    if plant.torque_limit is not None:
        settings["torque_limit"] = plant.torque_limit
    return settings


def _step_collect(
    plant: Plant,
    design: tuple,
    disturbances: np.ndarray | None,
    progress: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` through the driver, one period at a time."""
    targets, noise, hold, kp, kd = design
    samples = targets.size
    u, y = np.empty(samples), np.empty(samples)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        if (k + 1) % hold == 0:
            u[k // hold], y[k // hold] = torque, after.tip_angle

    steps = samples * hold
    observers = [record] + ([ProgressObserver(progress, steps)] if progress else [])
    drive(
        plant,
        DitheredPD(PD(kp, kd), targets, noise, hold),
        steps,
        disturbances=disturbances,
        observers=observers,
        check=False,
    )
    return u, y


def _fe_collect(
    plant,
    design: tuple,
    disturbances: np.ndarray | None,
    progress: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` on the FE plant, one affine map per sample."""
    targets, dither, hold, kp, kd = design
    phi, c_tau, c_w = plant.period_map()
    n, L, samples = plant.model.size, plant.params.L, targets.size
    # Φ^(h−1−i) c for the periods i of a sample: their sum is the held
    # torque's column; with the loads they carry the noise of each period.
    tau_cols, load_cols = [c_tau], [c_w]
    for _ in range(hold - 1):
        tau_cols.insert(0, phi @ tau_cols[0])
        load_cols.insert(0, phi @ load_cols[0])
    c_hold = np.sum(tau_cols, axis=0)
    phi_hold = np.linalg.matrix_power(phi, hold)
    forcing = None
    if disturbances is not None:
        basis = np.stack([c for pair in zip(tau_cols, load_cols, strict=True) for c in pair])
        forcing = np.reshape(disturbances, (samples, 2 * hold)) @ basis
    if disturbances is None and plant.torque_limit is None and progress is None:
        return _fe_collect_linear(plant, design, phi_hold, c_hold)
    x = plant.state
    u, theta, tip = np.empty(samples), np.empty(samples), np.empty(samples)
    limited = plant.torque_limit is not None
    for j in range(samples):
        # The PD law of DitheredPD, in its order of operations.
        tau = -kp * (x[n - 1] - targets[j]) - kd * x[2 * n - 1] + dither[j]
        if limited:
            tau = plant.actuator_torque(tau)
        x = phi_hold @ x + tau * c_hold
        if forcing is not None:
            x += forcing[j]
        u[j], theta[j], tip[j] = tau, x[n - 1], x[n - 3]
        if progress is not None:
            progress((j + 1) * hold, samples * hold)
    return u, theta + np.arctan2(tip, L)


def _fe_collect_linear(
    plant, design: tuple, phi_hold: np.ndarray, c_hold: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` on the FE plant without noise or torque
    limit: the PD loop is then linear, x_(j+1) = (Φʰ + c_h k) x_j + c_h v_j
    with the feedback row k (−kp on θ, −kd on θ_t) and v_j = kp θ_d,j + the
    dither, from x_0 = 0; its outputs are convolutions of v with the loop's
    Markov parameters, for all samples at once."""
    targets, dither, _, kp, kd = design
    n, L = plant.model.size, plant.params.L
    feedback = np.zeros(3 * n)
    feedback[n - 1], feedback[2 * n - 1] = -kp, -kd
    closed = phi_hold + np.outer(c_hold, feedback)
    outputs = np.stack([feedback, np.eye(3 * n)[n - 1], np.eye(3 * n)[n - 3]])
    v = kp * targets + dither
    # Row r of x_(j+1) is Σ_(l ≤ j) r A^(j−l) c_h v_l.
    after = convolve(markov_parameters(closed, outputs, c_hold, v.size), v[:, None])
    u = v.copy()
    u[1:] += after[:-1, 0]
    return u, after[:, 1] + np.arctan2(after[:, 2], L)


def _mujoco_collect(
    plant,
    design: tuple,
    disturbances: np.ndarray | None,
    progress: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` on MuJoCo, one ``hold`` call per sample."""
    targets, dither, hold, kp, kd = design
    samples = targets.size
    u, y = np.empty(samples), np.empty(samples)
    theta, rate, _ = plant.hub_and_tip()
    for j in range(samples):
        tau = -kp * (theta - targets[j]) - kd * rate + dither[j]
        block = None if disturbances is None else disturbances[j * hold : (j + 1) * hold]
        plant.hold(tau, hold, block)
        theta, rate, y[j] = plant.hub_and_tip()
        u[j] = plant.actuator_torque(tau)
        if progress is not None:
            progress((j + 1) * hold, samples * hold)
    return u, y


# -- DeePC's data for a run -------------------------------------------------------
def data_params(
    spec: RunSpec, data: DataSpec | None = None
) -> tuple[Params, bool, bool, float | None]:
    """(parameters, noisy, sensed, actuator limit [N·m]) of the plant DeePC's
    data come from: the plant DeePC controls, in the scenario's environment,
    through its sensors and actuator (``own``), or the nominal plant without
    noise or limit (``nominal``); ``data`` (default ``spec.data``) says which."""
    scenario = make_scenario(spec.scenario, spec.params, spec.torque_limit)
    if (data or spec.data).source == "own":
        return scenario.plant_params, scenario.noisy, scenario.sensed, scenario.torque_limit
    return scenario.assumed_params, False, False, None


def deepc_data(spec: RunSpec) -> Dataset:
    """DeePC's data for the DeePC run ``spec``, sampled every
    ``spec.config.sample_period`` [s] (``auto``: :func:`auto_sample_period`);
    collected once per process for the same plant, parameters, noise,
    actuator limit, seed and data spec (:data:`CACHE`)."""
    return run_data(spec, spec.data, spec.config.sample_period)


def run_data(spec: RunSpec, data_spec: DataSpec, sample_period: float | str) -> Dataset:
    """The data experiment ``data_spec`` for the run ``spec`` (its plant,
    scenario and seed), sampled every ``sample_period`` [s] (``auto``:
    :func:`auto_sample_period`): what :func:`deepc_data` gives DeePC, and
    what any controller's ``context.collect`` gets (cached alike)."""
    if not isinstance(data_spec, DataSpec):
        raise ParameterError(f"data spec {data_spec!r} must be a DataSpec")
    params, noisy, sensed, limit = data_params(spec, data_spec)
    period = sample_period
    if period == "auto":
        period = auto_sample_period(
            spec.plant, params, noisy, spec.seed, data_spec.pulse_duration, sensed
        )
    elif isinstance(period, str):
        raise ParameterError(f"sample_period={period!r} must be a number [s] or 'auto'")
    hold = hold_steps(period, params.control_dt)
    key = (spec.plant, params, noisy, sensed, limit, hold, spec.seed, data_spec.key)
    data = CACHE.get(key)
    if data is None:
        data = CACHE.put(
            key,
            _collect_for(spec.plant, params, (noisy, sensed), limit, hold, spec.seed, data_spec),
        )
    return data


def _collect_for(
    plant: str,
    params: Params,
    environment: tuple[bool, bool],
    limit: float | None,
    hold: int,
    seed: int,
    spec: DataSpec,
) -> Dataset:
    """:func:`collect` on a fresh plant; ``environment`` = (process noise,
    sensor noise)."""
    noisy, sensed = environment
    steps = spec.samples * hold
    dist = process_noise(steps, seed, STREAM_DATA_NOISE) if noisy else None
    sensor = sensor_noise(steps + 1, seed, STREAM_DATA_SENSOR) if sensed else None
    return collect(
        make_plant(plant, params, limit),
        spec,
        hold=hold,
        seed=data_seed(seed),
        disturbances=dist,
        sensor=sensor,
    )


class DataCache:
    """A least-recently-used store of collected data sets, bounded in count
    (``size``) and in the bytes of their arrays (``budget``); a set larger
    than the budget is returned but not kept."""

    def __init__(self, size: int = CACHE_SIZE, budget: int = CACHE_BYTES) -> None:
        self.size, self.budget = size, budget
        self._items: collections.OrderedDict = collections.OrderedDict()
        self._lock = threading.Lock()  # the table's cells run on threads
        self.hits = self.misses = 0

    def get(self, key) -> Dataset | None:
        with self._lock:
            data = self._items.get(key)
            if data is None:
                self.misses += 1
                return None
            self.hits += 1
            self._items.move_to_end(key)
            return data

    def put(self, key, data: Dataset) -> Dataset:
        with self._lock:
            self._items[key] = data
            self._items.move_to_end(key)
            while self._items and (len(self._items) > self.size or self.nbytes > self.budget):
                self._items.popitem(last=False)
        return data

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays kept."""
        return sum(d.u.nbytes + d.y.nbytes for d in self._items.values())

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._items)


#: The process's collected data (:func:`deepc_data`).
CACHE = DataCache()


@functools.lru_cache(maxsize=CACHE_SIZE)
def auto_sample_period(
    plant: str,
    params: Params,
    noisy: bool,
    seed: int,
    duration: float = DataSpec.pulse_duration,
    sensed: bool = False,
) -> float:
    """DeePC's sampling period [s] by a data-driven rule: the dominant
    oscillation period of a pulse response (:func:`dominant_period`, on the
    plant, with the scenario's noise) divided by AUTO_HORIZON, rounded to a
    whole number (>= 1) of control periods; ``sensed``: measured through the
    sensor_noise scenario's sensors."""
    steps = max(1, int(round(duration / params.control_dt)))
    dist = process_noise(steps, seed, STREAM_PERIOD_NOISE) if noisy else None
    sensor = sensor_noise(steps + 1, seed, STREAM_PERIOD_SENSOR) if sensed else None
    period = dominant_period(make_plant(plant, params), duration, disturbances=dist, sensor=sensor)
    hold = max(1, int(round(period / AUTO_HORIZON / params.control_dt)))
    return hold * params.control_dt


def data_seed(seed: int) -> int:
    """The data collection's own seed, derived from the run's (stream 2)."""
    return int(np.random.default_rng([seed, STREAM_DATA]).integers(2**31))
