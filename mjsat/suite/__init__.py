"""A dm_control task suite for the flexible spacecraft, on either simulator.

```python
from mjsat import suite
env = suite.load("flexsat", "slew")                                   # MuJoCo
env = suite.load("flexsat", "slew", environment_kwargs={"plant": "fe"})  # FE
```

Modelled on ``dm_control.suite``: ``load``, ``ALL_TASKS``, ``BENCHMARKING``,
``TASKS_BY_DOMAIN``.  The domain is :mod:`mjsat.suite.flexsat`; its tasks
and their conventions (action scaling, observations, reward) are documented
in :mod:`mjsat.suite.tasks`.  The
same tasks are Gymnasium environments (:mod:`mjsat.suite.gym_env`, batched
on either plant in :mod:`mjsat.suite.gym_vector`; ids in
:mod:`mjsat.registration`).

Importing this package imports neither dm_control nor MuJoCo: :func:`load`
does, and the Gymnasium environments never do unless a MuJoCo frame is
rendered.  mjsat never sets ``MUJOCO_GL``; to render MuJoCo frames without a
display, set ``MUJOCO_GL=egl`` (or ``osmesa``) before starting Python.
"""

from __future__ import annotations

import inspect

from mjsat.errors import ParameterError, choice_error
from mjsat.suite import tasks

_DOMAINS = (tasks.DOMAIN,)

PLANTS = tasks.PLANTS

#: Every (domain, task) pair.
ALL_TASKS = tuple((tasks.DOMAIN, name) for name in tasks.TASKS)
#: The pairs tagged "benchmarking" (actions in [−1, 1], rewards in [0, 1]):
#: every flexsat task (tests/test_suite.py checks them against ``SUITE``).
BENCHMARKING = ALL_TASKS
#: Domain name → its task names.
TASKS_BY_DOMAIN = {tasks.DOMAIN: tasks.TASKS}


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
    from mjsat.suite import flexsat as domain  # dm_control: only for the suite itself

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
