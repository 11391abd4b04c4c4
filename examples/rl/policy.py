"""The PPO policy of this folder (``ppo_slew.zip``) for ``mjsat run`` and ``mjsat sweep``.

A Gymnasium policy runs as an mjsat controller through ``mjsat.suite.gym_policy``: with this
folder on ``PYTHONPATH`` (and the ``rl`` extra installed),

    PYTHONPATH=examples/rl mjsat run --spec examples/rl/ppo_controller.json --plant fe

The spec names ``policy:POLICY`` and the two things the policy was trained with: scaled
observations (the ``*Scaled-v0`` ids) and each action held for 10 control periods.
``__version__`` is the hash of the trained weights: a run's key holds it
(``mjsat.plugins.version_of``), so a retrained policy never shares results with this one.
"""

from __future__ import annotations

import hashlib
import os

import torch
from stable_baselines3 import PPO

torch.set_num_threads(1)  # a 64×64 MLP: more threads only contend
WEIGHTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "ppo_slew.zip")
with open(WEIGHTS, "rb") as _file:
    __version__ = "sha256:" + hashlib.sha256(_file.read()).hexdigest()[:16]
#: The trained policy (observation -> action), loaded on the CPU.
POLICY = PPO.load(WEIGHTS, device="cpu")
