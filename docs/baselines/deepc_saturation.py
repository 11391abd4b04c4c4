"""DeePC on the stiffest plant of studies/baselines_saturation.toml whose DeePC run never
settles, with smaller regularization or a longer horizon: python docs/baselines/deepc_saturation.py"""
from mjsat import experiment
from mjsat.spec import make_spec
p = dict(EI=214.81261575412813, J=257.3497377644425, rho=36.60582669176463)
base = make_spec(controller="deepc", scenario="saturation", **p)
for extra in ({}, {"config.lambda_g": 100.0}, {"config.lambda_g": 10.0}, {"config.lambda_g": 1.0},
              {"config.lambda_y": 3e7}, {"config.horizon": 40}, {"scenario": "nominal"}):
    r = experiment.run(make_spec(base, **extra))
    m, d = r.metrics, r.diagnostics
    print(extra, round(m["cost"]), m["settling_time"], round(m["overshoot"], 3), d["sample_period"])
