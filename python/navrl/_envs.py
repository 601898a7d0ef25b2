"""The Gymnasium environments ``navrl/Sapientino-v0`` and ``navrl/TurtleBot3-v0``."""

from __future__ import annotations

from typing import Any

import gymnasium

from . import _config, _spaces
from ._navrl import _Env


class NavrlEnv(gymnasium.Env):
    """A navrl environment, built by the same Rust code as ``navrl train`` from a run config.

    Args:
        config: a TOML run config (path) or a dict of its sections (``environment``,
            ``goals``, ``training``, ...). Default: for Sapientino the embedded three-colour
            task, for TurtleBot3 every default (the training map, DB-V reward, 24 beams).
        render_mode: ``None`` or ``"rgb_array"`` (navrl's own picture of the episode so far).
        counterfactuals: put the temporal-goal wrapper's counterfactual transitions in
            ``info["counterfactuals"]`` (one dict per joint automaton state).
        evaluation: build the evaluation environment (``evaluation.noise`` applies).
        **kwargs: config keys over ``config`` (see ``navrl._config.overrides``): keys of
            ``[environment]`` such as ``map=`` and ``commands=``, ``goals=[{"formula": ...,
            "reward": ...}]``, ``max_steps=``, and for TurtleBot3 ``beams=`` and
            ``reward="db_v"``. A key the config does not have raises ``navrl.InputError``
            naming it.

    Observations: the feature ``Box``; with temporal goals ``Dict(features=Box,
    automata=MultiDiscrete)`` (see ``navrl.wrappers.FlattenAutomata`` for one ``Box``).
    ``info``: ``labels`` (frozenset of the propositions true now), ``success`` (where the
    environment knows it), ``collision`` (TurtleBot3), ``counterfactuals`` (when asked).
    Episodes end with ``terminated`` (goal reached or failed for good, crash) or
    ``truncated`` (the ``max_steps`` limit), exactly one reason each. ``reset(options=
    {"episode": i})`` starts stored evaluation episode ``i`` (a navigation map's pair), as
    ``navrl eval`` does.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    _kind = ""

    def __init__(
        self,
        config: Any = None,
        *,
        render_mode: str | None = None,
        counterfactuals: bool = False,
        evaluation: bool = False,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: navrl environments render 'rgb_array'")
        path, cfg = _config.config_arg(config)
        self._env = _Env(
            self._kind,
            path,
            cfg,
            _config.overrides(self._kind, kwargs),
            bool(counterfactuals),
            bool(evaluation),
            render_mode == "rgb_array",
        )
        desc = self._env.spaces()
        self.observation_space = _spaces.observation_space(desc)
        self.action_space = _spaces.action_space(desc)
        self.render_mode = render_mode
        #: Proposition names (what ``info["labels"]`` draws from).
        self.propositions = self._env.propositions
        #: The step limit after which episodes are truncated (``training.max_steps``).
        self.max_steps = self._env.max_steps

    @property
    def config_toml(self) -> str:
        """The resolved config as TOML (what ``navrl train`` writes as ``config.toml``)."""
        return self._env.config_toml

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode = None
        if options:
            unknown = set(options) - {"episode"}
            if unknown:
                raise ValueError(f"reset options {sorted(unknown)}: navrl environments take only 'episode'")
            episode = options.get("episode")
        return self._env.reset(seed, episode)

    def step(self, action):
        return self._env.step(action)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._env.render()


class SapientinoEnv(NavrlEnv):
    """``navrl/Sapientino-v0``: the Sapientino grid with temporal goals (see ``NavrlEnv``)."""

    _kind = "sapientino"


class TurtleBot3Env(NavrlEnv):
    """``navrl/TurtleBot3-v0``: a TurtleBot3 Burger with a laser on a navigation map (see
    ``NavrlEnv``); goals optional."""

    _kind = "diffdrive"
