import math

import pytest

from mjsat.errors import ParameterError
from mjsat.params import Params, field_names


def test_defaults_are_the_papers():
    p = Params()
    assert (p.EI, p.J, p.rho, p.L, p.segments, p.control_dt) == (120.0, 400.0, 20.0, 5.0, 20, 0.05)
    assert p.element_length == pytest.approx(0.25)
    # J + rho L^3 / 3 = 400 + 20 * 125 / 3 = 1233.3 kg m^2
    assert p.total_inertia == pytest.approx(1233.333, rel=1e-6)


@pytest.mark.parametrize(
    "name,value",
    [
        ("EI", -1.0),
        ("J", 0.0),
        ("rho", math.nan),
        ("L", math.inf),
        ("control_dt", -0.05),
        ("segments", 0),
        ("segments", 2.5),
        ("segments", True),
        ("EI", "120"),
        ("rho_inf", 1.5),
        ("mujoco_model", "cable"),
        ("mujoco_timestep", -0.03),
    ],
)
def test_bad_values_name_field_and_value(name, value):
    with pytest.raises(ParameterError) as info:
        Params().replace(**{name: value})
    assert name in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unknown_name_lists_valid_names():
    with pytest.raises(ParameterError, match="unknown parameter 'E'.*EI, J, rho, L"):
        Params().replace(E=1.0)


def test_from_strings_parses_types():
    p = Params.from_strings(["J=800", "segments=40", "mujoco_model=flexcomp", " rho = 4e1 "])
    assert (p.J, p.segments, p.mujoco_model, p.rho) == (800.0, 40, "flexcomp", 40.0)
    assert isinstance(p.segments, int)


@pytest.mark.parametrize(
    "item,match",
    [
        ("J", "NAME=VALUE"),
        ("=3", "NAME=VALUE"),
        ("J=", "NAME=VALUE"),
        ("J=abc", "J='abc'"),
        ("segments=2.5", "segments='2.5'"),
        ("foo=1", "unknown parameter 'foo'"),
    ],
)
def test_from_strings_rejects_malformed(item, match):
    with pytest.raises(ParameterError, match=match):
        Params.from_strings([item])


def test_round_trip_dict():
    p = Params(J=800.0, segments=10)
    assert Params.from_dict(p.to_dict()) == p
    assert set(p.to_dict()) == set(field_names())


def test_frozen():
    with pytest.raises(AttributeError):
        Params().J = 1.0  # type: ignore[misc]
