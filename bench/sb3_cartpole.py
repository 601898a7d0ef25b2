"""Training throughput on CartPole-v1, navrl against Stable-Baselines3, side by side.

    python3 bench/sb3_cartpole.py [--steps N] [--seed S] [--repeats R] [--skip-navrl] [--skip-sb3]

Needs a venv with `pip install stable-baselines3==2.9.2 gymnasium==1.4.0 torch` (PyTorch
CPU; /work/venv-bench on the project machine) and cargo. Both sides run SB3's default
hyperparameters for a run of N steps (`PPO("MlpPolicy")` / `DQN("MlpPolicy")` with nothing
changed) and SB3's default MlpPolicy, one environment, one thread
(`torch.set_num_threads(1)`; navrl is single-threaded):

- PPO: 2048-step rollouts, 10 epochs of batch 64, γ 0.99, λ 0.95, clip 0.2, lr 3e-4,
  separate 64-64 tanh actor and critic, orthogonal init, Adam ε 1e-5, gradient norm 0.5.
- DQN: plain DQN (max over the target network), 64-64 ReLU, lr 1e-4, batch 32, buffer 1e6,
  an update every 4 steps after 100 warm-up steps, ε 1 → 0.05 over 10 % of N
  (`exploration_fraction`), the target copied every 10,000 environment steps, gradient
  norm 10. navrl's side is `DqnConfig::sb3(N)`.

The script prints what each side ran: SB3's hyperparameters read back from the model, and
navrl's config as the example serialised it. navrl's side runs
`cargo run --release -p navrl-agents --example cartpole -- ALGO SEED --steps N --sb3-defaults`
and reads the JSON line it prints (its evaluation episodes are excluded from its timing;
SB3 runs no evaluation). Throughput is environment steps per second over the whole training
run, learning included, as wall time and as CPU time of the process (SB3:
`time.process_time`, all threads) or thread (navrl: /proc/thread-self/schedstat), which does
not count time the scheduler gave to other jobs. Each measurement is repeated R times,
alternating the two libraries, and the best rate of each is kept. Prints the load average
before and after, and a Markdown table.
"""

import argparse
import json
import os
import subprocess
import sys
import time


def sb3_run(algo, steps, seed):
    import gymnasium as gym
    import stable_baselines3
    import torch
    from stable_baselines3 import DQN, PPO

    torch.set_num_threads(1)
    env = gym.make("CartPole-v1")
    cls = PPO if algo == "ppo" else DQN
    model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    keys = {
        "ppo": ["learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
                "ent_coef", "vf_coef", "max_grad_norm", "normalize_advantage", "target_kl"],
        "dqn": ["learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma",
                "train_freq", "gradient_steps", "target_update_interval", "exploration_fraction",
                "exploration_initial_eps", "exploration_final_eps", "max_grad_norm"],
    }[algo]
    ran = {k: getattr(model, k) for k in keys}
    if algo == "ppo":
        ran["clip_range"] = model.clip_range(1.0)
        ran["net"] = str(model.policy.mlp_extractor).replace("\n", " ")
        ran["adam_eps"] = model.policy.optimizer.defaults["eps"]
    else:
        ran["train_freq"] = str(model.train_freq)
        ran["net"] = str(model.q_net.q_net).replace("\n", " ")
        ran["target"] = "max over the target network (plain DQN)"
    ran["versions"] = f"SB3 {stable_baselines3.__version__}, torch {torch.__version__}, gymnasium {gym.__version__}"
    return model.num_timesteps / dt, model.num_timesteps / dc, ran


def navrl_run(algo, steps, seed, root):
    cmd = [
        "cargo", "run", "--release", "-q", "-p", "navrl-agents", "--example", "cartpole",
        "--", algo, str(seed), "--steps", str(steps), "--sb3-defaults",
    ]
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True).stdout
    last = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    return last["steps_per_s"], last.get("cpu_steps_per_s"), last["config"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20_480)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--skip-navrl", action="store_true")
    p.add_argument("--skip-sb3", action="store_true")
    a = p.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    print(f"load average before: {os.getloadavg()}", file=sys.stderr)
    rows = []
    for algo in ("ppo", "dqn"):
        sb3s, navs, sb3_ran, nav_ran = [], [], None, None
        for _ in range(a.repeats):
            if not a.skip_sb3:
                wall, cpu, sb3_ran = sb3_run(algo, a.steps, a.seed)
                sb3s.append((wall, cpu))
            if not a.skip_navrl:
                wall, cpu, nav_ran = navrl_run(algo, a.steps, a.seed, root)
                navs.append((wall, cpu))
        best = lambda v, i: max((x[i] for x in v if x[i]), default=None)
        row = (algo, best(sb3s, 0), best(navs, 0), best(sb3s, 1), best(navs, 1))
        rows.append(row)
        print(f"{algo}: SB3 ran {json.dumps(sb3_ran, default=str)}", file=sys.stderr)
        print(f"{algo}: navrl ran {json.dumps(nav_ran)}", file=sys.stderr)
        print(f"{algo}: SB3 wall/CPU {sb3s}, navrl wall/CPU {navs} steps/s", file=sys.stderr)
    print(f"load average after: {os.getloadavg()}", file=sys.stderr)
    fmt = lambda v: f"{v:,.0f}" if v else "–"
    ratio = lambda n, s: f"{n / s:.1f}×" if n and s else "–"
    print(f"| algorithm ({a.steps} steps, seed {a.seed}, best of {a.repeats}) | SB3 steps/s wall | navrl steps/s wall | ratio | SB3 steps per CPU-s | navrl steps per CPU-s | CPU ratio |")
    print("|---|---|---|---|---|---|---|")
    for algo, sw, nw, sc, nc in rows:
        name = "PPO" if algo == "ppo" else "DQN (plain, SB3 schedules)"
        print(f"| {name} | {fmt(sw)} | {fmt(nw)} | {ratio(nw, sw)} | {fmt(sc)} | {fmt(nc)} | {ratio(nc, sc)} |")


if __name__ == "__main__":
    main()
