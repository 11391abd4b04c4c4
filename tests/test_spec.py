"""RunSpec: validation, JSON round trip, content key, presets, make_spec."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjsat import collection, experiment, loop, pulse
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.spec import (
    CONTROLLERS,
    PLANTS,
    PRESETS,
    SCENARIOS,
    DataSpec,
    DeePCConfig,
    LyapunovConfig,
    PDConfig,
    RunSpec,
    make_spec,
    preset_config,
)

#: The key of the default spec: it must never change unless a field's
#: default or meaning does (then SCHEMA or the defaults moved, on purpose).
DEFAULT_KEY = "8a0caa123a8b8b3f"

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
positive = st.floats(0.01, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def specs(draw) -> dict:
    """A dict of RunSpec fields, as a user or a sweep file gives them."""
    controller = draw(st.sampled_from(CONTROLLERS))
    fields = {
        "plant": draw(st.sampled_from(PLANTS)),
        "controller": controller,
        "scenario": draw(st.sampled_from(SCENARIOS)),
        "preset": draw(st.sampled_from(PRESETS)),
        "reference": draw(finite),
        "impulse": draw(finite),
        "duration": draw(st.floats(0.05, 1000.0)),
        "seed": draw(st.integers(0, 2**40)),
        "EI": draw(positive),
        "J": draw(st.integers(1, 5000)),
    }
    if controller == "deepc":
        fields["config.lambda_g"] = draw(st.floats(0.0, 1e4))
        fields["config.rank"] = draw(
            st.one_of(st.sampled_from(("full", "turning", "none")), st.integers(1, 80))
        )
        fields["data.samples"] = draw(st.integers(2, 10_000))
        fields["data.angles"] = sorted(draw(st.tuples(finite, finite)))
    elif controller == "lyapunov":
        fields["config.curvature"] = draw(st.sampled_from(("sensor", "none", "difference")))
    return fields


@settings(max_examples=60, deadline=None, derandomize=True)
@given(specs())
def test_round_trip_dict_spec_json_spec(fields):
    spec = make_spec(**fields)
    again = RunSpec.from_json(spec.to_json())
    assert again == spec and again.key == spec.key
    assert RunSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    assert spec.to_json() == again.to_json()


def test_default_key_is_stable_across_processes():
    assert RunSpec().key == DEFAULT_KEY
    code = "from mjsat.spec import RunSpec; print(RunSpec().key)"
    other = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONHASHSEED": "123", "PATH": ""},
        timeout=60,
    )
    assert other.stdout.strip() == DEFAULT_KEY, other.stderr


def test_same_value_spelled_differently_has_one_key():
    assert make_spec(EI=120).key == make_spec(EI=120.0).key == RunSpec().key
    assert make_spec(impulse=-0.0).key == make_spec(impulse=0).key
    assert make_spec(seed=3.0).key == make_spec(seed=3).key


CHANGES = [
    {"plant": "mujoco"},
    {"controller": "pd"},
    {"scenario": "noise"},
    {"preset": "as_written"},
    {"reference": 0.2},
    {"duration": 149.0},
    {"impulse": 1e-9},
    {"seed": 1},
    {"EI": 121.0},
    {"segments": 21},
    {"mujoco_model": "flexcomp"},
]


@pytest.mark.parametrize("change", CHANGES, ids=[next(iter(c)) for c in CHANGES])
def test_any_field_changes_the_key(change):
    assert make_spec(**change).key != RunSpec().key


def test_deepc_config_and_data_change_the_deepc_key_only():
    deepc = make_spec(controller="deepc")
    assert make_spec(deepc, **{"config.lambda_y": 1.0}).key != deepc.key
    assert make_spec(deepc, **{"data.samples": 3999}).key != deepc.key
    # data do not matter to a controller that uses none
    lyap = make_spec(controller="lyapunov")
    assert make_spec(lyap, **{"data.samples": 3999}).key == lyap.key
    assert make_spec(lyap, **{"config.k1": 0.2}).key != lyap.key


BAD = [
    ({"plant": "abaqus"}, "plant 'abaqus'"),
    ({"controller": "hinf"}, "controller 'hinf'"),
    ({"scenario": "storm"}, "scenario 'storm'"),
    ({"preset": "best"}, "preset 'best'"),
    ({"reference": float("nan")}, "reference=nan"),
    ({"impulse": "x"}, "impulse='x'"),
    ({"duration": 0.0}, "duration=0.0 must be > 0"),
    ({"duration": float("inf")}, "duration=inf must be a finite number"),
    ({"duration": 1e9}, "duration=1000000000.0"),
    ({"seed": -1}, "seed=-1"),
    ({"seed": 1.5}, "seed=1.5"),
    ({"EI": -1.0}, "EI=-1.0"),
    ({"bogus": 1}, "field 'bogus'"),
    ({"controller": "deepc", "config.lamda_g": 1.0}, "did you mean 'lambda_g'"),
    ({"controller": "deepc", "config.t_ini": 0}, "t_ini=0"),
    ({"controller": "deepc", "config.rank": "half"}, "rank 'half'"),
    ({"controller": "deepc", "config.rank": 0}, "rank=0"),
    ({"controller": "deepc", "config.sample_period": -0.5}, "sample_period=-0.5"),
    ({"controller": "deepc", "config.start": "later"}, "start 'later'"),
    ({"controller": "deepc", "config.solver": "qpoases"}, "solver 'qpoases'"),
    ({"controller": "deepc", "config.torque_bounds": [1.0, -1.0]}, "torque_bounds"),
    ({"controller": "deepc", "config.lambda_y": -1.0}, "lambda_y=-1.0"),
    ({"controller": "lyapunov", "config.curvature": "guess"}, "curvature source 'guess'"),
    ({"controller": "lyapunov", "config.a2": 0.0}, "a2=0.0"),
    ({"controller": "pd", "config.kp": -1.0}, "kp=-1.0"),
    ({"controller": "pd", "config.output": "base"}, "PD output 'base'"),
    ({"data.samples": 1}, "samples=1"),
    ({"data.dither": -0.1}, "dither=-0.1"),
    ({"data.angles": [0.2, 0.1]}, "angles"),
    ({"data.dwell": [0.0, 1.0]}, "dwell"),
    ({"data.source": "elsewhere"}, "source 'elsewhere'"),
    ({"data.bogus": 1}, "data field 'bogus'"),
    # The baselines' configs go through the same value checks (mjsat.errors), so a
    # non-finite weight is refused everywhere: SPC took q = inf before they shared them.
    ({"controller": "spc", "config.q": float("inf")}, "SPC q=inf must be a finite number"),
    ({"controller": "spc", "config.r": -1.0}, "SPC r=-1.0 must be >= 0"),
    ({"controller": "spc", "config.t_ini": 1.5}, "SPC t_ini=1.5 must be an integer >= 1"),
    ({"controller": "spc", "config.torque_bounds": [1.0, 1.0]}, "must satisfy lo < hi"),
    ({"controller": "lqg", "config.r": float("nan")}, "LQG r=nan must be a finite number"),
    ({"controller": "lqg", "config.q": 0.0}, "LQG q=0.0 must be > 0"),
    ({"controller": "mpc", "config.torque_bounds": [0.1, 1.0]}, "must have lo < 0 < hi"),
    ({"controller": "mpc", "config.torque_bounds": [-1.0, "x"]}, "MPC torque_bounds='x'"),
]


@pytest.mark.parametrize("fields, named", BAD, ids=[str(f) for f, _ in BAD])
def test_every_invalid_field_is_named(fields, named):
    with pytest.raises(ParameterError, match=named.replace("(", r"\(").replace(".", r"\.")):
        make_spec(**fields)


def test_unknown_fields_list_the_valid_ones():
    with pytest.raises(ParameterError) as info:
        RunSpec.from_dict({"plant": "fe", "contoller": "pd"})
    message = str(info.value)
    assert "'contoller'" in message and "controller" in message and "did you mean" in message
    with pytest.raises(ParameterError, match="valid choices: kp, kd, output"):
        PDConfig.from_dict({"ki": 1.0})


def test_config_must_match_its_controller():
    with pytest.raises(ParameterError, match="LyapunovConfig"):
        RunSpec(controller="lyapunov", config=PDConfig())
    assert isinstance(RunSpec(controller="deepc").config, DeePCConfig)


def test_presets_are_config_values_built_fresh():
    a, b = preset_config("deepc", "reproduce"), preset_config("deepc", "reproduce")
    assert a == b and a is not b
    assert (a.sample_period, a.start) == ("auto", "rest")
    written = preset_config("deepc", "as_written")
    assert (written.sample_period, written.start) == (0.05, "paper")
    assert preset_config("lyapunov", "reproduce") == LyapunovConfig(curvature="none")
    assert preset_config("lyapunov", "as_written") == LyapunovConfig(curvature="sensor")


def test_make_spec_layers():
    base = make_spec(controller="deepc", EI=80.0, **{"config.lambda_g": 5.0})
    assert base.params == Params(EI=80.0) and base.config.lambda_g == 5.0
    kept = make_spec(base, seed=4)
    assert kept.config.lambda_g == 5.0 and kept.params.EI == 80.0 and kept.seed == 4
    # a new controller or preset starts from that preset's config
    assert make_spec(base, preset="as_written").config.sample_period == 0.05
    assert make_spec(base, controller="lyapunov").config == LyapunovConfig(curvature="none")
    assert make_spec(params={"J": 800}).params.J == 800.0
    assert make_spec(data=DataSpec(samples=10)).data.samples == 10
    assert make_spec(base).describe() == {"config.lambda_g": 5.0, "params.EI": 80.0}


def test_every_loop_goes_through_the_one_driver(monkeypatch):
    """Runs, data collection, the pulse response and the suite's episodes all
    step through loop.drive_steps (no loop of their own); the fast data paths
    are propagations checked against this one (tests/test_datacollect.py)."""
    calls = []
    real = loop.drive_steps

    def counting(first, step, policy, steps, observers=(), done=None):
        calls.append(steps)
        return real(first, step, policy, steps, observers, done)

    monkeypatch.setattr(loop, "drive_steps", counting)
    experiment.run(make_spec(duration=1.0))
    assert calls == [20]
    collection.collect(FEPlant(Params()), DataSpec(samples=10), hold=2, method="step")
    assert calls[-1] == 20
    pulse.dominant_period(FEPlant(Params()), duration=5.0, method="step")
    assert calls[-1] == 100
    from mjsat import suite
    from mjsat.suite import policies

    env = suite.load(
        "flexsat", "slew", task_kwargs={"time_limit": 1.0}, environment_kwargs={"plant": "fe"}
    )
    assert policies.run_episode(env, policies.zero_policy)[1] == 20
    assert calls[-1] is None and len(calls) == 4
