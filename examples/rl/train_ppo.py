"""Train PPO (Stable-Baselines3) on ``mjsat/FlexSat-SlewScaled-v0`` over the batched FE env.

    python examples/rl/train_ppo.py --steps 1000000 --seed 0 --out examples/rl

Writes to ``--out``: ``ppo_slew.zip`` (the policy), ``learning_curve.csv``
(steps, wall time [s], the deterministic policy's suite return and paper cost
on the FE plant) and ``learning_curve.png``, and prints one JSON object: the
final policy's suite return and paper cost on both plants (FE, and MuJoCo: a
sim-to-sim transfer check) beside the README's baselines.  Needs the ``rl``
extra (stable-baselines3, torch) and matplotlib.

The task is the paper's slew (``-v0``'s dynamics, episodes and termination);
scaled only scales its observations (by ``tasks.OBSERVATION_SCALE``) and its
reward (``tasks.REWARD_GAIN`` · (r − 1)); the returns reported here are the
suite's (``-v0``'s) returns, recomputed from ``info["cost"]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # the plant's matrices are small

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

import mjsat  # noqa: E402, F401  (registers the ids)
from mjsat.suite.sb3 import make_sb3_vec_env  # noqa: E402
from mjsat.suite.tasks import rewards_from_costs  # noqa: E402

ENV_ID = "mjsat/FlexSat-SlewScaled-v0"
#: The README's returns of the study's controllers on the slew (3000 steps).
BASELINES = {"deepc": 2967.4, "lyapunov": 2945.0, "pd": 2954.2, "zero torque": 2250.0}
#: PPO's settings (SB3 names); everything else is SB3's default.
HYPERPARAMETERS = {
    "n_steps": 512,
    "batch_size": 512,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.995,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0},
}
#: SAC's settings, for --algo sac.
SAC_HYPERPARAMETERS = {
    "learning_starts": 10_000,
    "batch_size": 256,
    "gamma": 0.995,
    "train_freq": 1,
    "gradient_steps": 2,
    "policy_kwargs": {"net_arch": [256, 256]},
}
N_ENVS = 32


def evaluate(model, backend: str) -> dict:
    """The deterministic policy's episode on ``backend``: the suite's
    return (Σ of -v0 rewards), the paper's cost (Σ c_k) and the steps."""
    env = gymnasium.make(ENV_ID, backend=backend)
    obs, _ = env.reset(seed=0)
    costs = []
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        costs.append(info["cost"])
        done = terminated or truncated
    env.close()
    costs = np.array(costs)
    return {
        "return": float(np.sum(rewards_from_costs(costs))),
        "cost": float(costs.sum()),
        "steps": len(costs),
        "terminated": bool(terminated),
    }


class Curve(BaseCallback):
    """Evaluates the deterministic policy on FE every ``every`` steps."""

    def __init__(self, every: int, start: float) -> None:
        super().__init__()
        self.every, self.start, self.rows, self._next = every, start, [], 0

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            result = evaluate(self.model, "fe")
            self.rows.append(
                (self.num_timesteps, time.time() - self.start, result["return"], result["cost"])
            )
            print(f"{self.rows[-1]}", file=sys.stderr, flush=True)
        return True


def plot(rows, path: str, title: str) -> None:
    """The learning curve (suite return on FE against steps) with the baselines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, _, returns, _ = zip(*rows, strict=True)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(steps, returns, "o-", ms=3, label="PPO, deterministic policy (FE)")
    for name, value in BASELINES.items():
        ax.axhline(value, ls="--", lw=0.8, color="grey")
        ax.annotate(f"{name} {value}", (steps[-1], value), fontsize=7, ha="right", va="bottom")
    ax.set_ylim(max(min(returns) - 50, 0), 3000)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("suite return over 3000 steps")
    ax.set_title(title, fontsize=8)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=50_000)
    parser.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    parser.add_argument("--n-envs", type=int, default=N_ENVS)
    parser.add_argument(
        "--normalize-reward", action="store_true", help="SB3's VecNormalize on the reward only"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a PPO setting of HYPERPARAMETERS (JSON), e.g. --set gamma=0.999",
    )
    args = parser.parse_args(argv)
    global HYPERPARAMETERS
    if args.algo == "sac":
        HYPERPARAMETERS = SAC_HYPERPARAMETERS
    for item in args.set:
        name, _, value = item.partition("=")
        if name not in HYPERPARAMETERS and name not in HYPERPARAMETERS["policy_kwargs"]:
            parser.error(f"--set {item!r}: NAME must be one of {sorted(HYPERPARAMETERS)}")
        target = HYPERPARAMETERS if name in HYPERPARAMETERS else HYPERPARAMETERS["policy_kwargs"]
        target[name] = json.loads(value)
    torch.set_num_threads(1)
    start = time.time()
    env = make_sb3_vec_env(ENV_ID, n_envs=args.n_envs, seed=args.seed)
    if args.normalize_reward:
        env = VecNormalize(env, norm_obs=False, norm_reward=True, gamma=HYPERPARAMETERS["gamma"])
    algo = {"ppo": PPO, "sac": SAC}[args.algo]
    model = algo("MlpPolicy", env, seed=args.seed, verbose=0, **HYPERPARAMETERS)
    curve = Curve(args.eval_every, start)
    model.learn(args.steps, callback=curve)
    wall = time.time() - start
    result = {
        "env_id": ENV_ID,
        "steps": model.num_timesteps,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "algo": args.algo,
        "normalize_reward": args.normalize_reward,
        "wall_time_s": round(wall, 1),
        "hyperparameters": HYPERPARAMETERS,
        "fe": evaluate(model, "fe"),
        "mujoco": evaluate(model, "mujoco"),
        "baselines": BASELINES,
    }
    curve.rows.append((model.num_timesteps, wall, result["fe"]["return"], result["fe"]["cost"]))
    os.makedirs(args.out, exist_ok=True)
    model.save(os.path.join(args.out, "ppo_slew.zip"))
    with open(os.path.join(args.out, "learning_curve.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["steps", "wall_time_s", "fe_return", "fe_cost"])
        writer.writerows(curve.rows)
    title = (
        f"{args.algo.upper()} on {ENV_ID} (FE, {args.n_envs} envs), seed {args.seed}: "
        f"{model.num_timesteps} steps in {wall / 60:.1f} min (1 torch thread)"
    )
    plot(curve.rows, os.path.join(args.out, "learning_curve.png"), title)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
