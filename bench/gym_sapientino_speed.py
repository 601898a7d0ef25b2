"""Steps per second of gym-sapientino with random actions, one thread, no automaton.

Usage: python3 bench/gym_sapientino_speed.py [STEPS]

Measures whatever gym-sapientino is installed (`pip install gym-sapientino`). PyPI's latest
release (0.2.0) has only the grid and differential command sets; its current master also has
the continuous one, which this script uses when the installed version provides it. Episodes
are cut at 400 steps, as in the report. Prints the version, the command set and steps/s.
"""

import random
import sys
import time

import gym_sapientino
from gym_sapientino.core import types


def make_env():
    from gym_sapientino import SapientinoDictSpace
    from gym_sapientino.core.configurations import (
        SapientinoAgentConfiguration,
        SapientinoConfiguration,
    )

    fields = getattr(SapientinoAgentConfiguration, "__dataclass_fields__", {})
    if hasattr(types, "ContinuousCommand") and "continuous" in fields:
        agent = SapientinoAgentConfiguration(continuous=True)
        mode = "continuous"
    else:
        agent = SapientinoAgentConfiguration()
        mode = "grid"
    cfg = SapientinoConfiguration(agent_configs=(agent,))
    return SapientinoDictSpace(configuration=cfg), mode


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    env, mode = make_env()
    n_actions = env.action_space.spaces[0].n if hasattr(env.action_space, "spaces") else env.action_space.n
    rng = random.Random(1)
    env.reset()
    t = 0
    start = time.perf_counter()
    for _ in range(steps):
        env.step([rng.randrange(n_actions)])
        t += 1
        if t == 400:
            env.reset()
            t = 0
    elapsed = time.perf_counter() - start
    print(
        f"gym-sapientino {gym_sapientino.__version__} ({mode} commands), python "
        f"{sys.version.split()[0]}: {steps} steps in {elapsed:.2f} s = {steps / elapsed:,.0f} steps/s"
    )


if __name__ == "__main__":
    main()
