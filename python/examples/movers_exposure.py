"""How often the moving obstacles hit a robot that never moves.

``navrl experiment mapless`` evaluates each test map again with moving obstacles
(``[movers]``: discs that bounce off the walls and do not see the robot). This script puts
the TurtleBot3 at each stored start pose of a map, with the experiment's movers, sends zero
wheel speeds, and reports how often a mover runs into it within a given time: the share of
episodes that end in a collision through no motion of the robot's own. A policy cannot
dodge a disc that is up to five times faster than the Burger's 0.22 m/s, so this exposure,
over the time a route takes, bounds the success rate any controller can reach with these
movers from above (roughly: a moving robot meets the movers too).

    python python/examples/movers_exposure.py                      # the study's four maps
    python python/examples/movers_exposure.py --maps rooms my.yaml --seconds 30 60
"""
from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import navrl  # noqa: F401  (registers navrl/TurtleBot3-v0)


def first_hits(env: gymnasium.Env, episodes: int, limit: int) -> list[int | None]:
    """The step of the first collision of a motionless robot in each stored episode."""
    stop = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    hits: list[int | None] = []
    for i in range(episodes):
        env.reset(seed=i, options={"episode": i})
        hit = None
        for t in range(limit):
            _, _, terminated, truncated, info = env.step(stop)
            if info.get("collision"):
                hit = t + 1
                break
            if terminated or truncated:
                break
        hits.append(hit)
    return hits


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--maps", nargs="+", default=["corridors", "clutter", "utraps", "rooms"])
    p.add_argument("--episodes", type=int, default=300, help="stored start poses per map")
    p.add_argument("--seconds", type=float, nargs="+", default=[30.0, 60.0, 200.0],
                   help="exposure times to report (the study's evaluation limit is 200 s)")
    p.add_argument("--count", type=int, default=4, help="movers per map ([movers].count)")
    p.add_argument("--radius", type=float, default=0.2)
    p.add_argument("--speed-min", type=float, default=0.3)
    p.add_argument("--speed-max", type=float, default=1.0)
    a = p.parse_args()
    period = 0.1  # the Burger's control period, seconds
    limit = int(round(max(a.seconds) / period))
    print(f"{a.count} movers of {a.radius} m at {a.speed_min}-{a.speed_max} m/s; "
          f"{a.episodes} start poses per map; share hit within:")
    print("map".ljust(14) + "".join(f"{s:>9.0f} s" for s in a.seconds) + "   median first hit")
    for name in a.maps:
        env = gymnasium.make("navrl/TurtleBot3-v0", evaluation=True, config={
            "environment": {"map": name, "movers": {
                "from_map": True, "random": a.count, "radius": a.radius,
                "speed": a.speed_min, "speed_max": a.speed_max}},
            "training": {"max_steps": limit + 1},
        })
        n = min(a.episodes, env.unwrapped._env.stored_episodes) or a.episodes
        hits = first_hits(env, n, limit)
        times = [h * period for h in hits if h is not None]
        shares = [100.0 * sum(t <= s for t in times) / len(hits) for s in a.seconds]
        median = f"{np.median(times):.1f} s" if times else "never"
        print(name.ljust(14) + "".join(f"{x:>9.1f} %" for x in shares) + f"   {median}")
        env.close()


if __name__ == "__main__":
    main()
