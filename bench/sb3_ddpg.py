"""DDPG and TD3 update speed, SB3 against navrl's `ddpg_speed` example, side by side.

    python3 bench/sb3_ddpg.py [--steps N] [--hidden H ...] [--batch B ...] [--repeats R]
                              [--skip-navrl] [--skip-sb3]

Defaults: 300 timed steps, networks [400, 300] (SB3's default `net_arch` for DDPG and TD3),
batch sizes 256 (SB3's default) and 128, 2 repeats. Needs a venv with
`pip install stable-baselines3==2.9.2 gymnasium==1.4.0 torch` (/work/venv-bench on the
project machine) and cargo.

Both sides run the same networks on Pendulum-v1, one thread (`torch.set_num_threads(1)`):
an actor `obs → H… → 1` (tanh output) and critic(s) `[obs | action] → H… → 1` with the
action joined at the critic's **input** (SB3's `ContinuousCritic`; navrl's
`critic_join_layer = 0`, passed as `--join 0`), ReLU, the given batch size, one gradient
step per environment step after 200 warm-up steps (SB3: `learning_starts=200`, its defaults
`train_freq=1`, `gradient_steps=1`, buffer 1e6, lr 1e-3, τ 0.005; TD3 `policy_delay` 2,
target noise 0.2 clipped at 0.5; navrl: `DdpgConfig::ddpg()` / `td3()` with those widths,
batch and join; the learning rates and τ do not change the cost).

For each batch size the script alternates SB3 (DDPG, then TD3) and one run of
`cargo run --release -p navrl-agents --example ddpg_speed -- pendulum N H… --batch B --join 0`,
R times, and keeps each side's fastest run. Reported per side: milliseconds per environment
step (acting + stepping + one update) as wall time and as CPU time (SB3:
`time.process_time`, all threads; navrl: its thread's CPU time), SB3's `policy.train` time per
update alone, and FLOPs per update, counted for both sides from the layer shapes (SB3's from
its torch modules) with the same rule: forward 2·B·MACs, backward twice that; a critic update
is target actor + target critic(s) forward and each critic forward + backward; an actor
update (every `policy_delay`) is actor forward + critic forward/backward + actor backward.
Prints the load average before and after, and a Markdown table.
"""

import argparse
import json
import os
import subprocess
import sys
import time


def linear_macs(seq):
    import torch

    return sum(m.in_features * m.out_features for m in seq.modules() if isinstance(m, torch.nn.Linear))


def flops_per_update(aa, ca, batch, n_critics, policy_delay):
    critic = 2 * batch * (aa + n_critics * ca) + n_critics * 2 * batch * ca * 3
    actor = 2 * batch * (aa * 3 + ca * 3)
    return critic + actor / policy_delay


def sb3_run(name, hidden, batch, steps):
    import gymnasium as gym
    import torch
    from stable_baselines3 import DDPG, TD3

    torch.set_num_threads(1)
    cls = DDPG if name == "DDPG" else TD3
    env = gym.make("Pendulum-v1")
    model = cls(
        "MlpPolicy",
        env,
        learning_starts=200,
        batch_size=batch,
        policy_kwargs=dict(net_arch=dict(pi=list(hidden), qf=list(hidden))),
        seed=0,
        device="cpu",
        verbose=0,
    )
    model.learn(total_timesteps=201)  # warm-up: fill past learning_starts
    train_wall, train_cpu = [], []
    orig = model.train

    def timed_train(*a, **k):
        t, c = time.perf_counter(), time.process_time()
        orig(*a, **k)
        train_wall.append(time.perf_counter() - t)
        train_cpu.append(time.process_time() - c)

    model.train = timed_train
    t, c = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    aa = linear_macs(model.actor.mu)
    ca = linear_macs(model.critic.q_networks[0])
    n_critics = len(model.critic.q_networks)
    critic_in = model.critic.q_networks[0][0].in_features
    return {
        "ms_per_step": 1e3 * wall / steps,
        "cpu_ms_per_step": 1e3 * cpu / steps,
        "train_ms": 1e3 * sum(train_wall) / len(train_wall),
        "train_cpu_ms": 1e3 * sum(train_cpu) / len(train_cpu),
        "gflop_per_update": flops_per_update(aa, ca, batch, n_critics, model.policy_delay) / 1e9,
        "ran": f"{name} actor {model.actor.mu} critic x{n_critics} (first layer reads {critic_in} = obs + action) "
        f"batch {model.batch_size} learning_starts {model.learning_starts} train_freq {model.train_freq} "
        f"gradient_steps {model.gradient_steps} policy_delay {model.policy_delay} "
        f"target_policy_noise {model.target_policy_noise} (torch {torch.__version__})".replace("\n", " "),
    }


def navrl_run(hidden, batch, steps, root):
    cmd = [
        "cargo", "run", "--release", "-q", "-p", "navrl-agents", "--example", "ddpg_speed",
        "--", "pendulum", str(steps), *map(str, hidden), "--batch", str(batch), "--join", "0",
    ]
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        if not line.startswith("{"):
            print(f"navrl: {line}", file=sys.stderr)
    return {j["agent"]: j for j in map(json.loads, (l for l in out.splitlines() if l.startswith("{")))}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--hidden", type=int, nargs="+", default=[400, 300])
    p.add_argument("--batch", type=int, nargs="+", default=[256, 128])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--skip-navrl", action="store_true")
    p.add_argument("--skip-sb3", action="store_true")
    a = p.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    print(f"load average before: {os.getloadavg()}", file=sys.stderr)
    rows = []
    for batch in a.batch:
        sb3 = {"DDPG": [], "TD3": []}
        nav = {"DDPG": [], "TD3": []}
        for _ in range(a.repeats):
            if not a.skip_sb3:
                for name in sb3:
                    r = sb3_run(name, a.hidden, batch, a.steps)
                    print(f"SB3 {r['ran']}", file=sys.stderr)
                    sb3[name].append(r)
            if not a.skip_navrl:
                for name, r in navrl_run(a.hidden, batch, a.steps, root).items():
                    nav[name].append(r)
        for name in ("DDPG", "TD3"):
            best = lambda v: min(v, key=lambda r: r["cpu_ms_per_step"] or r["ms_per_step"]) if v else None
            rows.append((name, batch, best(sb3[name]), best(nav[name])))
    print(f"load average after: {os.getloadavg()}", file=sys.stderr)
    f = lambda r, k: f"{r[k]:.2f}" if r and r.get(k) is not None else "–"
    g = lambda r: f"{r['gflop_per_update']:.4f}" if r else "–"
    ratio = lambda s, n, k: f"{s[k] / n[k]:.2f}×" if s and n and s.get(k) and n.get(k) else "–"
    print(f"| agent {a.hidden}, action at the critic's input | batch | SB3 ms/step wall | navrl ms/step wall | SB3 CPU ms/step | navrl CPU ms/step | navrl ÷ SB3 speed (CPU) | SB3 `train` ms/update | GFLOP/update SB3 | GFLOP/update navrl |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, batch, s, n in rows:
        print(f"| {name} | {batch} | {f(s, 'ms_per_step')} | {f(n, 'ms_per_step')} | {f(s, 'cpu_ms_per_step')} | {f(n, 'cpu_ms_per_step')} | {ratio(s, n, 'cpu_ms_per_step')} | {f(s, 'train_ms')} | {g(s)} | {g(n)} |")


if __name__ == "__main__":
    main()
