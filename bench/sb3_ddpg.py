"""SB3 DDPG training speed, for comparison with navrl's `ddpg_speed` example.

Usage: python3 bench/sb3_ddpg.py [STEPS] [HIDDEN ...]   (default 300 steps, 512 512 512)

Pendulum-v1, one torch thread, batch 128, learning_starts 200, one gradient step per
environment step (SB3's defaults for DDPG are train_freq=1, gradient_steps=1). Prints
steps/s over the timed steps (after the warm-up) and the mean time of `policy.train`.
"""
import sys
import time

import gymnasium as gym
import torch
from stable_baselines3 import DDPG, TD3

torch.set_num_threads(1)
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 300
hidden = [int(h) for h in sys.argv[2:]] or [512, 512, 512]

for name, cls in [("DDPG", DDPG), ("TD3 ", TD3)]:
    env = gym.make("Pendulum-v1")
    model = cls(
        "MlpPolicy",
        env,
        learning_starts=200,
        batch_size=128,
        buffer_size=100_000,
        policy_kwargs=dict(net_arch=dict(pi=hidden, qf=hidden)),
        seed=0,
        device="cpu",
        verbose=0,
    )
    model.learn(total_timesteps=201)  # warm-up: fill past learning_starts
    train_times = []
    orig = model.train

    def timed_train(*a, **k):
        t = time.perf_counter()
        orig(*a, **k)
        train_times.append(time.perf_counter() - t)

    model.train = timed_train
    t = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    secs = time.perf_counter() - t
    per = sum(train_times) / max(len(train_times), 1)
    print(f"SB3 {name} {hidden}: {steps / secs:.1f} steps/s, {1e3 * per:.2f} ms per update (torch {torch.__version__}, 1 thread)")
