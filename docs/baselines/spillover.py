"""Residual vibration of lqg and mpc against the modes kept: python docs/baselines/spillover.py"""
import json, sys
import numpy as np
from mjsat import experiment, metrics
from mjsat.spec import make_spec
rows = []
for plant in ("fe", "mujoco"):
    for ctrl in ("lqg", "mpc"):
      for k in (1, 2, 3, 6):
        r = experiment.run(make_spec(plant=plant, controller=ctrl, **{"config.modes": k}))
        t = r.trajectory
        n = int(round(30.0 / 0.05))
        tip = t.tip_deflection[-n:]; curv = t.root_curvature[-n:]
        spec = np.abs(np.fft.rfft(tip - tip.mean()))
        freqs = 2 * np.pi * np.fft.rfftfreq(n, 0.05)
        dom = float(freqs[np.argmax(spec)])
        cs = np.abs(np.fft.rfft(curv - curv.mean())); domc = float(freqs[np.argmax(cs)])
        rows.append(dict(plant=plant, controller=ctrl, k=k, cost=r.metrics["cost"], settling=r.metrics["settling_time"],
            tip_rms_tail=r.metrics["tip_rms_tail"], curvature_rms_tail=float(np.sqrt(np.mean(curv**2))),
            tip_dominant_rad_s=dom, curvature_dominant_rad_s=domc))
        print(json.dumps(rows[-1]), flush=True)
