"""Wrappers for agents that want one ``Box`` observation."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces


class FlattenAutomata(gymnasium.ObservationWrapper, gymnasium.utils.RecordConstructorArgs):
    """Turns ``Dict(features=Box, automata=MultiDiscrete)`` into one float32 ``Box``: the
    features followed by a one-hot vector per automaton (goal order). A plain ``Box``
    observation (no goals) passes through unchanged.

    >>> import gymnasium, navrl
    >>> env = navrl.wrappers.FlattenAutomata(gymnasium.make("navrl/Sapientino-v0"))
    >>> env.observation_space.shape  # doctest: +SKIP
    (9,)
    """

    def __init__(self, env: gymnasium.Env) -> None:
        gymnasium.utils.RecordConstructorArgs.__init__(self)
        gymnasium.ObservationWrapper.__init__(self, env)
        space = env.observation_space
        if isinstance(space, spaces.Box):
            self._nvec = None
            return
        if not (isinstance(space, spaces.Dict) and {"features", "automata"} <= set(space.spaces)):
            raise ValueError(f"FlattenAutomata needs a navrl observation space, not {space}")
        feat = space["features"]
        self._nvec = np.asarray(space["automata"].nvec, dtype=np.int64)
        self._offsets = np.concatenate([[0], np.cumsum(self._nvec)[:-1]]).astype(np.int64)
        n_one_hot = int(self._nvec.sum())
        self._dim = feat.shape[0]
        low = np.concatenate([feat.low, np.zeros(n_one_hot, dtype=np.float32)]).astype(np.float32)
        high = np.concatenate([feat.high, np.ones(n_one_hot, dtype=np.float32)]).astype(np.float32)
        self.observation_space = spaces.Box(low=low, high=high, dtype=np.float32)

    def observation(self, observation):
        if self._nvec is None:
            return observation
        out = np.zeros(self.observation_space.shape, dtype=np.float32)
        out[: self._dim] = observation["features"]
        out[self._dim + self._offsets + np.asarray(observation["automata"], dtype=np.int64)] = 1.0
        return out
