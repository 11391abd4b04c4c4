"""LQG (config.modes, config.model_noise) by scenario: python docs/baselines/lqg_modes.py PLANT 1e-4 1,2,3,6 nominal,uncertainty"""
import sys, time
from mjsat import experiment
from mjsat.spec import make_spec
plant=sys.argv[1]; mn=[float(x) for x in sys.argv[2].split(",")]; ks=[int(x) for x in sys.argv[3].split(",")]
scs=sys.argv[4].split(",")
for m in mn:
  for k in ks:
    for sc in scs:
        try:
            r = experiment.run(make_spec(plant=plant, controller="lqg", scenario=sc, **{"config.modes": k, "config.model_noise": m}))
            mt=r.metrics
            print(plant, m, k, sc, round(mt["cost"],1), mt["settling_time"], round(mt["max_torque"],2), "%.2e"%mt["tip_rms_tail"], round(r.diagnostics["controller_step_us"],1), flush=True)
        except Exception as e:
            print(plant,m,k,sc,"ERR",e)
