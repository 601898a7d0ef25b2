"""Stable-Baselines3 PPO on navrl/Sapientino-v0, one colour ("beep red"), through the
Gymnasium API; then its greedy policy on 100 episodes.

    pip install ./python stable-baselines3
    python python/examples/sb3_sapientino.py [--steps 30000] [--seed 0]

The environment is navrl's report-map1 with the grid command set (up, down, left, right,
beep, no-op) and the goal <!red*; red>end, paid 1.0 on acceptance; episodes last at most 50
steps. navrl.wrappers.FlattenAutomata gives SB3's MlpPolicy one Box (the features and a
one-hot automaton state). Prints steps, wall time and the greedy success rate.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import navrl

ENV_KWARGS = {"map": "report-map1", "commands": "grid", "goals": [{"formula": "<!red*; red>end", "reward": 1.0}], "max_steps": 50}


def make_env():
    return navrl.wrappers.FlattenAutomata(gymnasium.make("navrl/Sapientino-v0", **ENV_KWARGS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()

    venv = make_vec_env(make_env, n_envs=4, seed=args.seed)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, ent_coef=0.01, seed=args.seed, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - start

    env = make_env()
    successes, lengths = 0, []
    for ep in range(args.episodes):
        obs, info = env.reset(seed=10_000 + ep)
        for t in range(1, ENV_KWARGS["max_steps"] + 1):
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(int(action))
            if terminated or truncated:
                break
        successes += bool(info.get("success"))
        lengths.append(t)
    rate = successes / args.episodes
    print(f"trained {model.num_timesteps} steps in {train_s:.1f} s; greedy success {100 * rate:.0f} % "
          f"on {args.episodes} episodes (mean length {sum(lengths) / len(lengths):.1f})")
    if rate < 0.9:
        raise SystemExit("greedy success below 90 %")


if __name__ == "__main__":
    main()
