"""The generated MuJoCo models: naming contract, physics layout, assets, errors."""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

from mjsat import cli, mjcf, mjmodes
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants import mujoco as mjplant

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KINDS = ("links", "flexcomp")


@pytest.fixture(scope="module", params=KINDS)
def kind(request):
    return request.param


@pytest.fixture(scope="module")
def model(kind):
    return mjcf.build_model(Params(mujoco_model=kind))


def test_naming_contract(model, kind):
    p = Params()
    hub = model.joint("hub")
    assert hub.type[0] == mujoco.mjtJoint.mjJNT_HINGE
    assert np.allclose(hub.axis, [0, 0, 1])
    assert model.body(hub.bodyid[0]).name == "hub"
    act = model.actuator("hub_torque")
    assert act.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT and act.trnid[0] == hub.id
    assert act.gear[0] == 1.0 and act.ctrllimited[0] == 0
    assert act.gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED and act.gainprm[0] == 1.0
    assert act.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
    kinds = {
        "hub_angle": mujoco.mjtSensor.mjSENS_JOINTPOS,
        "hub_rate": mujoco.mjtSensor.mjSENS_JOINTVEL,
        "tip_pos": mujoco.mjtSensor.mjSENS_FRAMEPOS,
    }
    for name, sensor_type in kinds.items():
        assert model.sensor(name).type[0] == sensor_type
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert np.allclose(data.site("root").xpos, 0.0)
    assert np.allclose(data.site("tip").xpos, [p.L, 0, 0])
    assert np.allclose(data.sensor("tip_pos").data, [p.L, 0, 0])
    assert np.allclose(model.opt.gravity, 0.0)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert model.opt.timestep == 0.005  # "auto" for the paper's parameters
    if kind == "links":
        for j in range(1, p.segments + 1):
            joint = model.joint(f"hinge_{j}")
            assert model.body(joint.bodyid[0]).name == f"link_{j}"
            # rigid finite elements: hinges at the segment midpoints, EI/ℓ
            assert data.joint(f"hinge_{j}").xanchor[0] == pytest.approx(
                (j - 0.5) * p.element_length
            )
            assert joint.stiffness[0] == pytest.approx(p.EI / p.element_length)


def test_mass_and_inertia_about_the_hub(model, kind):
    """The total inertia about the hub axis at rest (mass matrix entry) and
    the beam's mass match the continuum: J + ρL³/3 (links exactly; the
    flexcomp's lumped masses up to the lumping's O(ℓ²))."""
    p = Params()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    hub = model.jnt_dofadr[model.joint("hub").id]
    beam_mass = float(np.sum(model.body_mass[2:]))
    if kind == "links":
        assert M[hub, hub] == pytest.approx(p.total_inertia, rel=1e-12)
        assert beam_mass + model.body_mass[1] == pytest.approx(p.rho * p.L, rel=1e-12)
    else:
        l, n = p.element_length, p.segments
        x = l * np.arange(1, n + 1)
        lumped = p.J + p.rho * l * (np.sum(x[:-1] ** 2) + 0.5 * p.L**2)
        # (plus the points' tiny own inertia, 1e-6 m per axis)
        assert M[hub, hub] == pytest.approx(lumped, rel=1e-6)
        assert M[hub, hub] == pytest.approx(p.total_inertia, rel=1e-3)
        # the root's half segment sits on the hub axis: not a point body
        assert beam_mass == pytest.approx(p.rho * (p.L - l / 2), rel=1e-12)


def test_flexcomp_is_a_clamped_rod():
    m = mjcf.build_model(Params(mujoco_model="flexcomp"))
    p = Params()
    assert m.nflex == 1 and m.flex_dim[0] == 1 and m.neq == 1
    assert m.eq_type[0] == mujoco.mjtEq.mjEQ_FLEX
    # points 0 and 1 pinned to the hub; the clamped edge is FLEX_ROOT_EDGE·ℓ
    assert list(m.flex_vertbodyid[:2]) == [m.body("hub").id] * 2
    edge = np.diff(m.flex_vert[:2, 0])[0]
    assert edge == pytest.approx(mjcf.FLEX_ROOT_EDGE * p.element_length)
    # the root vertex's bending stiffness is that of a clamp, 2EI/ℓ as a hinge
    records = m.flex_bending[1:].reshape(-1, 10)
    assert 2 * records[0, 4] == pytest.approx(
        2 * p.EI / (p.element_length * (1 + mjcf.FLEX_ROOT_EDGE))
    )
    assert 2 * records[1, 4] == pytest.approx(p.EI / p.element_length)


def test_linear_stiffness_matches_the_joint_springs():
    """K from differentiating qfrc_passive equals the declared stiffness."""
    m = mjcf.build_model(Params())
    M, K = mjmodes.linear_matrices(m)
    assert np.allclose(K, np.diag(m.jnt_stiffness), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", KINDS)
def test_assets_are_up_to_date(name):
    """The committed assets are what ``mjsat mjcf`` writes for the paper's
    parameters; regenerate with ``mjsat mjcf`` and ``mjsat mjcf --param
    mujoco_model=flexcomp`` from the repository root."""
    if not os.path.isfile(os.path.join(ROOT, "pyproject.toml")):
        pytest.skip("no checkout beside these tests (run from an installed wheel)")
    params = Params(mujoco_model=name)
    path = os.path.join(ROOT, mjcf.default_path(params))
    with open(path, encoding="utf-8") as handle:
        committed = handle.read()
    assert committed == mjcf.to_xml(params), f"{path} is stale: run mjsat mjcf"


def test_cli_writes_the_mjcf(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["mjcf", "--param", "mujoco_model=flexcomp", "--json"]) == 0
    assert capsys.readouterr().out.strip() == '{"path": "assets/flexsat_flexcomp.xml"}'
    text = (tmp_path / "assets" / "flexsat_flexcomp.xml").read_text()
    assert text == mjcf.to_xml(Params(mujoco_model="flexcomp"))
    out = tmp_path / "m.xml"
    assert cli.main(["mjcf", "-o", str(out), "--param", "segments=8"]) == 0
    assert out.read_text() == mjcf.to_xml(Params(segments=8))


def test_xml_round_trip_keeps_the_modes(kind):
    """The written MJCF (6 significant digits) compiles to the same modes."""
    params = Params(mujoco_model=kind)
    reloaded = mujoco.MjModel.from_xml_string(mjcf.to_xml(params))
    a = mjmodes.linear_modes(reloaded)[:4]
    b = mjplant.frequencies(params, 4)
    assert a == pytest.approx(b, rel=1e-5)


def test_timestep_too_large_is_rejected(kind):
    m = mjcf.build_model(Params(mujoco_model=kind))
    limit = mjmodes.max_stable_timestep(m)
    omega_max = mjmodes.linear_modes(m)[-1]
    assert limit == pytest.approx(mjmodes.STABILITY_MARGIN * 2 / omega_max)
    assert m.opt.timestep < limit
    with pytest.raises(ParameterError, match=r"mujoco_timestep=0\.0125"):
        mjcf.build_model(Params(mujoco_model=kind, mujoco_timestep=0.0125))


def test_bad_input_errors(tmp_path, capsys):
    with pytest.raises(ParameterError, match="segments=0"):
        Params(segments=0)
    with pytest.raises(ParameterError, match="segments=401"):
        mjcf.build_spec(Params(segments=401))
    with pytest.raises(ParameterError, match="EI"):
        Params.from_strings(["EI=nan"])
    with pytest.raises(ParameterError, match="mujoco_model='cable'"):
        Params(mujoco_model="cable")
    # segments=40 needs a smaller step than 0.005 s; "auto" finds one
    with pytest.raises(ParameterError, match="segments=40"):
        mjcf.build_model(Params(segments=40, mujoco_timestep=0.005))
    mjcf.build_model(Params(segments=40, mujoco_timestep=0.001))
    status = cli.main(["mjcf", "-o", str(tmp_path / "x.xml"), "--param", "mujoco_timestep=0.01"])
    err = capsys.readouterr().err
    assert status == 2 and "mujoco_timestep=0.01" in err and err.count("\n") == 1
    assert not (tmp_path / "x.xml").exists()


def test_flexcomp_single_segment_and_extremes():
    """Edge cases either build and behave or are refused, never NaN."""
    for params in (Params(segments=1), Params(segments=1, mujoco_model="flexcomp")):
        omega = mjplant.frequencies(params, 1)
        assert np.all(np.isfinite(omega)) and omega[0] > 0
    assert math.isfinite(mjplant.frequencies(Params(J=1e-3), 1)[0])
