"""MPC's horizon under the saturation scenario: python docs/baselines/mpc_horizon.py"""
import time
from mjsat import experiment
from mjsat.spec import make_spec
for N in (20, 50, 100, 400):
    t0 = time.time()
    r = experiment.run(make_spec(controller="mpc", scenario="saturation", **{"config.horizon": N}))
    m, d = r.metrics, r.diagnostics
    print(N, round(m["cost"], 1), m["settling_time"], d["solves_qp"], round(time.time() - t0, 1))
