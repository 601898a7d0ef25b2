"""Training throughput on CartPole-v1, navrl against Stable-Baselines3, side by side.

    python3 bench/sb3_cartpole.py [--steps N] [--seed S] [--repeats R] [--skip-navrl] [--skip-sb3]

Needs `pip install stable-baselines3 gymnasium` (PyTorch CPU) and cargo. Both sides use SB3's
default hyperparameters and default MlpPolicy (PPO: 2048-step rollouts, 10 epochs of batch
64, separate 64-64 tanh actor and critic; DQN: 64-64 ReLU, batch 32, an update every 4
steps after 100 warm-up steps), one environment, one thread (`torch.set_num_threads(1)`;
navrl is single-threaded). Throughput is environment steps per second over the whole
training run, learning included. navrl's side runs
`cargo run --release -p navrl-agents --example cartpole -- ALGO SEED --steps N --sb3-defaults`
and reads the JSON line it prints (its evaluation episodes are excluded from its timing;
SB3 runs no evaluation). Each measurement is repeated R times, alternating the two libraries,
and the best rate of each is kept (the machine is shared; the best run is the least
disturbed one). Prints a Markdown table.
"""

import argparse
import json
import os
import subprocess
import sys
import time


def sb3_rate(algo, steps, seed):
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN, PPO

    torch.set_num_threads(1)
    env = gym.make("CartPole-v1")
    cls = PPO if algo == "ppo" else DQN
    model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    dt = time.perf_counter() - t0
    return model.num_timesteps / dt


def navrl_rate(algo, steps, seed, root):
    cmd = [
        "cargo", "run", "--release", "-q", "-p", "navrl-agents", "--example", "cartpole",
        "--", algo, str(seed), "--steps", str(steps), "--sb3-defaults",
    ]
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True).stdout
    last = [line for line in out.splitlines() if line.startswith("{")][-1]
    return json.loads(last)["steps_per_s"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20_480)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--skip-navrl", action="store_true")
    p.add_argument("--skip-sb3", action="store_true")
    a = p.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    rows = []
    for algo in ("ppo", "dqn"):
        sb3s, navs = [], []
        for _ in range(a.repeats):
            if not a.skip_sb3:
                sb3s.append(sb3_rate(algo, a.steps, a.seed))
            if not a.skip_navrl:
                navs.append(navrl_rate(algo, a.steps, a.seed, root))
        sb3 = max(sb3s) if sb3s else None
        nav = max(navs) if navs else None
        rows.append((algo, sb3, nav))
        print(f"{algo}: SB3 {sb3 and round(sb3)} steps/s, navrl {nav and round(nav)} steps/s", file=sys.stderr)
    print(f"| algorithm ({a.steps} steps, seed {a.seed}, best of {a.repeats}) | SB3 steps/s | navrl steps/s | ratio |")
    print("|---|---|---|---|")
    for algo, sb3, nav in rows:
        ratio = f"{nav / sb3:.1f}×" if sb3 and nav else "–"
        fmt = lambda v: f"{v:,.0f}" if v else "–"
        print(f"| {algo.upper()} | {fmt(sb3)} | {fmt(nav)} | {ratio} |")


if __name__ == "__main__":
    main()
