"""mjsat: a physics benchmark for a flexible spacecraft.

A rigid hub with a flexible Euler-Bernoulli appendage, turned by a hub torque,
simulated by a finite-element model and by MuJoCo, and controlled by the
controllers of Wang et al., "Data-Enabled Predictive Control for Flexible
Spacecraft" (PD, a Lyapunov boundary law, DeePC with SVD reduction).
"""

from mjsat.errors import DataError, MjsatError, ParameterError, SimulationError
from mjsat.params import Params
from mjsat.registration import register_when_gymnasium_loads

register_when_gymnasium_loads()

__version__ = "0.1.0"

__all__ = ["DataError", "MjsatError", "ParameterError", "Params", "SimulationError",
           "__version__"]
