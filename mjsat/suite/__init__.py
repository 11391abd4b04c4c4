"""A dm_control task suite for the flexible spacecraft, on either simulator.

```python
from mjsat import suite
env = suite.load("flexsat", "slew")                                   # MuJoCo
env = suite.load("flexsat", "slew", environment_kwargs={"plant": "fe"})  # FE
```

Modelled on ``dm_control.suite``: ``load``, ``ALL_TASKS``, ``BENCHMARKING``,
``TASKS_BY_DOMAIN``.  The domain and its conventions (action scaling,
observations, reward) are documented in :mod:`mjsat.suite.flexsat`.  The
same tasks are Gymnasium environments (:mod:`mjsat.suite.gym_env`, batched
on the FE plant in :mod:`mjsat.suite.gym_vector`; ids in
:mod:`mjsat.registration`).
"""

from __future__ import annotations

import ctypes.util
import inspect
import os


def _default_gl_backend() -> None:
    """Without a display, pick an offscreen OpenGL backend for dm_control
    before it is imported (it would try GLFW first and warn), or none: the
    physics needs no renderer.  An explicit MUJOCO_GL always wins."""
    if "MUJOCO_GL" in os.environ or os.environ.get("DISPLAY"):
        return
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            return
    os.environ["MUJOCO_GL"] = "disable"


_default_gl_backend()

from mjsat.errors import ParameterError, choice_error  # noqa: E402  (after the backend choice)
from mjsat.suite import flexsat  # noqa: E402

_DOMAINS = {flexsat.DOMAIN: flexsat}

PLANTS = flexsat.PLANTS


def _get_tasks(tag: str | None) -> tuple[tuple[str, str], ...]:
    result: list[tuple[str, str]] = []
    for name in sorted(_DOMAINS):
        tasks = _DOMAINS[name].SUITE if tag is None else _DOMAINS[name].SUITE.tagged(tag)
        result.extend((name, task) for task in tasks.keys())
    return tuple(result)


#: Every (domain, task) pair.
ALL_TASKS = _get_tasks(None)
#: The pairs tagged "benchmarking" (actions in [−1, 1], rewards in [0, 1]).
BENCHMARKING = _get_tasks("benchmarking")
#: Domain name → its task names.
TASKS_BY_DOMAIN = {name: tuple(module.SUITE.keys()) for name, module in _DOMAINS.items()}


def load(
    domain_name: str,
    task_name: str,
    task_kwargs: dict | None = None,
    environment_kwargs: dict | None = None,
):
    """A ``dm_env`` environment by domain and task name.

    Args:
        domain_name: ``flexsat``.
        task_name: One of ``TASKS_BY_DOMAIN[domain_name]``.
        task_kwargs: Keyword arguments of the task factory: ``time_limit``
            [s], ``random`` (seed, RandomState or Generator), ``params``
            (:class:`~mjsat.params.Params`, the plant's nominal parameters).
        environment_kwargs: ``plant`` (``mujoco``, the default, or ``fe``)
            plus keyword arguments of ``control.Environment``.

    Raises:
        ParameterError: For an unknown domain, task or plant (the message lists
            the valid choices) or bad keyword values.
    """
    if domain_name not in _DOMAINS:
        raise choice_error("domain", domain_name, sorted(_DOMAINS))
    domain = _DOMAINS[domain_name]
    if task_name not in domain.SUITE:
        raise choice_error(f"task of domain {domain_name!r}", task_name, domain.SUITE.keys())
    factory = domain.SUITE[task_name]
    kwargs = dict(task_kwargs or {})
    valid = [name for name in inspect.signature(factory).parameters if name != "environment_kwargs"]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise ParameterError(
            f"unknown task_kwargs {', '.join(map(repr, unknown))} for "
            f"{domain_name}/{task_name}; valid keywords: {', '.join(valid)}"
        )
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    return factory(**kwargs)
