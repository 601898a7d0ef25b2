"""Gymnasium spaces from the Rust side's plain description of an environment's spaces."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def observation_space(desc: dict) -> spaces.Space:
    """``Box`` of the features, or ``Dict(features=Box, automata=MultiDiscrete)`` with goals."""
    low = np.asarray(desc["features_low"], dtype=np.float32)
    high = np.asarray(desc["features_high"], dtype=np.float32)
    features = spaces.Box(low=low, high=high, dtype=np.float32)
    if not desc["automata"]:
        return features
    automata = spaces.MultiDiscrete(np.asarray(desc["automata"], dtype=np.int64))
    return spaces.Dict({"features": features, "automata": automata})


def action_space(desc: dict) -> spaces.Space:
    """``Discrete(n)`` or a float32 ``Box``."""
    a = desc["action"]
    if a["kind"] == "discrete":
        return spaces.Discrete(int(a["n"]))
    return spaces.Box(
        low=np.asarray(a["low"], dtype=np.float32),
        high=np.asarray(a["high"], dtype=np.float32),
        dtype=np.float32,
    )
