"""Policies for the flexsat environments: an mjsat Controller as a policy.

A policy maps a ``dm_env.TimeStep`` to an action.  :class:`ControllerPolicy`
rebuilds a :class:`~mjsat.plants.base.Measurement` from the observation
alone (the time from its own step count), asks the controller for a torque
and returns it normalized by the task's maximum torque, so a controller runs
unchanged on the MuJoCo and the FE environment.  The environments must keep
their dict observations (not ``flat_observation``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

import dm_env
import numpy as np

from mjsat import loop, suite
from mjsat.control.base import Controller
from mjsat.errors import MjsatError, ParameterError, check_number
from mjsat.experiment import build_for
from mjsat.plants.base import Measurement
from mjsat.scenarios import Scenario
from mjsat.spec import DEFAULT_PRESET, RunSpec, make_spec
from mjsat.suite.flexsat import MAX_TORQUE, stage_cost

Policy = Callable[[dm_env.TimeStep], np.ndarray]


def measurement_from_observation(observation, time: float) -> Measurement:
    """The Measurement an observation holds, at ``time`` [s]."""
    try:
        return Measurement(
            time=float(time),
            hub_angle=float(observation["hub_angle"][0]),
            hub_rate=float(observation["hub_rate"][0]),
            tip_deflection=float(observation["tip_deflection"][0]),
            tip_angle=float(observation["tip_angle"][0]),
            root_curvature=float(observation["root_curvature"][0]),
            root_curvature_rate=float(observation["root_curvature_rate"][0]),
        )
    except (KeyError, TypeError, IndexError) as error:
        raise ParameterError(
            f"observation lacks flexsat field {error}; a ControllerPolicy "
            "needs the dict observations (flat_observation=False)"
        ) from None


class ControllerPolicy:
    """An mjsat Controller as a policy on a flexsat environment.

    Args:
        controller: Any :class:`~mjsat.control.base.Controller`.
        max_torque: The environment's torque at action ±1 [N·m]
            (``env.task.max_torque``).
        control_dt: The environment's control timestep [s]
            (``env.control_timestep()``).

    The controller is reset at every first time step.  Torques beyond
    ±max_torque are clipped; ``saturated_steps`` counts them and
    ``peak_torque`` is the largest |torque| [N·m] the controller asked for.
    """

    def __init__(
        self, controller: Controller, max_torque: float = MAX_TORQUE, control_dt: float = 0.05
    ) -> None:
        check_number("max_torque", max_torque, positive=True, unit="N·m")
        check_number("control_dt", control_dt, positive=True, unit="s")
        self.controller = controller
        self.max_torque = float(max_torque)
        self.control_dt = float(control_dt)
        self._k = 0
        self.saturated_steps = 0
        self.peak_torque = 0.0

    @classmethod
    def for_environment(cls, controller: Controller, env) -> ControllerPolicy:
        """The policy with ``env``'s maximum torque and control timestep."""
        return cls(controller, env.task.max_torque, env.control_timestep())

    def __call__(self, time_step: dm_env.TimeStep) -> np.ndarray:
        if time_step.first():
            self.controller.reset()
            self._k = 0
            self.saturated_steps = 0
            self.peak_torque = 0.0
        obs = time_step.observation
        meas = measurement_from_observation(obs, self._k * self.control_dt)
        torque = float(self.controller(meas, float(obs["reference"][0])))
        self._k += 1
        self.peak_torque = max(self.peak_torque, abs(torque))
        if abs(torque) > self.max_torque:
            self.saturated_steps += 1
        return np.array([np.clip(torque / self.max_torque, -1.0, 1.0)])


def zero_policy(time_step: dm_env.TimeStep) -> np.ndarray:
    """No torque."""
    return np.zeros(1)


def random_policy(seed: int | None = None) -> Policy:
    """Uniform random actions in [−1, 1] from its own seeded RandomState (as
    dm_control's suite_test does)."""
    random = np.random.RandomState(seed)
    return lambda time_step: random.uniform(-1.0, 1.0, size=1)


def _episode(env: dm_env.Environment, policy: Policy, observers=()) -> int:
    """Steps of one episode of ``policy`` on ``env`` (the one driver,
    :func:`mjsat.loop.drive_steps`, until the last time step)."""
    steps = [0]

    def count(k: int, before: Any, action: Any, after: Any) -> None:
        steps[0] = k + 1

    loop.drive_steps(
        env.reset(),
        lambda k, action: env.step(action),
        policy,
        None,
        [count, *observers],
        done=lambda time_step: time_step.last(),
    )
    return steps[0]


def run_episode(env: dm_env.Environment, policy: Policy) -> tuple[float, int]:
    """(return, steps) of one episode of ``policy`` on ``env``."""
    total = [0.0]

    def add(k: int, before: Any, action: Any, after: dm_env.TimeStep) -> None:
        total[0] += after.reward

    steps = _episode(env, policy, [add])
    return total[0], steps


def suite_spec(
    name: str, env, seed: int = 0, preset: str | None = None, options: dict | None = None
) -> RunSpec:
    """The RunSpec of the study that matches ``env``: its plant kind and the
    world its task carries (``env.task.scenario``: the scenario's name and
    its nominal parameters; :data:`mjsat.suite.tasks.TASK_SCENARIOS`)."""
    scenario = _task_scenario(env)
    fields = {"config": options} if options else {}
    return make_spec(
        plant=env.physics.plant.name,
        controller=name,
        scenario=scenario.name,
        params=scenario.assumed_params,
        seed=seed,
        preset=preset or DEFAULT_PRESET,
        **fields,
    )


def _task_scenario(env) -> Scenario:
    """The world of ``env``'s task; a ParameterError for a task without one."""
    scenario = getattr(env.task, "scenario", None)
    if not isinstance(scenario, Scenario):
        raise ParameterError(
            f"the environment's task {env.task!r} carries no scenario; build it with "
            "mjsat.suite.load or mjsat.suite.flexsat.make_environment"
        )
    return scenario


def make_controller(
    name: str, env, seed: int = 0, preset: str | None = None, options: dict | None = None
) -> Controller:
    """Controller ``name`` (``none``, ``pd``, ``lyapunov``, ``deepc``, or any
    plug-in name or ``package.module:factory``, :mod:`mjsat.plugins`) for
    ``env``, set up as the study (:func:`mjsat.experiment.run`) sets it up
    for :func:`suite_spec`.

    The settings are the preset's (default ``reproduce``) with ``options``
    (config fields) on top.  The Lyapunov law assumes the task's nominal
    parameters (so on ``slew_heavy`` it meets the uncertainty scenario);
    DeePC's data are collected (:func:`mjsat.datapolicy.deepc_data`, seeded
    by ``seed``) on a fresh plant of the environment's kind and parameters,
    with the study's process noise when the task has process noise, as it
    would be on the real system.
    """
    spec = suite_spec(name, env, seed, preset, options)
    return build_for(spec, _task_scenario(env).seeded(seed))[0]


def evaluate(env, policy: Policy) -> dict:
    """One episode: its return, steps and the paper's cost Σ Q e² + R τ²
    (e the tip-angle error observed before each action, τ the torque it
    held, :func:`mjsat.suite.flexsat.stage_cost`), computed apart from the
    reward."""
    totals = {"return": 0.0, "cost": 0.0}

    def add(k: int, before: dm_env.TimeStep, action: Any, after: dm_env.TimeStep) -> None:
        obs = before.observation
        error = float(obs["tip_angle"][0] - obs["reference"][0])
        totals["cost"] += stage_cost(error, env.task.torque)
        totals["return"] += after.reward

    steps = _episode(env, policy, [add])
    return {"return": totals["return"], "steps": steps, "cost": totals["cost"]}


def main(argv: list[str] | None = None) -> int:
    """Episode returns of controllers on a flexsat task, on each plant (JSON).

    ``python -m mjsat.suite.policies [--task slew] [--plants mujoco,fe] ...``
    prints one JSON object."""
    parser = argparse.ArgumentParser(description=(main.__doc__ or "").splitlines()[0])
    parser.add_argument("--task", default="slew")
    parser.add_argument("--plants", default="mujoco,fe")
    parser.add_argument("--controllers", default="none,random,pd,lyapunov,deepc")
    parser.add_argument("--time-limit", type=float, default=150.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--preset",
        default=None,
        help="controller settings (mjsat.control.PRESETS; default reproduce)",
    )
    args = parser.parse_args(argv)
    try:
        rows = []
        for plant in args.plants.split(","):
            for name in args.controllers.split(","):
                env = suite.load(
                    "flexsat",
                    args.task,
                    task_kwargs={"random": args.seed, "time_limit": args.time_limit},
                    environment_kwargs={"plant": plant},
                )
                if name == "random":
                    policy, adapter = random_policy(args.seed), None
                else:
                    adapter = ControllerPolicy.for_environment(
                        make_controller(name, env, args.seed, preset=args.preset), env
                    )
                    policy = adapter
                row = {"plant": plant, "controller": name, **evaluate(env, policy)}
                if adapter is not None:
                    row.update(
                        peak_torque=adapter.peak_torque, saturated_steps=adapter.saturated_steps
                    )
                rows.append(row)
    except MjsatError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    json.dump(
        {
            "task": args.task,
            "time_limit": args.time_limit,
            "seed": args.seed,
            "preset": args.preset or DEFAULT_PRESET,
            "max_torque": MAX_TORQUE,
            "rows": rows,
        },
        sys.stdout,
        indent=1,
    )
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
