"""``navrl sweep --backend ray`` on a local Ray cluster gives the local backend's results.

Starts a one-node cluster on 127.0.0.1 (``ray start --head --block --num-cpus 2``), runs a
4-trial sweep through it, and checks that ``sweep.csv`` and every trial's run folder equal
the local backend's (wall times aside). The cluster is always stopped, pass or fail: the
fixture terminates the ``ray start --block`` process it started (which takes down every Ray
process it launched) rather than ``ray stop --force``, which would kill every Ray process of
this user on the machine, including other people's clusters.

Needs the CLI (``$NAVRL_BIN``, else ``target/release/navrl`` or ``target/debug/navrl``, built
when missing) and ``pip install -r python/requirements-ray.txt``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="Ray is not installed: pip install -r python/requirements-ray.txt")
pytest.importorskip("ray.tune", reason="Ray Tune is not installed: pip install 'ray[tune]'")
pytest.importorskip("navrl", reason="the navrl package is not installed")

REPO = Path(__file__).resolve().parents[2]


def navrl_bin() -> Path:
    if "NAVRL_BIN" in os.environ:
        return Path(os.environ["NAVRL_BIN"])
    for profile in ("release", "debug"):
        b = REPO / "target" / profile / "navrl"
        if b.exists():
            return b
    subprocess.run(["cargo", "build", "-p", "navrl"], cwd=REPO, check=True)
    return REPO / "target" / "debug" / "navrl"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray cluster's address; the cluster is stopped afterwards, whatever happened."""
    ray_cli = Path(sys.executable).parent / "ray"
    if not ray_cli.exists():
        ray_cli = Path(shutil.which("ray") or "ray")
    port = free_port()
    # Ray >= 2.61 authenticates every client by token: a fresh one for this private cluster,
    # in the environment of the cluster and of every process the tests start (the CLI, its
    # Python driver), restored afterwards.
    saved = {k: os.environ.get(k) for k in ("RAY_AUTH_MODE", "RAY_AUTH_TOKEN")}
    os.environ["RAY_AUTH_MODE"] = "token"
    os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)
    # A short private temp dir: other users' Ray sessions stay apart, and Unix socket paths
    # stay under their 107-byte limit.
    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
    proc = subprocess.Popen(
        [
            str(ray_cli), "start", "--head", "--block",
            "--num-cpus", "2",
            "--node-ip-address", "127.0.0.1",
            "--port", str(port),
            "--include-dashboard=false",
            "--disable-usage-stats",
            "--temp-dir", temp,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    started = threading.Event()
    log: list[str] = []

    def read():
        for line in proc.stdout:
            log.append(line)
            if "Ray runtime started" in line:
                started.set()

    threading.Thread(target=read, daemon=True).start()
    try:
        deadline = time.monotonic() + 180
        while not started.is_set():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("ray start failed:\n" + "".join(log))
            time.sleep(0.2)
        yield f"127.0.0.1:{port}"
    finally:
        # Stop exactly the processes this fixture started: `ray start --block` stops every
        # Ray process it launched when signalled; then its whole session, to be sure.
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=60)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=30)
        shutil.rmtree(temp, ignore_errors=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def write_sweep(d: Path) -> Path:
    (d / "base.toml").write_text((REPO / "configs" / "default.toml").read_text())
    s = d / "lr.toml"
    s.write_text(
        'config = "base.toml"\nseeds = [1, 2]\n'
        '[set]\n"training.episodes" = 300\n"training.eval_every" = 50\n'
        '[grid]\n"agent.qlearning.learning_rate" = [0.05, 0.5]\n'
        '[labels]\n"agent.qlearning.learning_rate" = "lr"\n'
    )
    return s


TRIALS = ["lr=0.05,seed=1", "lr=0.05,seed=2", "lr=0.5,seed=1", "lr=0.5,seed=2"]


def sweep(args: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    e = dict(os.environ)
    e["NAVRL_PYTHON"] = sys.executable
    e.update(env or {})
    return subprocess.run(
        [str(navrl_bin()), "sweep", *args], capture_output=True, text=True, env=e, timeout=1800
    )


def without_column(text: str, column: str) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    if column in rows[0]:
        i = rows[0].index(column)
        rows = [r[:i] + r[i + 1 :] for r in rows]
    return rows


def assert_ran(proc: subprocess.CompletedProcess, out: Path) -> None:
    """`proc` exited 0; otherwise fail with its output and the Ray driver's log in `out`."""
    log = out / "ray-driver.log"
    assert proc.returncode == 0, proc.stdout + proc.stderr + (
        log.read_text() if log.exists() else ""
    )


def assert_same_checkpoints(a: Path, b: Path, agents: list[str]) -> None:
    """Every agent folder `AGENT/seed0/checkpoint` holds the same files, byte for byte, under
    `a` and `b` (the runner's `runner.json` aside: it records wall times)."""
    for agent in agents:
        x = a / agent / "seed0" / "checkpoint"
        y = b / agent / "seed0" / "checkpoint"
        names = sorted(p.name for p in x.iterdir() if p.name != "runner.json")
        assert names and names == sorted(p.name for p in y.iterdir() if p.name != "runner.json")
        for n in names:
            assert (x / n).read_bytes() == (y / n).read_bytes(), (agent, n)


def trial_files(folder: Path) -> dict[str, object]:
    files: dict[str, object] = {
        "metrics.csv": without_column((folder / "metrics.csv").read_text(), "wall_time_s"),
        "evals.csv": (folder / "evals.csv").read_text(),
        "eval.json": json.loads((folder / "eval.json").read_text()),
        "episodes.json": (folder / "episodes.json").read_text(),
    }
    for f in sorted((folder / "checkpoint").iterdir()):
        if f.name != "runner.json":  # holds the wall time
            files["checkpoint/" + f.name] = f.read_bytes()
    return files


def test_ray_backend_equals_local_backend(ray_cluster, tmp_path):
    s = write_sweep(tmp_path)
    local = sweep([str(s), "--out", str(tmp_path / "local"), "--jobs", "2"])
    assert local.returncode == 0, local.stdout + local.stderr
    ray = sweep(
        [str(s), "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster]
    )
    assert_ran(ray, tmp_path / "ray")
    assert "finished lr=0.5,seed=2" in ray.stderr
    a = without_column((tmp_path / "local" / "sweep.csv").read_text(), "wall_time_s")
    b = without_column((tmp_path / "ray" / "sweep.csv").read_text(), "wall_time_s")
    assert a == b
    assert [r[0] for r in a[1:]] == TRIALS
    assert all(r[a[0].index("status")] == "finished" for r in a[1:])
    for t in TRIALS:
        assert trial_files(tmp_path / "local" / t) == trial_files(tmp_path / "ray" / t), t
    assert (tmp_path / "ray" / "summary.md").read_text() == (
        tmp_path / "local" / "summary.md"
    ).read_text()
    assert (tmp_path / "ray" / "report.html").is_file()

    # Rerunning through Ray skips the finished trials.
    again = sweep(
        [str(s), "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster]
    )
    assert again.returncode == 0, again.stderr
    assert "0 to run (4 already done)" in again.stderr


def test_asha_stops_or_finishes_every_trial(ray_cluster, tmp_path):
    s = write_sweep(tmp_path)
    r = sweep(
        [
            str(s), "--out", str(tmp_path / "asha"), "--backend", "ray",
            "--address", ray_cluster, "--scheduler", "asha", "--grace-period", "50",
        ]
    )
    assert r.returncode == 0, r.stdout + r.stderr
    rows = list(csv.DictReader(io.StringIO((tmp_path / "asha" / "sweep.csv").read_text())))
    assert [row["trial"] for row in rows] == TRIALS
    for row in rows:
        assert row["status"] in ("finished", "stopped"), row
        folder = tmp_path / "asha" / row["trial"]
        assert (folder / "stopped.json").exists() == (row["status"] == "stopped")
        # Every trial reported at least its first evaluation to the scheduler.
        assert int(row["last_eval_episode"]) >= 50


def experiment(args: list[str]) -> subprocess.CompletedProcess:
    e = dict(os.environ)
    e["NAVRL_PYTHON"] = sys.executable
    return subprocess.run(
        [str(navrl_bin()), "experiment", *args], capture_output=True, text=True, env=e,
        timeout=1800,
    )


def test_experiment_sapientino_on_ray_equals_local(ray_cluster, tmp_path):
    grid = [
        "sapientino", "--tasks", "one-colour", "--agents", "dqn", "--studies", "main",
        "--seeds", "2", "--episodes", "40", "--eval-episodes", "5", "--patience", "0",
    ]
    local = experiment([*grid, "--out", str(tmp_path / "local")])
    assert local.returncode == 0, local.stdout + local.stderr
    ray = experiment(
        [*grid, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster]
    )
    assert_ran(ray, tmp_path / "ray")
    assert "training 2 cells as Ray Tune trials" in ray.stderr
    a = without_column((tmp_path / "local" / "results.csv").read_text(), "train_seconds")
    b = without_column((tmp_path / "ray" / "results.csv").read_text(), "train_seconds")
    assert a == b and len(a) == 3, (a, b)
    # A rerun finds every cell done and trains nothing.
    again = experiment(
        [*grid, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster]
    )
    assert again.returncode == 0, again.stderr
    assert "Ray Tune trials" not in again.stderr


def test_experiment_mapless_on_ray_equals_local(ray_cluster, tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text(
        "seeds = 1\nsteps = 200\nepisodes = 2\neval_max_steps = 30\n"
        'maps = ["train", "corridors"]\nmoving_maps = []\n'
        "[environment]\nmap = \"train\"\nmax_steps = 40\n"
        "[agent]\nactor_hidden = [8]\ncritic_hidden = [8]\nlearning_starts = 50\nbatch_size = 8\n"
    )
    base = ["mapless", "--config", str(config)]
    local = experiment([*base, "--out", str(tmp_path / "local")])
    assert local.returncode == 0, local.stdout + local.stderr
    ray = experiment(
        [*base, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster,
         "--jobs", "2"]
    )
    assert_ran(ray, tmp_path / "ray")
    assert "training 2 agents as Ray Tune trials" in ray.stderr
    assert (tmp_path / "ray" / "results.csv").read_text() == (
        tmp_path / "local" / "results.csv"
    ).read_text()
    assert_same_checkpoints(tmp_path / "local", tmp_path / "ray", ["db", "db_v"])


MISSIONS = """seeds = 1
steps = 300
episodes = 2
eval_max_steps = 30
maps = ["train", "utraps"]
[environment]
map = "train"
max_steps = 40
[[missions]]
name = "two"
logic = "ltlf"
formula = "F (kitchen & F charger)"
[[agents]]
name = "mask_crm"
[agents.agent]
algorithm = "ddpg"
[agents.agent.ddpg]
network = "mask"
shared_layers = 1
crm = true
actor_hidden = [8, 8]
critic_hidden = [8, 8]
learning_starts = 50
batch_size = 8
[controller]
max_steps = 40
[controller.agent]
actor_hidden = [8]
critic_hidden = [8]
learning_starts = 50
batch_size = 8
"""


def test_experiment_missions_on_ray_equals_local(ray_cluster, tmp_path):
    config = tmp_path / "missions.toml"
    config.write_text(MISSIONS)
    base = ["missions", "--config", str(config)]
    local = experiment([*base, "--out", str(tmp_path / "local")])
    assert local.returncode == 0, local.stdout + local.stderr
    ray = experiment(
        [*base, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster,
         "--jobs", "2"]
    )
    assert_ran(ray, tmp_path / "ray")
    # The controller and the learning agent were trials; this process reused both.
    assert "training 2 agents as Ray Tune trials" in ray.stderr
    assert "reusing the controller of seed 0" in ray.stderr, ray.stderr
    a = (tmp_path / "local" / "results.csv").read_text()
    assert a == (tmp_path / "ray" / "results.csv").read_text()
    assert "two,mask_crm,success,train" in a and "two,planner,success,utraps" in a
    assert_same_checkpoints(tmp_path / "local", tmp_path / "ray", ["two/mask_crm", "controller"])
    # A rerun finds everything done and starts no trial.
    again = experiment(
        [*base, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", ray_cluster]
    )
    assert again.returncode == 0, again.stderr
    assert "Ray Tune trials" not in again.stderr
