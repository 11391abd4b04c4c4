"""Constants shared by the test modules."""

from mjsat.params import Params

#: Parameter sets besides the paper's, used where a result must hold generally.
OTHER_PARAMS = [
    Params(EI=60.0, J=150.0, rho=8.0, L=3.0),
    Params(EI=500.0, J=2000.0, rho=35.0, L=7.5),
]
