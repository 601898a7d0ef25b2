"""The Ray backend of ``navrl sweep``: runs a sweep plan as Ray Tune trials.

``navrl sweep SWEEP.toml --backend ray`` expands and checks the trials in Rust, writes
``OUT/ray-plan.json`` and runs ``python -m navrl.sweep_ray OUT/ray-plan.json`` (with
``$NAVRL_PYTHON`` or the ``python3`` on PATH). This module:

1. connects to the cluster (``ray.init(address=...)``; no address: a new local instance);
2. runs one Tune trial per planned trial (``tune.Tuner`` over a function trainable, one grid
   value per trial), each calling :func:`navrl.train` on the trial's resolved config with
   ``out=OUT/<trial>`` (or ``resume=`` an interrupted one) and ``tune.report()``-ing every
   periodic evaluation from ``on_eval``, so a scheduler (``asha``) can stop weak trials;
3. reports each trial's start, evaluations and end to the Rust side as ``@navrl {json}`` lines
   on stdout (everything else goes to stderr, which the Rust side writes to
   ``OUT/ray-driver.log``).

Trials write their run folders straight to ``OUT/<trial>/`` (absolute paths) and Tune keeps
its own state in ``OUT/ray/``: on a cluster ``OUT`` must be on a filesystem that every node
mounts at the same path. A trial on a node that cannot see ``OUT`` fails at once saying so.

The Rust side collects the run folders into ``sweep.csv``, ``summary.md`` and ``report.html``,
exactly as for the local backend; the numbers are the same because every trial runs the same
Rust training code (through the Python package) on the same config and seed.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
from pathlib import Path
from typing import Any

PLAN_FORMAT = 1

INSTALL = (
    "pip install ./python -r python/requirements-ray.txt "
    "(from navrl's repository root: the navrl package and ray[tune])"
)


def _emit(event: str, **fields: Any) -> None:
    """One event for the Rust side."""
    sys.stdout.write("@navrl " + json.dumps({"event": event, **fields}) + "\n")
    sys.stdout.flush()


def check_imports() -> None:
    """Exits with a message naming what to pip install when navrl or Ray Tune is missing."""
    missing = []
    for module in ("navrl", "ray", "ray.tune"):
        try:
            __import__(module)
        except Exception as e:  # noqa: BLE001 - any import failure means "not usable"
            missing.append(f"{module} ({type(e).__name__}: {e})")
    if missing:
        sys.stderr.write(
            f"navrl.sweep_ray needs navrl and ray[tune] in {sys.executable}; cannot import: "
            + "; ".join(missing)
            + f"\ninstall them: {INSTALL}\n"
        )
        raise SystemExit(2)


def read_plan(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads and checks a plan written by ``navrl sweep --backend ray``."""
    with open(path, encoding="utf-8") as f:
        plan = json.load(f)
    if plan.get("format") != PLAN_FORMAT:
        raise SystemExit(
            f"{path}: plan format {plan.get('format')!r}, this navrl.sweep_ray reads "
            f"{PLAN_FORMAT}: use the navrl CLI and Python package of the same version"
        )
    for key in ("out", "trials", "metric", "mode", "scheduler"):
        if key not in plan:
            raise SystemExit(f"{path}: not a navrl sweep plan (no {key!r})")
    return plan


def run_trial(config: dict[str, Any]) -> None:
    """The Tune trainable: trains one planned trial with navrl and reports its evaluations."""
    import navrl
    from ray import tune

    trial = config["trial"]
    out = Path(trial["dir"])
    if not out.parent.is_dir():
        raise RuntimeError(
            f"the sweep folder {out.parent} is not visible on node {socket.gethostname()}: "
            "on a cluster, put --out on a filesystem every node mounts at the same path"
        )

    def on_eval(row: dict[str, Any]) -> bool:
        tune.report(
            {
                "episode": int(row["episode"]),
                "global_step": int(row["global_step"]),
                "success_rate": float(row["success_rate"]),
                "mean_return": float(row["mean_return"]),
                "mean_length": float(row["mean_length"]),
            }
        )
        return True

    resuming = trial["resume"] and (out / "checkpoint").is_dir()
    if resuming:
        navrl.train(None, resume=out, on_eval=on_eval)
        return
    # A folder without a checkpoint holds nothing to keep (a crash before the first one).
    if out.exists():
        import shutil

        shutil.rmtree(out)
    with tempfile.TemporaryDirectory(prefix="navrl-trial-") as tmp:
        config_path = Path(tmp) / f"{trial['name']}.toml"
        config_path.write_text(trial["config_toml"], encoding="utf-8")
        navrl.train(config_path, out=out, on_eval=on_eval)


def _scheduler(plan: dict[str, Any]):
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    if plan["scheduler"] == "asha":
        a = plan["asha"]
        return ASHAScheduler(
            time_attr=a["time_attr"],
            max_t=int(a["max_t"]),
            grace_period=int(a["grace_period"]),
            reduction_factor=a["reduction_factor"],
        )
    if plan["scheduler"] == "fifo":
        return FIFOScheduler()
    raise SystemExit(f"unknown scheduler {plan['scheduler']!r}: expected 'fifo' or 'asha'")


def run(plan: dict[str, Any]) -> int:
    """Runs every trial of the plan; returns the number of trials that errored."""
    import ray
    from ray import tune

    class Events(tune.Callback):
        """Forwards Tune's trial events to the Rust side."""

        def on_trial_start(self, iteration, trials, trial, **info):
            _emit("start", trial=trial.config["trial"]["name"])

        def on_trial_result(self, iteration, trials, trial, result, **info):
            row = {k: result[k] for k in _ROW if k in result}
            _emit("eval", trial=trial.config["trial"]["name"], row=row)

        def on_trial_complete(self, iteration, trials, trial, **info):
            _emit("end", trial=trial.config["trial"]["name"], status="terminated")

        def on_trial_error(self, iteration, trials, trial, **info):
            error = None
            if trial.error_file and os.path.exists(trial.error_file):
                with open(trial.error_file, encoding="utf-8", errors="replace") as f:
                    lines = [ln for ln in f.read().strip().splitlines() if ln.strip()]
                error = lines[-1] if lines else None
            _emit(
                "end",
                trial=trial.config["trial"]["name"],
                status="error",
                error=error or "the trial raised (see OUT/ray-driver.log)",
            )

    ray.init(
        address=plan.get("address"),
        include_dashboard=False,
        log_to_driver=True,
        configure_logging=True,
        logging_level="WARNING",
    )
    resources = ray.cluster_resources()
    _emit("ready", cpus=resources.get("CPU", 0), nodes=len(ray.nodes()))
    trainable = tune.with_resources(run_trial, {"cpu": float(plan.get("cpus_per_trial", 1))})
    names = {t["name"]: t for t in plan["trials"]}
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search(plan["trials"])},
        tune_config=tune.TuneConfig(
            metric=plan["metric"],
            mode=plan["mode"],
            scheduler=_scheduler(plan),
            max_concurrent_trials=plan.get("max_concurrent") or None,
            # One worker process per slot for the whole sweep, not one per trial: a Ray
            # actor start costs seconds, a navrl trial often less.
            reuse_actors=True,
            trial_name_creator=lambda t: t.config["trial"]["name"],
            trial_dirname_creator=lambda t: _dirname(t.config["trial"]["name"], names),
        ),
        run_config=tune.RunConfig(
            name="tune",
            storage_path=str(plan.get("storage_path") or Path(plan["out"]) / "ray"),
            verbose=0,
            failure_config=tune.FailureConfig(max_failures=0),
            callbacks=[Events()],
        ),
    )
    results = tuner.fit()
    errors = sum(1 for r in results if r.error is not None)
    _emit("done", trials=len(results), errors=errors)
    ray.shutdown()
    return errors


_ROW = ("episode", "global_step", "success_rate", "mean_return", "mean_length")


def _dirname(name: str, names: dict[str, Any]) -> str:
    """Tune's folder of a trial (its logs; the run folder is OUT/<trial>): the trial's name,
    made safe for Tune's paths."""
    safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in name)
    return f"{list(names).index(name):04d}_{safe}"[:120]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0] in ("-h", "--help"):
        sys.stderr.write("usage: python -m navrl.sweep_ray PLAN.json  (written by navrl sweep --backend ray)\n")
        return 2
    check_imports()
    plan = read_plan(argv[0])
    return 1 if run(plan) else 0


if __name__ == "__main__":
    raise SystemExit(main())
