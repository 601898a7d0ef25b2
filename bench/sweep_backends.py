"""The Ray backend's overhead over the local one: one 4-trial sweep, three ways.

    python bench/sweep_backends.py [--navrl target/release/navrl] [--episodes 3000] [--jobs 2]

1. ``navrl sweep --jobs J`` (local threads);
2. ``navrl sweep --backend ray --jobs J`` with no address (a new local Ray instance per
   sweep: Ray's start-up included);
3. ``navrl sweep --backend ray --address 127.0.0.1:PORT --jobs J`` on a cluster started
   beforehand (``ray start --head --block``, stopped afterwards by its process id).

Prints each command's wall time and each trial's seconds from start to end as the CLI saw
them (with Ray: from Tune's start of the trial, so the worker's start-up and the per-evaluation
``tune.report`` are included), the mean per-trial overhead over local, and the load average.
Needs Ray and the navrl package in this Python (``pip install -r python/requirements-ray.txt``).
"""

from __future__ import annotations

import argparse
import os
import re
import secrets
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def start_cluster(temp: str) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "ray"), "start", "--head", "--block",
         "--num-cpus", "2", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--include-dashboard=false", "--disable-usage-stats", "--temp-dir", temp],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    ready = threading.Event()

    def read():
        for line in proc.stdout:
            if "Ray runtime started" in line:
                ready.set()

    threading.Thread(target=read, daemon=True).start()
    if not ready.wait(180):
        os.killpg(proc.pid, signal.SIGKILL)
        raise SystemExit("ray start did not come up in 180 s")
    return proc, f"127.0.0.1:{port}"


def stop_cluster(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def sweep(navrl: Path, args: list[str]) -> tuple[float, list[float]]:
    env = dict(os.environ, NAVRL_PYTHON=sys.executable)
    t = time.perf_counter()
    r = subprocess.run([str(navrl), "sweep", *args], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"navrl sweep {' '.join(args)} failed:\n{r.stdout}\n{r.stderr}")
    trials = [float(m) for m in re.findall(r"\] finished .*\(([0-9.]+) s\)", r.stderr)]
    return wall, trials


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--navrl", type=Path, default=REPO / "target" / "release" / "navrl")
    ap.add_argument("--episodes", type=int, default=3000)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    # Ray >= 2.61 authenticates by token: one for this run's own cluster and its clients
    # (a local instance started by ray.init makes its own).
    os.environ.setdefault("RAY_AUTH_MODE", "token")
    os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(32))
    d = Path(tempfile.mkdtemp(prefix="navrl-sweep-bench-"))
    (d / "base.toml").write_text((REPO / "configs" / "default.toml").read_text())
    s = d / "s.toml"
    s.write_text(
        f'config = "base.toml"\nseeds = [1, 2]\n[set]\n"training.episodes" = {a.episodes}\n'
        '[grid]\n"agent.qlearning.learning_rate" = [0.1, 0.5]\n'
    )
    jobs = ["--jobs", str(a.jobs)]
    print(f"load average before: {os.getloadavg()}")
    rows = []
    rows.append(("local", *sweep(a.navrl, [str(s), "--out", str(d / "local"), *jobs])))
    rows.append(("ray, new local instance",
                 *sweep(a.navrl, [str(s), "--out", str(d / "ray-new"), "--backend", "ray", *jobs])))
    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
    t = time.perf_counter()
    proc, address = start_cluster(temp)
    cluster_start = time.perf_counter() - t
    try:
        rows.append(("ray, running cluster", *sweep(a.navrl, [
            str(s), "--out", str(d / "ray-cluster"), "--backend", "ray", "--address", address,
            *jobs])))
    finally:
        stop_cluster(proc)
        shutil.rmtree(temp, ignore_errors=True)
    print(f"load average after: {os.getloadavg()}")
    print(f"`ray start --head` until ready: {cluster_start:.1f} s")
    local_mean = statistics.mean(rows[0][2])
    print("| backend | sweep wall time (s) | trial seconds (start to end) | "
          "mean per-trial overhead over local (s) |")
    print("|---|---:|---|---:|")
    for name, wall, trials in rows:
        over = statistics.mean(trials) - local_mean
        print(f"| {name} | {wall:.1f} | {', '.join(f'{x:.2f}' for x in trials)} | {over:+.2f} |")
    shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main()
