"""navrl.train / evaluate / load: the runner from Python, and the loaded policy's actions
against those `navrl eval` records."""

from __future__ import annotations

import json
import pathlib

import gymnasium
import numpy as np
import pytest

import navrl

ONE_COLOUR = {
    "environment": {"map": "report-map1", "commands": "grid"},
    "goals": [{"formula": "<!red*; red>end", "reward": 1.0}],
    "agent": {
        "algorithm": "qlearning",
        "qlearning": {"learning_rate": 0.2, "discount": 0.95, "initial_value": 1.0},
    },
    "training": {"name": "py-one-colour", "seed": 1, "episodes": 60, "max_steps": 50, "eval_every": 20, "eval_episodes": 5},
    "evaluation": {"episodes": 10, "record": 10},
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("runs") / "one-colour"
    rows = []
    path = navrl.train(ONE_COLOUR, out=out, on_eval=lambda row: rows.append(row) or True)
    assert path == out and isinstance(path, pathlib.Path)
    assert [r["episode"] for r in rows] == [20, 40, 60]
    assert set(rows[0]) == {"episode", "global_step", "success_rate", "mean_return", "mean_length"}
    return path


def test_train_writes_a_run_folder(run_dir):
    for name in ("config.toml", "metrics.csv", "evals.csv", "eval.json", "episodes.json", "checkpoint"):
        assert (run_dir / name).exists(), name
    evals = (run_dir / "evals.csv").read_text().splitlines()
    assert len(evals) == 4


def test_same_seed_same_numbers(run_dir, tmp_path):
    again = navrl.train(ONE_COLOUR, out=tmp_path / "again")
    assert (again / "metrics.csv").read_text().splitlines()[1:] != [] and [
        line.rsplit(",", 1)[0] for line in (again / "metrics.csv").read_text().splitlines()
    ] == [line.rsplit(",", 1)[0] for line in (run_dir / "metrics.csv").read_text().splitlines()]


def test_on_eval_false_stops_and_exceptions_propagate(tmp_path):
    # None (what `print` returns) goes on: the run finishes with its final evaluation.
    seen_all = []
    done = navrl.train(ONE_COLOUR, out=tmp_path / "printed", on_eval=seen_all.append)
    assert len(seen_all) >= 2 and (done / "eval.json").exists()
    seen = []
    path = navrl.train(ONE_COLOUR, out=tmp_path / "stopped", on_eval=lambda row: seen.append(row) or False)
    assert [r["episode"] for r in seen] == [20]
    assert (path / "checkpoint").exists() and not (path / "eval.json").exists()
    # The stopped run resumes from its checkpoint.
    done = navrl.train(None, resume=path)
    assert json.loads((done / "eval.json").read_text())["trained_episodes"] == 60

    class Boom(Exception):
        pass

    def boom(row):
        raise Boom(row["episode"])

    with pytest.raises(Boom):
        navrl.train(ONE_COLOUR, out=tmp_path / "boom", on_eval=boom)


def test_bad_configs_raise_input_errors(tmp_path):
    with pytest.raises(navrl.InputError, match="learning_rat"):
        navrl.train({**ONE_COLOUR, "agent": {"algorithm": "qlearning", "qlearning": {"learning_rat": 1}}}, out=tmp_path / "x")
    with pytest.raises(navrl.InputError, match="cannot read"):
        navrl.train(tmp_path / "missing.toml")
    with pytest.raises(navrl.InputError, match="not a run folder"):
        navrl.load(tmp_path)
    with pytest.raises(navrl.InputError, match="not a run folder"):
        navrl.evaluate(tmp_path)


def test_evaluate_returns_eval_json(run_dir):
    report = navrl.evaluate(run_dir, episodes=10)
    assert report == json.loads((run_dir / "eval.json").read_text())
    assert report["episodes"] == 10 and 0.0 <= report["success_rate"] <= 1.0


def test_loaded_policy_takes_the_cli_actions(run_dir):
    navrl.evaluate(run_dir, episodes=10)
    episodes = json.loads((run_dir / "episodes.json").read_text())
    policy = navrl.load(run_dir)
    assert policy.algorithm == "qlearning" and policy.trained_episodes == 60
    env = gymnasium.make("navrl/Sapientino-v0", config=run_dir / "config.toml", evaluation=True)
    assert policy.observation_space == env.observation_space
    assert policy.action_space == env.action_space
    compared = 0
    for ep in episodes:
        obs, _ = env.reset(seed=ep["seed"])
        for step in ep["steps"][1:]:
            action = policy.act(obs)
            assert {"Discrete": action} == step["action"]
            obs, reward, term, trunc, _ = env.step(action)
            assert reward == pytest.approx(step["reward"])
            compared += 1
            if term or trunc:
                break
    assert compared > 10


def test_policy_checks_observations(run_dir):
    policy = navrl.load(run_dir)
    with pytest.raises(ValueError, match="features"):
        policy.act({"features": np.zeros(1), "automata": np.zeros(1)})
