"""Keyword arguments of the environments, as sections of a navrl run config."""

from __future__ import annotations

import json
import os
from typing import Any

_SECTIONS = ("environment", "goals", "agent", "training", "evaluation")


def config_arg(config: Any) -> tuple[str | None, str | None]:
    """``(path, json)`` of a ``config=`` argument: a TOML file path or a dict (``None``: none)."""
    if config is None:
        return None, None
    if isinstance(config, (str, os.PathLike)):
        return os.fspath(config), None
    if isinstance(config, dict):
        return None, json.dumps(config, default=_plain)
    raise TypeError(
        f"config must be a path to a TOML file or a dict of config sections, not {type(config).__name__}"
    )


def _plain(value: Any) -> Any:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "tolist"):  # NumPy scalars and arrays
        return value.tolist()
    raise TypeError(f"{value!r} cannot be a config value")


def _goal(g: Any) -> dict:
    if isinstance(g, str):
        return {"formula": g}
    if isinstance(g, dict):
        return dict(g)
    raise TypeError(f"a goal is a dict like {{'formula': ..., 'reward': ...}} or a formula string, not {g!r}")


def overrides(kind: str, kwargs: dict) -> str:
    """The keyword arguments as a JSON document of config sections.

    Every keyword is a key of ``[environment]`` (``map=``, ``commands=``, ``laser={...}``,
    ...), except ``goals`` (the ``[[goals]]`` tables: dicts, or formula strings),
    ``max_steps`` (``training.max_steps``, the step limit that truncates episodes), and
    the whole sections ``agent``, ``training`` and ``evaluation`` given as dicts. For
    TurtleBot3 ``beams=N`` is ``environment.laser.beams`` and ``reward="db"``/``"db_v"``
    is ``environment.reward.kind``.
    """
    doc: dict = {}
    env: dict = {}
    for key, value in kwargs.items():
        if key == "goals":
            doc["goals"] = [_goal(g) for g in value]
        elif key == "max_steps":
            doc.setdefault("training", {})["max_steps"] = value
        elif key in ("agent", "training", "evaluation") and isinstance(value, dict):
            doc.setdefault(key, {}).update(value)
        elif key == "environment" and isinstance(value, dict):
            env.update(value)
        elif kind == "diffdrive" and key == "beams":
            env.setdefault("laser", {})["beams"] = value
        elif kind == "diffdrive" and key == "reward" and isinstance(value, str):
            env.setdefault("reward", {})["kind"] = value
        else:
            env[key] = value
    if env:
        doc["environment"] = env
    return json.dumps(doc, default=_plain)
