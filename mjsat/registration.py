"""Gymnasium ids of the flexsat tasks, registered when mjsat is imported.

Entry points are strings, so registering imports neither MuJoCo nor
dm_control; ``gymnasium.make`` imports :mod:`mjsat.suite.gym_env` (one
environment, ``backend="mujoco"`` or ``"fe"``) and ``gymnasium.make_vec``
with ``vectorization_mode="vector_entry_point"`` imports
:mod:`mjsat.suite.gym_vector` (many episodes stepped at once: FE as one
matrix product, MuJoCo as one ``mujoco.rollout`` call per control period).

``import mjsat`` does not import gymnasium either, because gymnasium imports
NumPy and the ``mjsat`` command must set the BLAS thread count before NumPy
loads (``mjsat.cli.main``).  If gymnasium is already loaded the ids are
registered at once; otherwise a one-shot import hook registers them as soon
as gymnasium's own import finishes, so either import order works.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

#: Gymnasium id of each task of the flexsat domain.
GYM_IDS = {
    "slew": "mjsat/FlexSat-Slew-v0",
    "slew_heavy": "mjsat/FlexSat-SlewHeavy-v0",
    "slew_noisy": "mjsat/FlexSat-SlewNoisy-v0",
    "slew_sensor_noise": "mjsat/FlexSat-SlewSensorNoise-v0",
    "stabilize": "mjsat/FlexSat-Stabilize-v0",
    "track": "mjsat/FlexSat-Track-v0",
}
#: Gymnasium ids of the learning variants (``scaled=True``: observations and
#: rewards on scales of order one, :mod:`mjsat.suite.gym_env`), by task; the
#: ``-v0`` ids keep their meaning.
SCALED_GYM_IDS = {
    "slew": "mjsat/FlexSat-SlewScaled-v0",
    "track": "mjsat/FlexSat-TrackScaled-v0",
}
#: Episode length [control steps]: the suite's 150 s at the 0.05 s control period.
MAX_EPISODE_STEPS = 3000
ENTRY_POINT = "mjsat.suite.gym_env:FlexSatEnv"
VECTOR_ENTRY_POINT = "mjsat.suite.gym_vector:make_vector_env"


def register_gym_envs() -> None:
    """Register every id of :data:`GYM_IDS` and :data:`SCALED_GYM_IDS` not
    registered yet (imports gymnasium)."""
    import gymnasium  # here, not at module level: see the module docstring

    variants: list[tuple[str, dict[str, object]]] = [
        (env_id, {"task": task}) for task, env_id in GYM_IDS.items()
    ]
    variants += [
        (env_id, {"task": task, "scaled": True}) for task, env_id in SCALED_GYM_IDS.items()
    ]
    for env_id, kwargs in variants:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=ENTRY_POINT,
                vector_entry_point=VECTOR_ENTRY_POINT,
                max_episode_steps=MAX_EPISODE_STEPS,
                kwargs=kwargs,
            )


def register_when_gymnasium_loads() -> None:
    """Register now if gymnasium is loaded, else right after it loads."""
    if "gymnasium" in sys.modules:
        register_gym_envs()
    elif not any(isinstance(finder, _AfterGymnasium) for finder in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())


class _AfterGymnasium(importlib.abc.MetaPathFinder):
    """Finds gymnasium through the other finders and wraps its loader so
    that :func:`register_gym_envs` runs after the module has executed."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisteringLoader(spec.loader)
        return spec


class _RegisteringLoader(importlib.abc.Loader):
    """A loader that delegates to ``loader`` and registers afterwards."""

    def __init__(self, loader) -> None:
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        register_gym_envs()

    def __getattr__(self, name):
        return getattr(self._loader, name)
