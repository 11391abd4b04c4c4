"""Cross-simulator validation: analytic vs FE vs the two MuJoCo models.

:func:`validate` measures, for one parameter set:

- ``modes``: the first flexible natural frequencies [rad/s] of the analytic
  hub-beam, the FE model and both MuJoCo models, with relative errors
  against analytic;
- ``free_response``: the 5 N·m one-control-period hub impulse, 60 s of free
  motion, on the FE plant and the MuJoCo plants, compared by NRMSE;
- ``convergence``: MuJoCo mode errors for N = 5, 10, 20, 40 links/edges;
- ``large_angle``: a 1 rad rest-to-rest slew (bang-bang torque), where
  MuJoCo's exact kinematics (foreshortening, centrifugal stiffening) depart
  from the linear FE model; the same manoeuvre scaled to 0.01 rad separates
  that geometric nonlinearity from discretization error.

NRMSE of a signal x against the FE plant's x_fe on the control grid:
``sqrt(mean((x − x_fe)²)) / (max(x_fe) − min(x_fe))`` [-] (a fraction; the
report prints percent).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjsat import mjcf, modal
from mjsat.control.base import Controller, ZeroTorque
from mjsat.experiment import simulate
from mjsat.params import Params
from mjsat.plants.base import Measurement, Plant
from mjsat.plants.fe import FEModel, FEPlant
from mjsat.plants.mujoco import MujocoPlant, frequencies
from mjsat.trajectory import Trajectory

MODE_COUNT = 4
IMPULSE = 5.0  # [N·m] over the first control period
FREE_DURATION = 60.0  # [s]
CONVERGENCE_SEGMENTS = (5, 10, 20, 40)
SLEW_ANGLE = 1.0  # [rad]
SLEW_TIME = 20.0  # [s] of bang-bang torque (about 2 first-mode periods)
SLEW_DURATION = 40.0  # [s] simulated (the last 20 s free)
SMALL_SLEW = 0.01  # [rad] the same slew in the linear regime
SIGNALS = ("hub_angle", "tip_deflection", "tip_angle", "root_curvature")


def nrmse(x: np.ndarray, reference: np.ndarray) -> float:
    """RMS of x − reference over the range of reference [-] (module doc)."""
    x, reference = np.asarray(x, float), np.asarray(reference, float)
    span = float(np.max(reference) - np.min(reference))
    rms = float(np.sqrt(np.mean((x - reference) ** 2)))
    return rms / span if span > 0 else (0.0 if rms == 0 else math.inf)


class BangBang(Controller):
    """Open-loop rest-to-rest slew: +τ for T/2, −τ for T/2, then zero, with
    τ = 4 J̃ θ/T² for the total inertia J̃ (exact for a rigid body)."""

    name = "bangbang"

    def __init__(self, params: Params, angle: float, period: float) -> None:
        self.torque = 4.0 * params.total_inertia * angle / period**2
        self.period, self.dt, self.angle = period, params.control_dt, angle
        self._k = 0

    def reset(self) -> None:
        self._k = 0

    def __call__(self, measurement: Measurement, reference: float) -> float:
        t = self._k * self.dt
        self._k += 1
        if t < self.period / 2 - 1e-9:
            return self.torque
        return -self.torque if t < self.period - 1e-9 else 0.0

    def settings(self) -> dict:
        return {
            "controller": self.name,
            "slew_angle": self.angle,
            "slew_time": self.period,
            "slew_torque": self.torque,
        }


def _plants(params: Params) -> dict[str, Plant]:
    return {
        "fe": FEPlant(params),
        "mujoco": MujocoPlant(params.replace(mujoco_model="links")),
        "flexcomp": MujocoPlant(params.replace(mujoco_model="flexcomp")),
    }


def _errors(omega: np.ndarray, reference: np.ndarray) -> list[float]:
    return [float(e) for e in omega / reference - 1.0]


def mode_table(params: Params, count: int = MODE_COUNT) -> dict[str, Any]:
    """Frequencies [rad/s] of each model and relative errors vs analytic."""
    analytic = modal.frequencies(params, count)
    omega = {
        "analytic": analytic,
        "fe": FEModel.build(params).frequencies(count),
        "mujoco": frequencies(params.replace(mujoco_model="links"), count),
        "flexcomp": frequencies(params.replace(mujoco_model="flexcomp"), count),
    }
    table: dict[str, Any] = {k: [float(w) for w in v] for k, v in omega.items()}
    table["relative_error"] = {k: _errors(omega[k], analytic) for k in ("fe", "mujoco", "flexcomp")}
    return table


def convergence(params: Params, segments=CONVERGENCE_SEGMENTS, count: int = 3) -> dict[str, Any]:
    """Relative mode errors vs analytic of both MuJoCo models per N."""
    analytic = modal.frequencies(params, count)
    result: dict[str, Any] = {"segments": list(segments)}
    for kind in ("links", "flexcomp"):
        result[kind] = [
            _errors(frequencies(params.replace(mujoco_model=kind, segments=n), count), analytic)
            for n in segments
        ]
    return result


def _compare(runs: dict[str, Trajectory]) -> dict[str, dict[str, float]]:
    """NRMSE of every MuJoCo run's signals against the FE run."""
    fe = runs["fe"]
    return {
        label: {f"nrmse_{name}": nrmse(getattr(traj, name), getattr(fe, name)) for name in SIGNALS}
        for label, traj in runs.items()
        if label != "fe"
    }


def free_response(params: Params) -> tuple[dict[str, Any], dict[str, Trajectory]]:
    """The impulse response on every plant, compared with the FE plant."""
    runs = {}
    for label, plant in _plants(params).items():
        plant.reset()
        runs[label] = simulate(
            plant,
            ZeroTorque(),
            FREE_DURATION,
            reference=0.0,
            impulse=IMPULSE,
            settings={"scenario": "free_response", "label": label},
        )
    scores = _compare(runs)
    result = {
        **scores["mujoco"],
        "flexcomp": scores["flexcomp"],
        "impulse": IMPULSE,
        "duration": FREE_DURATION,
    }
    return result, runs


def large_angle(params: Params) -> dict[str, Any]:
    """The 1 rad slew on FE and MuJoCo (links), against the same slew at
    0.01 rad scaled by 100 (linear regime)."""
    result: dict[str, Any] = {
        "slew_angle": SLEW_ANGLE,
        "slew_time": SLEW_TIME,
        "duration": SLEW_DURATION,
    }
    for key, angle in (("large", SLEW_ANGLE), ("small", SMALL_SLEW)):
        runs = {}
        for label, plant in (
            ("fe", FEPlant(params)),
            ("mujoco", MujocoPlant(params.replace(mujoco_model="links"))),
        ):
            plant.reset()
            runs[label] = simulate(
                plant, BangBang(params, angle, SLEW_TIME), SLEW_DURATION, reference=angle
            )
        fe, mj = runs["fe"], runs["mujoco"]
        result[key] = {
            **_compare(runs)["mujoco"],
            "max_tip_deflection_fe": float(np.max(np.abs(fe.tip_deflection))),
            "max_tip_deflection_mujoco": float(np.max(np.abs(mj.tip_deflection))),
            "final_hub_angle_fe": float(fe.hub_angle[-1]),
            "final_hub_angle_mujoco": float(mj.hub_angle[-1]),
        }
        result["torque"] = BangBang(params, SLEW_ANGLE, SLEW_TIME).torque
    result["nonlinearity_tip_deflection"] = (
        result["large"]["nrmse_tip_deflection"] - result["small"]["nrmse_tip_deflection"]
    )
    return result


def validate(params: Params | None = None, rerun: str | None = None) -> dict[str, Any]:
    """Run every comparison (module doc); JSON-serializable result with the
    contract's keys ``modes`` {analytic, fe, mujoco} and ``free_response``
    {nrmse_hub_angle, nrmse_tip_deflection}, plus ``convergence`` and
    ``large_angle``.  With ``rerun`` a path, the free-response runs are
    recorded there (mjsat.record)."""
    params = params or Params()
    free, runs = free_response(params)
    result = {
        "params": mjcf.resolve_timestep(params).to_dict(),
        "modes": mode_table(params),
        "free_response": free,
        "convergence": convergence(params),
        "large_angle": large_angle(params),
    }
    if rerun is not None:
        from mjsat import record  # rerun takes 1.1 s to import: only when asked

        record.record_validation(runs, rerun)
    return result


# ----------------------------------------------------------------------
def _pct(x: float) -> str:
    return f"{100.0 * x:+.3f} %"


def format_report(result: dict[str, Any]) -> str:
    """The human-readable tables of a :func:`validate` result."""
    modes, lines = result["modes"], []
    err = modes["relative_error"]
    lines.append("natural frequencies [rad/s] (error vs analytic)")
    lines.append(
        f"{'mode':>4}  {'analytic':>9}  {'FE':>20}  {'MuJoCo links':>20}  {'MuJoCo flexcomp':>20}"
    )
    for i, w in enumerate(modes["analytic"]):
        cells = [f"{modes[k][i]:9.5f} {_pct(err[k][i]):>10}" for k in ("fe", "mujoco", "flexcomp")]
        lines.append(f"{i + 1:>4}  {w:9.5f}  " + "  ".join(f"{c:>20}" for c in cells))
    conv = result["convergence"]
    lines.append("")
    lines.append("convergence: mode 1 / 2 / 3 error vs analytic")
    for kind in ("links", "flexcomp"):
        for n, e in zip(conv["segments"], conv[kind], strict=True):
            lines.append(f"  {kind:<9} N={n:<3} " + " / ".join(_pct(x) for x in e))
    free = result["free_response"]
    lines.append("")
    lines.append(
        f"free response ({free['impulse']:g} N·m impulse, {free['duration']:g} s), "
        "NRMSE vs FE (RMS error / FE range)"
    )
    for label, scores in (("MuJoCo links", free), ("MuJoCo flexcomp", free["flexcomp"])):
        lines.append(
            f"  {label:<16} "
            + "  ".join(f"{name} {100 * scores['nrmse_' + name]:.3f} %" for name in SIGNALS)
        )
    big = result["large_angle"]
    lines.append("")
    lines.append(
        f"large angle: {big['slew_angle']:g} rad bang-bang slew in "
        f"{big['slew_time']:g} s (±{big['torque']:.3g} N·m), MuJoCo links vs linear FE"
    )
    for key, label in (("large", f"{big['slew_angle']:g} rad"), ("small", "0.01 rad")):
        r = big[key]
        lines.append(
            f"  {label:<8} NRMSE hub angle {100 * r['nrmse_hub_angle']:.3f} %, "
            f"tip deflection {100 * r['nrmse_tip_deflection']:.3f} %; max |tip| "
            f"FE {r['max_tip_deflection_fe']:.4g} m, MuJoCo "
            f"{r['max_tip_deflection_mujoco']:.4g} m"
        )
    lines.append(
        f"  geometric nonlinearity (tip NRMSE large − small): "
        f"{100 * big['nonlinearity_tip_deflection']:+.3f} %"
    )
    return "\n".join(lines)
