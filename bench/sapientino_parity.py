"""Parity of navrl's Sapientino with gym-sapientino, step by step, on seeded action sequences.

    python bench/sapientino_parity.py [--sequences 20] [--length 200] [--seed 0] [--json OUT]

Needs gym-sapientino master 42df30e installed in the Python that runs this script (see
`bench/gym_sapientino_speed.py` for the venv) and cargo. For each of navrl's six built-in
maps (the report's four and gym-sapientino's two) and each command set (grid, differential,
continuous), `--sequences` action sequences of `--length` uniform actions from
`random.Random(seed + i)` are replayed in both environments with the same settings: start
in the free cell nearest the map's centre, facing up at speed 0, the report's unicycle (10° turns,
acceleration 0.2, speed in [0, 0.4]), and gym-sapientino's rewards (−0.01 per step, −1
outside the grid, −1 per duplicate beep) so that reward differences show. navrl's side is
the `sapientino_replay` example of navrl-env (one process for all sequences); gym-sapientino's
is `gym_sapientino.Sapientino` driven directly.

After every step both states are compared exactly (`==` on the floats): x, y, heading
(degrees), speed, reward, and the colour a beep marked. At a divergence the script names the
documented difference of `crates/navrl-env/src/sapientino/mod.rs` that explains it, from the
two states before the step and the move the action attempted; then it copies navrl's state
(pose, speed, beep counts) into gym-sapientino and goes on, so that every divergence of a
sequence is accounted for, not only the first. A divergence no documented difference
explains is counted as `unexplained` and makes the exit code 1.

Before the random sequences, one short directed sequence per documented difference that
shows in the state (the same ones `crates/navrl-env/tests/sapientino_upstream.rs` pins on
navrl's side) is replayed the same way, and its first divergence must be explained by that
difference.

Prints a Markdown summary: per map and command set, how many sequences diverged, the
first divergence of each (step: difference), and the count of all divergences by difference.
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys
from collections import Counter

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAPS = ["report-map1", "report-map2", "report-map3", "report-map4",
        "gym-sapientino-default", "gym-sapientino-map1"]
COMMANDS = ["grid", "differential", "continuous"]

# The documented differences that show in the state (module doc numbering).
DIFFERENCES = {
    "D1": "inside is the whole grid rectangle (upstream: x < cols − 1, y < rows − 1, and ≥ 0)",
    "D3": "leaving the grid clamps onto the border and pays once (upstream snaps to a cell or undoes the move)",
    "D4": "entering a wall pays reward_outside_grid",
    "D8": "grid/differential move off the grid pays reward_outside_grid (upstream: like a wall, nothing)",
    "D9": "a position exactly on a cell boundary takes the upper cell (upstream: round half to even)",
}

BASE = dict(angular_speed=10.0, acceleration=0.2, max_velocity=0.4, min_velocity=0.0,
            reward_per_step=-0.01, reward_outside_grid=-1.0, reward_duplicate_beep=-1.0)


def map_text(name):
    with open(os.path.join(ROOT, "crates", "navrl-env", "data", "sapientino", f"{name}.txt"),
              encoding="utf-8") as f:
        return f.read()


def grid_of(text):
    rows = [line.replace("|", "") for line in text.splitlines() if line.strip()]
    return rows


def central_free(rows):
    """The free cell nearest the map's centre (the first in row-major order on a tie)."""
    ci, cj = (len(rows) - 1) / 2, (len(rows[0]) - 1) / 2
    free = [(abs(i - ci) + abs(j - cj), i, j) for i, row in enumerate(rows)
            for j, c in enumerate(row) if c != "#"]
    _, i, j = min(free)
    return j, i


# ------------------------------------------------------------------------- navrl


def navrl_traces(requests):
    cmd = ["cargo", "run", "--release", "-q", "-p", "navrl-env", "--example", "sapientino_replay"]
    stdin = "".join(json.dumps(r) + "\n" for r in requests)
    out = subprocess.run(cmd, cwd=ROOT, input=stdin, check=True, capture_output=True, text=True)
    traces = [json.loads(line) for line in out.stdout.splitlines() if line.strip()]
    if len(traces) != len(requests):
        sys.exit(f"sapientino_replay returned {len(traces)} traces for {len(requests)} requests")
    return traces


# ---------------------------------------------------------------- gym-sapientino


class Upstream:
    """gym-sapientino's own environment for one navrl config."""

    def __init__(self, cfg, text):
        from gym_sapientino import Sapientino
        from gym_sapientino.core import actions
        from gym_sapientino.core.configurations import (
            SapientinoAgentConfiguration,
            SapientinoConfiguration,
        )

        cls = {"grid": actions.GridCommand, "differential": actions.DifferentialGridCommand,
               "continuous": actions.ContinuousCommand}[cfg["commands"]]
        agent = SapientinoAgentConfiguration(
            initial_position=(cfg["start_x"], cfg["start_y"]), commands=cls,
            angular_speed=cfg["angular_speed"], acceleration=cfg["acceleration"],
            max_velocity=cfg["max_velocity"], min_velocity=cfg["min_velocity"])
        self.conf = SapientinoConfiguration(
            agent_configs=(agent,), grid_map=text, reward_outside_grid=cfg["reward_outside_grid"],
            reward_duplicate_beep=cfg["reward_duplicate_beep"], reward_per_step=cfg["reward_per_step"])
        self.env = Sapientino(self.conf)
        self.env.reset()
        if cfg.get("start_velocity", 0.0) or cfg.get("start_heading", 90.0) != 90.0:
            self.set(cfg["start_x"], cfg["start_y"], cfg.get("start_heading", 90.0),
                     cfg.get("start_velocity", 0.0))

    def robot(self):
        return self.env.state.robots[0]

    def observe(self, reward, action):
        from gym_sapientino.core.types import Colors

        r = self.robot()
        label = None
        if action == 4:
            cell = self.env.state.current_cells[0]
            if cell.color not in (Colors.BLANK, Colors.WALL):
                label = cell.color.value
        return (r.x, r.y, r.direction.theta, r.velocity, reward, label)

    def step(self, a):
        _, reward, _, _, _ = self.env.step([a])
        return self.observe(reward, a)

    def set(self, x, y, heading, v, counts=None):
        from gym_sapientino.core.objects import Robot

        self.env.state._robots[0] = Robot(self.conf, x, y, v, heading, 0)
        if counts is not None:
            grid = self.env.state.grid
            for i in range(grid.rows):
                for j in range(grid.columns):
                    grid.counts[i][j] = counts.get((j, i), 0)


# ------------------------------------------------------------------ attribution


def navrl_cell(p, n):
    return min(int(math.floor(p + 0.5)), n - 1)


def upstream_cell(p, n):
    return min(int(round(p)), n - 1)  # Python's round is half to even, as numpy's


def attempted(cfg, state, a):
    """The position the action tries to reach from `state` (the same on both sides)."""
    x, y, h, v = state[:4]
    cmd = cfg["commands"]
    if cmd == "grid":
        dx, dy = {0: (-1, 0), 1: (0, -1), 2: (1, 0), 3: (0, 1)}.get(a, (0, 0))
        return x + dx, y + dy
    if cmd == "differential":
        fx = 1 if h == 0 else -1 if h == 180 else 0
        fy = -1 if h == 90 else 1 if h == 270 else 0
        s = {1: 1, 3: -1}.get(a, 0)
        return x + s * fx, y + s * fy
    if a in (0, 2):
        h = (h + (cfg["angular_speed"] if a == 0 else -cfg["angular_speed"])) % 360.0
    elif a in (1, 3):
        v += cfg["acceleration"] if a == 1 else -cfg["acceleration"]
    v = min(max(v, cfg["min_velocity"]), cfg["max_velocity"])
    t = math.radians(h)
    return x + v * math.cos(t), y - v * math.sin(t)


def explain(cfg, rows, prev, a):
    """The documented difference behind a divergence at a step taken from state `prev`."""
    cols, nrows = len(rows[0]), len(rows)
    tx, ty = attempted(cfg, prev, a)
    for p, n in ((tx, cols), (ty, nrows), (prev[0], cols), (prev[1], nrows)):
        if p % 1.0 == 0.5 and navrl_cell(p, n) != upstream_cell(p, n):
            return "D9"
    off = not (-0.5 <= tx <= cols - 0.5 and -0.5 <= ty <= nrows - 0.5)
    if off:
        return "D3" if cfg["commands"] == "continuous" else "D8"
    if not (0 <= tx < cols - 1 and 0 <= ty < nrows - 1):
        return "D1"
    if rows[navrl_cell(ty, nrows)][navrl_cell(tx, cols)] == "#":
        return "D4"
    return "unexplained"


def compare(cfg, text, actions, trace):
    """All divergences of one sequence: a list of (step, difference, field)."""
    rows = grid_of(text)
    cols, nrows = len(rows[0]), len(rows)
    up = Upstream(cfg, text)
    fields = ["x", "y", "heading", "v", "reward", "label"]
    nav = lambda t: tuple(trace[f][t] for f in fields)
    found = []
    start = up.observe(0.0, None)
    if start[:4] != nav(0)[:4]:
        found.append((0, "unexplained", "reset"))
    counts = Counter()
    for t, a in enumerate(actions, start=1):
        got, want = up.step(a), nav(t)
        if a == 4:
            counts[(navrl_cell(want[0], cols), navrl_cell(want[1], nrows))] += 1
        if got != want:
            field = next(f for f, g, w in zip(fields, got, want) if g != w)
            found.append((t, explain(cfg, rows, nav(t - 1), a), field))
            up.set(want[0], want[1], want[2], want[3], counts)
    return found


# ------------------------------------------------------------------- directed cases


def directed():
    """One short sequence per documented difference: (difference, config, map text, actions)."""
    cases = []
    g = dict(BASE, map="report-map1", start_x=0, start_y=0)
    # D1: step into the last column (x = cols − 1): upstream pays and stops there each step.
    cases.append(("D1", dict(g, commands="grid", start_x=6), [2, 4]))
    # D3: continuous, from (0, 0) facing up-left (135°) accelerate twice and coast: the first
    # two positions are in the outer half of cell (0, 0) (D1: upstream pays −2 and snaps
    # back), the third, (−0.71, −0.71), leaves the grid: navrl clamps to the corner and pays
    # once, upstream undoes the move (its rounding takes −0.71 for a cell outside).
    cases.append(("D3", dict(g, commands="continuous", start_heading=135.0), [1, 1, 5]))
    # D4: grid move into a wall (report-map2 has walls in column 5).
    cases.append(("D4", dict(g, map="report-map2", commands="grid", start_x=4), [2]))
    # D8: grid move off the grid (left from column 0).
    cases.append(("D8", dict(g, commands="grid"), [0]))
    # D9: continuous, facing right at speed 0.5 from report-map1's red cell (0, 2): the beep's
    # step moves to x = 0.5 exactly, the boundary with the blank cell (1, 2).
    cases.append(("D9", dict(g, commands="continuous", start_y=2, start_heading=0.0,
                             start_velocity=0.5, max_velocity=0.5), [4]))
    return [(d, c, map_text(c["map"]), acts) for d, c, acts in cases]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sequences", type=int, default=20)
    p.add_argument("--length", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="write every divergence to this JSON file")
    a = p.parse_args()
    import gym_sapientino

    if gym_sapientino.__version__ != "0.4.0":
        print(f"warning: gym-sapientino {gym_sapientino.__version__} installed; the documented "
              "differences are against master 42df30e (0.4.0)", file=sys.stderr)
    jobs = []
    for name in MAPS:
        text = map_text(name)
        sx, sy = central_free(grid_of(text))
        for cmd in COMMANDS:
            cfg = dict(BASE, map=name, commands=cmd, start_x=sx, start_y=sy)
            for i in range(a.sequences):
                rng = random.Random(a.seed + i)
                jobs.append((name, cmd, i, cfg, text, [rng.randrange(6) for _ in range(a.length)]))
    cases = directed()
    requests = [{"config": c, "actions": acts} for _, c, _, acts in cases]
    requests += [{"config": cfg, "actions": acts} for _, _, _, cfg, _, acts in jobs]
    traces = navrl_traces(requests)
    bad = 0
    print(f"gym-sapientino {gym_sapientino.__version__} (master 42df30e) against navrl, "
          f"{a.sequences} sequences × {a.length} actions per map and command set, seeds "
          f"{a.seed}..{a.seed + a.sequences - 1}\n")
    print("Directed sequences (one per documented difference):\n")
    print("| difference | map, commands | actions | divergences (step, field: difference) |")
    print("|---|---|---|---|")
    for (d, cfg, text, acts), trace in zip(cases, traces):
        found = compare(cfg, text, acts, trace)
        ok = any(f[1] == d for f in found) and all(f[1] != "unexplained" for f in found)
        bad += not ok
        shown = "; ".join(f"{t}, {field}: {k}" for t, k, field in found) or "none"
        print(f"| {d} | {cfg['map']}, {cfg['commands']} | {acts} | {shown}"
              f"{'' if ok else ' **MISMATCH**'} |")
    print("\nRandom sequences:\n")
    print("| map | commands | sequences diverging | first divergence per diverging sequence (step: difference) | all divergences by difference |")
    print("|---|---|---|---|---|")
    total = Counter()
    dump = []
    by_cell = {}
    for job, trace in zip(jobs, traces[len(cases):]):
        name, cmd, i, cfg, text, acts = job
        found = compare(cfg, text, acts, trace)
        by_cell.setdefault((name, cmd), []).append(found)
        dump.append({"map": name, "commands": cmd, "sequence": i, "divergences": found})
    for (name, cmd), runs in by_cell.items():
        counts = Counter(d for found in runs for _, d, _ in found)
        total.update(counts)
        firsts = [f"{f[0][0]}: {f[0][1]}" for f in runs if f]
        print(f"| {name} | {cmd} | {sum(1 for f in runs if f)} of {len(runs)} | "
              f"{', '.join(firsts) or '–'} | {', '.join(f'{k} {v}' for k, v in sorted(counts.items())) or '–'} |")
    print(f"\nAll divergences: {', '.join(f'{k} {v}' for k, v in sorted(total.items()))}; "
          f"unexplained: {total['unexplained']}; directed mismatches: {bad}")
    for k, v in DIFFERENCES.items():
        print(f"- {k}: {v}")
    if a.json:
        with open(a.json + ".tmp", "w", encoding="utf-8") as f:
            json.dump(dump, f)
        os.replace(a.json + ".tmp", a.json)
    sys.exit(1 if total["unexplained"] or bad else 0)


if __name__ == "__main__":
    main()
