"""Steps per second of gym-sapientino with random actions, one thread, no automaton; and,
with --navrl, navrl's Sapientino stack right after it in the same command.

    python3 bench/gym_sapientino_speed.py [STEPS] [--commands continuous|grid|differential]
                                          [--map NAME] [--features] [--navrl N]

Measures gym-sapientino master at commit 42df30e ("Testing on linux only.", version
0.4.0, the version with continuous commands that the report used; PyPI's 0.2.0 has only the
grid and differential ones and another API). Install its snapshot into a venv of its own
(it pins gymnasium < 0.30 and numpy < 2, which Stable-Baselines3 2.9 does not accept):

    python3 -m venv /work/venv-bench-sap
    /work/venv-bench-sap/bin/pip install "gymnasium>=0.26.1,<0.30" "numpy>=1.21,<2" \\
        "pygame>=2.2,<3" "pillow>=10.1,<11" /work/shared/peers/gym-sapientino-42df30e.tar.gz
    /work/venv-bench-sap/bin/python bench/gym_sapientino_speed.py 200000 --navrl 20000000

The environment is `gym_sapientino.Sapientino` (dictionary observations) behind its
`SingleAgentWrapper`, with the report's settings: map `report-map3` (read from navrl's
copy of the report's maps, `crates/navrl-env/data/sapientino/`), start in cell (0, 0)
facing up, 10° turns, acceleration 0.2, speed in [0, 0.4]; `--features` adds its
`ContinuousFeatures` observation wrapper (the flat vector an agent trains on). Episodes are
cut at 400 steps (resets included in the time), actions uniform from `random.Random(1)`.
Prints the version, the set-up, steps/s wall and steps per CPU-second (`time.process_time`).

`--navrl N` then builds and runs navrl's Sapientino benchmark binary in its single-run mode
(`NAVRL_STEPS=N`, `cargo bench -p navrl-env --bench sapientino`: continuous Sapientino on
report-map3 with the three-colour temporal goal and a 400-step limit, which is more work per
step than the Python side does) and reports its steps per CPU-second (the child's user +
system time) and the ratio, with the load average.
"""

import argparse
import json
import os
import random
import resource
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def make_env(commands, map_name, features):
    import gym_sapientino
    from gym_sapientino import Sapientino
    from gym_sapientino.core import actions
    from gym_sapientino.core.configurations import (
        SapientinoAgentConfiguration,
        SapientinoConfiguration,
    )
    from gym_sapientino.wrappers import observations
    from gym_sapientino.wrappers.gym import SingleAgentWrapper

    cls = {
        "continuous": actions.ContinuousCommand,
        "grid": actions.GridCommand,
        "differential": actions.DifferentialGridCommand,
    }[commands]
    path = os.path.join(ROOT, "crates", "navrl-env", "data", "sapientino", f"{map_name}.txt")
    with open(path, encoding="utf-8") as f:
        grid_map = f.read()
    agent = SapientinoAgentConfiguration(
        initial_position=(0, 0),
        commands=cls,
        angular_speed=10.0,
        acceleration=0.2,
        max_velocity=0.4,
        min_velocity=0.0,
    )
    cfg = SapientinoConfiguration(agent_configs=(agent,), grid_map=grid_map)
    env = Sapientino(cfg)
    if features:
        env = observations.UseFeatures(env, [observations.ContinuousFeatures])
    return SingleAgentWrapper(env), gym_sapientino.__version__


def navrl_rate(n):
    out = subprocess.run(
        ["cargo", "bench", "--no-run", "-q", "-p", "navrl-env", "--bench", "sapientino",
         "--message-format=json"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    exe = [j["executable"] for j in map(json.loads, out.splitlines())
           if j.get("reason") == "compiler-artifact" and j.get("executable")
           and j["target"]["name"] == "sapientino"][-1]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    line = subprocess.run([exe], env={**os.environ, "NAVRL_STEPS": str(n)}, check=True,
                          capture_output=True, text=True).stdout.strip()
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    steps = int(line.split(":")[1].split()[0])
    return steps, wall, cpu, line


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("steps", nargs="?", type=int, default=200_000)
    p.add_argument("--commands", default="continuous", choices=["continuous", "grid", "differential"])
    p.add_argument("--map", default="report-map3")
    p.add_argument("--features", action="store_true")
    p.add_argument("--navrl", type=int, default=0, metavar="N")
    a = p.parse_args()
    print(f"load average before: {os.getloadavg()}")
    env, version = make_env(a.commands, a.map, a.features)
    if version != "0.4.0":
        print(f"warning: gym-sapientino {version} installed; this script measures the 42df30e "
              "snapshot (0.4.0), see the docstring", file=sys.stderr)
    n_actions = env.action_space.n
    rng = random.Random(1)
    env.reset()
    t = 0
    start, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(a.steps):
        env.step(rng.randrange(n_actions))
        t += 1
        if t == 400:
            env.reset()
            t = 0
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu0
    what = f"{a.commands} commands, {a.map}, {'ContinuousFeatures' if a.features else 'dict observations'}"
    print(
        f"gym-sapientino {version}{' (master 42df30e)' if version == '0.4.0' else ''} ({what}), python {sys.version.split()[0]}: "
        f"{a.steps} steps in {elapsed:.2f} s = {a.steps / elapsed:,.0f} steps/s wall, "
        f"{a.steps / cpu:,.0f} steps per CPU-second"
    )
    if a.navrl:
        steps, wall, ncpu, line = navrl_rate(a.navrl)
        print(f"navrl: {line}")
        print(f"navrl: {steps} steps in {ncpu:.2f} s CPU = {steps / ncpu:,.0f} steps per CPU-second "
              f"({steps / wall:,.0f} steps/s wall incl. start-up)")
        print(f"ratio (steps per CPU-second): {steps / ncpu / (a.steps / cpu):,.0f}×")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
