"""Train PPO (Stable-Baselines3) for the paper's slew on the batched FE env.

    python examples/rl/train_ppo.py --steps 1000000 --seed 0 --out examples/rl

What it takes (each part measured, README "Gymnasium"):

- the scaled ids (``mjsat/FlexSat-TrackScaled-v0`` to train on,
  ``mjsat/FlexSat-SlewScaled-v0`` to evaluate): the suite's dynamics and
  episodes, observations divided by ``tasks.OBSERVATION_SCALE``, the reward
  ``tasks.scaled_rewards`` (−c_k / 10 within the suite's clip, falling on
  beyond it);
- each action held for REPEAT = 10 control steps (a decision every 0.5 s;
  the plant still steps every 0.05 s): with a decision every 0.05 s the
  effect of one action on the return is lost in the noise of the 3000
  others, and no run without it got near the zero-torque return;
- training on ``track`` (references of random size and sign) rather than on
  the slew itself: both learn with held actions, ``track`` ended steadier;
- PPO's HYPERPARAMETERS below (32 envs, γ = 0.99 over decisions, i.e. a
  horizon of about 50 s), ``torch.set_num_threads(1)``.

Writes to ``--out``: ``ppo_slew.zip`` (the policy), ``learning_curve.csv``
(control steps, wall time [s], the deterministic policy's suite return and
paper cost on the FE slew) and ``learning_curve.png``, and prints one JSON
object: the final policy's suite return and paper cost on both plants (FE,
and MuJoCo: a sim-to-sim transfer check) beside the README's baselines.
``--steps`` counts control steps of the plant (rounded down to whole
rollouts).  Returns are the suite's (``-v0``'s) returns, recomputed from
``info["cost"]``, of the real slew episode with the policy's action held for
10 steps.  Needs the ``rl`` extra (stable-baselines3, torch) and matplotlib.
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
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: E402

import mjsat  # noqa: E402, F401  (registers the ids)
from mjsat.suite.sb3 import make_sb3_vec_env  # noqa: E402
from mjsat.suite.tasks import rewards_from_costs  # noqa: E402

#: The id evaluated on (the paper's slew, scaled).
ENV_ID = "mjsat/FlexSat-SlewScaled-v0"
#: The README's returns of the study's controllers on the slew (3000 steps).
BASELINES = {"deepc": 2967.4, "lyapunov": 2945.0, "pd": 2954.2, "zero torque": 2250.0}
#: PPO's settings (SB3 names); everything else is SB3's default.
HYPERPARAMETERS = {
    "n_steps": 75,
    "batch_size": 600,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0},
}
N_ENVS = 32
#: Control steps each action is held for: the policy decides every 0.5 s.
REPEAT = 10
#: The id trained on: track (random references of either sign), so that the
#: policy must act on the error rather than learn one open-loop push.
TRAIN_ID = "mjsat/FlexSat-TrackScaled-v0"


class Repeat(VecEnvWrapper):
    """Each action held for ``k`` control steps (the policy decides every
    k · 0.05 s); the reward is the sum over them.  A row whose episode ends
    within the k steps reports that step's terminal observation and info and
    stops summing; the batched env restarts it at once (same-step
    autoreset), so its next episode begins with up to k − 1 steps of the held
    action: a training-time detail only (the evaluation below runs the real
    episode).  Every truncation (3000 steps) falls on a multiple of k."""

    def __init__(self, venv, k: int) -> None:
        super().__init__(venv)
        self.k = k

    def reset(self):
        return self.venv.reset()

    def step_async(self, actions) -> None:
        self._actions = actions

    def step_wait(self):
        total = np.zeros(self.num_envs, dtype=np.float32)
        ended = np.zeros(self.num_envs, dtype=bool)
        final: list = [None] * self.num_envs
        for _ in range(self.k):
            obs, rewards, dones, infos = self.venv.step(self._actions)
            total += np.where(ended, 0.0, rewards).astype(np.float32)
            for i in np.flatnonzero(dones & ~ended):
                final[i] = infos[i]
            ended |= dones
        infos = [f if f is not None else info for f, info in zip(final, infos, strict=True)]
        return obs, total, ended, infos


def evaluate(model, backend: str, k: int = 1) -> dict:
    """The deterministic policy's episode on ``backend`` (its action held for
    ``k`` steps): the suite's return (Σ of -v0 rewards), the paper's cost
    (Σ c_k) and the steps."""
    env = gymnasium.make(ENV_ID, backend=backend)
    obs, _ = env.reset(seed=0)
    costs = []
    done = False
    steps = 0
    while not done:
        if steps % k == 0:
            action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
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

    def __init__(self, every: int, start: float, k: int) -> None:
        super().__init__()
        self.every, self.start, self.rows, self._next, self.k = every, start, [], 0, k

    def _on_step(self) -> bool:
        steps = self.num_timesteps * self.k  # control steps of the plant
        if steps >= self._next:
            self._next += self.every
            result = evaluate(self.model, "fe", self.k)
            self.rows.append((steps, time.time() - self.start, result["return"], result["cost"]))
            print(f"{self.rows[-1]}", file=sys.stderr, flush=True)
        return True


def plot(rows, path: str, title: str) -> None:
    """The learning curve (suite return of the FE slew against control
    steps) with the baselines: all of it, and the last stretch magnified."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, _, returns, _ = zip(*rows, strict=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, low in zip(axes, (min(min(returns), 2250.0) - 50, 2900.0), strict=True):
        ax.plot(steps, returns, "o-", ms=3, label="PPO, deterministic policy (FE slew)")
        for j, (name, value) in enumerate(BASELINES.items()):
            if value >= low:
                ax.axhline(value, ls="--", lw=0.8, color=f"C{j + 1}", label=f"{name} {value}")
        ax.set_ylim(low, 2975 if low >= 2900 else 3000)
        ax.set_xlabel("control steps of the plant (FE)")
        ax.set_ylabel("suite return over 3000 steps")
        ax.legend(loc="lower right", fontsize=7)
    axes[1].set_title("the same, magnified", fontsize=8)
    fig.suptitle(title, fontsize=8, wrap=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=50_000)
    parser.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--train-id", default=TRAIN_ID, help="the id trained on")
    parser.add_argument(
        "--repeat", type=int, default=REPEAT, help="hold each action for this many control steps"
    )
    parser.add_argument("--n-envs", type=int, default=N_ENVS)
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a PPO setting of HYPERPARAMETERS (JSON), e.g. --set gamma=0.999",
    )
    args = parser.parse_args(argv)
    for item in args.set:
        name, _, value = item.partition("=")
        if name not in HYPERPARAMETERS and name not in HYPERPARAMETERS["policy_kwargs"]:
            parser.error(f"--set {item!r}: NAME must be one of {sorted(HYPERPARAMETERS)}")
        target = HYPERPARAMETERS if name in HYPERPARAMETERS else HYPERPARAMETERS["policy_kwargs"]
        target[name] = json.loads(value)
    torch.set_num_threads(1)
    start = time.time()
    env = make_sb3_vec_env(args.train_id, n_envs=args.n_envs, seed=args.seed)
    if args.repeat > 1:
        env = Repeat(env, args.repeat)
    model = PPO("MlpPolicy", env, seed=args.seed, verbose=0, **HYPERPARAMETERS)
    curve = Curve(args.eval_every, start, args.repeat)
    # --steps counts control steps of the plant (the learner sees one per decision),
    # rounded down to whole rollouts, so that no more than --steps are taken.
    rollout = args.n_envs * HYPERPARAMETERS["n_steps"]
    model.learn(args.steps // args.repeat // rollout * rollout, callback=curve)
    wall = time.time() - start
    result = {
        "env_id": ENV_ID,
        "train_id": args.train_id,
        "steps": model.num_timesteps * args.repeat,
        "decisions": model.num_timesteps,
        "repeat": args.repeat,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "wall_time_s": round(wall, 1),
        "hyperparameters": HYPERPARAMETERS,
        "fe": evaluate(model, "fe", args.repeat),
        "mujoco": evaluate(model, "mujoco", args.repeat),
        "baselines": BASELINES,
    }
    curve.rows.append((result["steps"], wall, result["fe"]["return"], result["fe"]["cost"]))
    os.makedirs(args.out, exist_ok=True)
    model.save(os.path.join(args.out, "ppo_slew.zip"))
    with open(os.path.join(args.out, "learning_curve.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["steps", "wall_time_s", "fe_return", "fe_cost"])
        writer.writerows(curve.rows)
    title = (
        f"PPO trained on {args.train_id} (FE, {args.n_envs} envs, action held "
        f"{args.repeat} steps), seed {args.seed}: {result['steps']} control steps in "
        f"{wall / 60:.1f} min wall time (1 torch thread)\nevaluated on {ENV_ID}, "
        f"final return {result['fe']['return']:.2f} (FE), {result['mujoco']['return']:.2f} (MuJoCo)"
    )
    plot(curve.rows, os.path.join(args.out, "learning_curve.png"), title)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
