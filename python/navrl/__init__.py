"""navrl from Python: temporal-goal and robot-navigation RL, with the engine in Rust.

- ``navrl.logic``: LTLf/LDLf formulas to minimal DFAs (``compile``, ``check``).
- Gymnasium environments, registered on import: ``gymnasium.make("navrl/Sapientino-v0")``
  and ``gymnasium.make("navrl/TurtleBot3-v0")``; ``gymnasium.make_vec(id, num_envs=N)``
  steps the whole batch in Rust. ``navrl.wrappers.FlattenAutomata`` makes one ``Box``.
- ``navrl.train(config)`` trains as ``navrl train`` does and returns the run folder;
  ``navrl.evaluate(run_dir)`` is ``navrl eval``; ``navrl.load(run_dir)`` is the trained
  policy, acting exactly as in ``navrl eval``; ``navrl.export(run_dir, path)`` writes its
  actor as an ONNX model (``navrl export``).

Errors: ``navrl.InputError`` (a ``ValueError``) for bad input, naming the file and field;
``navrl.FormulaError`` (an ``InputError``) with ``.column``; ``navrl.StateBudgetError`` and
``navrl.RunError`` (``RuntimeError`` s).
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any, Callable

import gymnasium

from . import logic, wrappers
from ._config import config_arg
from ._navrl import (
    FormulaError,
    InputError,
    RunError,
    StateBudgetError,
    __version__,
    _evaluate,
    _export,
    _load,
    _train,
)
from . import _spaces

__all__ = [
    "FormulaError",
    "InputError",
    "Policy",
    "RunError",
    "StateBudgetError",
    "__version__",
    "evaluate",
    "export",
    "load",
    "logic",
    "train",
    "wrappers",
]


def train(
    config: str | os.PathLike | dict | None,
    *,
    out: str | os.PathLike | None = None,
    seed: int | None = None,
    episodes: int | None = None,
    resume: str | os.PathLike | None = None,
    on_eval: Callable[[dict], Any] | None = None,
) -> pathlib.Path:
    """Trains as ``navrl train`` does and returns the run folder.

    Args:
        config: a TOML run config (path), a dict of its sections, or ``None`` for the
            embedded default task (or with ``resume``).
        out: the run folder to create (default ``runs/<name>-s<seed>-<UTC time>``).
        seed: overrides ``training.seed`` (and the default evaluation seed).
        episodes: overrides ``training.episodes`` (with ``resume``: train up to this many).
        resume: continue this run folder from its checkpoint.
        on_eval: called as ``on_eval(row)`` after each periodic evaluation, ``row`` holding
            the ``evals.csv`` fields ``episode``, ``global_step``, ``success_rate``,
            ``mean_return``, ``mean_length``. Returning ``False`` stops training (checkpoint
            kept; the run folder is returned, without the final ``eval.json``); any other
            return (``None``, as from ``print``) goes on; an exception stops it and
            propagates.

    The GIL is released while training. Ctrl-C (``KeyboardInterrupt``) stops training at the
    end of the current episode with a loadable checkpoint and re-raises.
    """
    if resume is not None:
        path, cfg = None, None
        if config is not None:
            raise InputError("resume= continues a run folder with its own config: pass config=None")
    else:
        path, cfg = config_arg(config)
    return pathlib.Path(
        _train(
            path,
            cfg,
            None if out is None else os.fspath(out),
            seed,
            episodes,
            None if resume is None else os.fspath(resume),
            on_eval,
        )
    )


def evaluate(
    run_dir: str | os.PathLike,
    episodes: int | None = None,
    map: str | None = None,  # noqa: A002 - the CLI's option name
    formula: str | None = None,
    seed: int | None = None,
) -> dict:
    """Evaluates a run folder greedily as ``navrl eval`` does (writing its ``eval.json`` and
    ``episodes.json``) and returns ``eval.json``'s content."""
    return json.loads(_evaluate(os.fspath(run_dir), episodes, map, formula, seed))


def export(
    run_dir: str | os.PathLike, path: str | os.PathLike, *, samples: int | None = None
) -> dict:
    """Writes a run folder's actor as an ONNX model, as ``navrl export RUN_DIR --onnx PATH``
    does: inputs ``features`` (float32 ``[batch, n]``) and, with goals, ``automata`` (int64
    ``[batch, goals]``); outputs named per agent (``action``; ``q_values`` or ``logits``).
    With ``samples=N`` it also writes ``PATH.samples.json``: N recorded observations and the
    agent's own outputs for them, to check a deployed model. Returns the export summary
    (path, bytes, algorithm, network, inputs, outputs, parameters)."""
    return json.loads(_export(os.fspath(run_dir), os.fspath(path), samples))


class Policy:
    """A trained agent from a run folder: ``act(obs)`` gives the action ``navrl eval`` takes.

    ``obs`` is an observation of the run's environment (the dict ``{"features",
    "automata"}`` with goals, else the features array), e.g. from
    ``gymnasium.make(id, config=run_dir / "config.toml", evaluation=True)``.
    """

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.run_dir = pathlib.Path(run_dir)
        self._policy = _load(os.fspath(run_dir))
        desc = self._policy.spaces()
        self.observation_space = _spaces.observation_space(desc)
        self.action_space = _spaces.action_space(desc)
        #: The algorithm (``"qlearning"``, ``"ppo"``, ``"dqn"``, ``"ddpg"``, ...).
        self.algorithm = self._policy.algorithm
        #: Training episodes of the loaded checkpoint.
        self.trained_episodes = self._policy.trained_episodes

    def act(self, obs, deterministic: bool = True):
        """The action for ``obs``: greedy when ``deterministic`` (as ``navrl eval``), else
        exploring as in training. An ``int`` for discrete actions, a float32 array else."""
        return self._policy.act(obs, deterministic)

    def __repr__(self) -> str:
        return f"navrl.Policy({str(self.run_dir)!r}, algorithm={self.algorithm!r})"


def load(run_dir: str | os.PathLike) -> Policy:
    """The trained policy of a run folder (its ``checkpoint/``)."""
    return Policy(run_dir)


def _register() -> None:
    for name, kind in (("Sapientino", "Sapientino"), ("TurtleBot3", "TurtleBot3")):
        env_id = f"navrl/{name}-v0"
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"navrl._envs:{kind}Env",
            vector_entry_point=f"navrl._vector:{kind}VectorEnv",
        )


_register()
