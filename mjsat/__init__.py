"""mjsat: a physics benchmark for a flexible spacecraft.

A rigid hub with a flexible Euler-Bernoulli appendage, turned by a hub torque,
simulated by a finite-element model and by MuJoCo, and controlled by the
controllers of Wang et al., "Data-Enabled Predictive Control for Flexible
Spacecraft" (PD, a Lyapunov boundary law, DeePC with SVD reduction).
"""

from importlib.metadata import PackageNotFoundError, version

from mjsat.errors import DataError, MjsatError, ParameterError, SimulationError
from mjsat.params import Params
from mjsat.registration import register_when_gymnasium_loads

register_when_gymnasium_loads()

try:
    # pyproject.toml's version is the only one written down; installs carry it.
    __version__ = version("mjsat")
except PackageNotFoundError:  # a checkout on sys.path that was never installed
    __version__ = "0+unknown"

__all__ = ["DataError", "MjsatError", "ParameterError", "Params", "SimulationError", "__version__"]
