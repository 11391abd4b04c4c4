"""mjsat: a physics benchmark for a flexible spacecraft.

A rigid hub with a flexible Euler-Bernoulli appendage, turned by a hub torque,
simulated by a finite-element model and by MuJoCo, and controlled by the
controllers of Wang et al., "Data-Enabled Predictive Control for Flexible
Spacecraft" (PD, a Lyapunov boundary law, DeePC with SVD reduction).
"""

import sys


def _exit_on_early_interrupt() -> None:
    """Ctrl-C while the ``mjsat`` command loads: exit 130 with one line, as
    mjsat.cli.main reports it once it runs (and installs its own handler)."""
    import os
    import signal

    def interrupted(signum, frame):  # pragma: no cover - timing-dependent
        os.write(2, b"mjsat: interrupted\n")
        os._exit(130)

    signal.signal(signal.SIGINT, interrupted)


def _is_the_command() -> bool:
    """Whether this process is the ``mjsat`` command starting: ``python -m mjsat`` (argv[0]
    is "-m" while the package loads) or the console script run as __main__ (not a spawned
    worker, which is given the parent's argv), never ``import mjsat`` in a program."""
    argv0 = (getattr(sys, "argv", None) or [""])[0]
    if argv0 == "-m":
        return True
    main = sys.modules.get("__main__")
    return (
        argv0.rsplit("/", 1)[-1] in ("mjsat", "mjsat.exe")
        and getattr(main, "__file__", None) == argv0
    )


if _is_the_command():
    _exit_on_early_interrupt()

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

from mjsat.errors import DataError, MjsatError, ParameterError, SimulationError  # noqa: E402
from mjsat.params import Params  # noqa: E402
from mjsat.registration import register_when_gymnasium_loads  # noqa: E402

register_when_gymnasium_loads()

try:
    # pyproject.toml's version is the only one written down; installs carry it.
    __version__ = version("mjsat")
except PackageNotFoundError:  # a checkout on sys.path that was never installed
    __version__ = "0+unknown"

__all__ = ["DataError", "MjsatError", "ParameterError", "Params", "SimulationError", "__version__"]
