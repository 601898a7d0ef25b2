"""Python-side steps/s of navrl's Gymnasium environments, side by side in one run.

Usage: python bench/python_env_speed.py [--seconds 1.0] [--sizes 1,16,64,256]
(needs `pip install ./python`; pins itself to one core with os.sched_setaffinity).

For navrl/Sapientino-v0 (report-map3, continuous commands, the three-colour goal, 400-step
episodes, as the Rust benchmark) and navrl/TurtleBot3-v0 (24 beams, training map, 1000-step
episodes) it measures, with uniformly random actions drawn beforehand:

- one env: the Rust step alone (`time_random_steps`, the same stack stepped in a Rust loop),
  `env.step` on the unwrapped Python env, and through `gymnasium.make`'s default wrappers;
  the overhead is Python minus Rust, per step;
- `gymnasium.make_vec(id, num_envs=N)` (batch stepped in Rust) for each N, beside the same
  batch stepped by the Rust loop alone and Gymnasium's SyncVectorEnv over navrl's single env.

With `--peer-python PY` (the interpreter of a venv holding gym-sapientino 42df30e, set up as
bench/gym_sapientino_speed.py explains: it pins gymnasium < 0.30, so it cannot share navrl's
venv) the same run also measures gym-sapientino's continuous Sapientino on report-map3 with
random actions (`bench/gym_sapientino_speed.py --features`, a flat vector as an agent
trains on; no automaton there) and prints navrl's Python-side rates as multiples of it.

Times are CPU seconds of the calling thread (`time.thread_time`; every call here, the Rust
loops included, runs on it), so a loaded machine slows the wall clock but not the numbers
much; each is the best of 3 repeats of about --seconds of CPU each.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time

import gymnasium
import numpy as np

import navrl  # noqa: F401 - registers the environments

ENVS = {
    "Sapientino": (
        "navrl/Sapientino-v0",
        {"map": "report-map3", "commands": "continuous", "max_steps": 400},
    ),
    "TurtleBot3": ("navrl/TurtleBot3-v0", {"beams": 24, "max_steps": 1000}),
}


def best_rate(run, steps_per_call: int, seconds: float, repeats: int = 3) -> float:
    """Steps per second: the best of `repeats` timings of as many calls as fit in `seconds`."""
    # Calibrate the call count on a short run.
    calls = 1
    while True:
        t = run(calls)
        if t > 0.05:
            break
        calls *= 4
    calls = max(1, int(calls * seconds / t))
    return max(calls * steps_per_call / run(calls) for _ in range(repeats))


def timed_loop(step, actions):
    def run(calls):
        k = len(actions)
        start = time.thread_time()
        for i in range(calls):
            step(actions[i % k])
        return time.thread_time() - start

    return run


def single(env_id, kwargs, seconds):
    env = gymnasium.make(env_id, **kwargs)
    raw = env.unwrapped
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1024)]
    if isinstance(env.action_space, gymnasium.spaces.Discrete):
        actions = [int(a) for a in actions]
    raw_env = raw._env

    def rust(calls):
        start = time.thread_time()
        raw_env.time_random_steps(calls, 0)
        return time.thread_time() - start

    rust_rate = best_rate(rust, 1, seconds)

    def stepper(e):
        e.reset(seed=0)

        def step(a):
            _, _, term, trunc, _ = e.step(a)
            if term or trunc:
                e.reset()

        return step

    py_raw = best_rate(timed_loop(stepper(raw), actions), 1, seconds)
    py_made = best_rate(timed_loop(stepper(env), actions), 1, seconds)
    return rust_rate, py_raw, py_made


def vector(env_id, kwargs, n, seconds):
    venv = gymnasium.make_vec(env_id, num_envs=n, **kwargs)
    venv.reset(seed=0)
    venv.action_space.seed(0)
    actions = [venv.action_space.sample() for _ in range(64)]
    ours = best_rate(timed_loop(venv.step, actions), n, seconds)
    def rust_loop(calls):
        start = time.thread_time()
        venv._venv.time_random_steps(calls, 0)
        return time.thread_time() - start

    rust = best_rate(rust_loop, n, seconds)
    sync = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make(env_id, **kwargs) for _ in range(n)])
    sync.reset(seed=0)
    sync_rate = best_rate(timed_loop(sync.step, actions), n, seconds / 2)
    return ours, rust, sync_rate


def peer_rate(python: str, steps: int) -> float:
    """gym-sapientino's steps per CPU-second, measured by bench/gym_sapientino_speed.py."""
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gym_sapientino_speed.py")
    p = subprocess.run(
        [python, script, str(steps), "--features"], capture_output=True, text=True, check=False
    )
    m = re.search(r"([\d,]+) steps per CPU-second", p.stdout)
    if p.returncode != 0 or not m:
        sys.exit(f"gym-sapientino run failed ({python}):\n{p.stdout}{p.stderr}")
    return float(m.group(1).replace(",", ""))


def fmt(rate: float) -> str:
    return f"{rate / 1e6:.2f} M" if rate >= 1e6 else f"{rate / 1e3:.1f} k"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--sizes", default="1,16,64,256")
    parser.add_argument("--peer-python", default=None,
                        help="python of a venv with gym-sapientino 42df30e (see above)")
    parser.add_argument("--peer-steps", type=int, default=100_000)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}; "
          f"navrl {navrl.__version__}, gymnasium {gymnasium.__version__}, numpy {np.__version__}")
    peer = None
    if args.peer_python:
        peer = peer_rate(args.peer_python, args.peer_steps)
        print(f"gym-sapientino 42df30e, continuous, ContinuousFeatures, one env: {fmt(peer)} steps per CPU-s")
    vs = (lambda r: f" = {r / peer:,.0f}x gym-sapientino") if peer else (lambda r: "")
    for name, (env_id, kwargs) in ENVS.items():
        if name != "Sapientino":
            vs_here = lambda r: ""  # noqa: E731 - the peer is a Sapientino
        else:
            vs_here = vs
        rust, py_raw, py_made = single(env_id, kwargs, args.seconds)
        print(f"\n{name}, one env: Rust {fmt(rust)} steps per CPU-s ({1e6 / rust:.2f} us/step); "
              f"Python env.step {fmt(py_raw)} ({1e6 / py_raw:.2f} us, overhead {1e6 / py_raw - 1e6 / rust:.2f} us); "
              f"through gymnasium.make {fmt(py_made)} ({1e6 / py_made:.2f} us, overhead {1e6 / py_made - 1e6 / rust:.2f} us){vs_here(py_made)}")
        print(f"{'num_envs':>8} | {'make_vec (Rust batch)':>22} | {'Rust loop alone':>16} | {'ratio':>6} | {'SyncVectorEnv':>14} | {'speed-up':>8}")
        for n in sizes:
            ours, rust_n, sync = vector(env_id, kwargs, n, args.seconds)
            print(f"{n:>8} | {fmt(ours):>20}/s | {fmt(rust_n):>14}/s | {rust_n / ours:>5.2f}x | {fmt(sync):>12}/s | {ours / sync:>7.1f}x{vs_here(ours)}")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
