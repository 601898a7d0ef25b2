"""Vector environments stepped in Rust: what ``gymnasium.make_vec("navrl/...", num_envs=N)``
returns."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _config, _spaces
from ._navrl import _VectorEnv


class NavrlVectorEnv(VectorEnv):
    """``num_envs`` navrl environments stepped together in Rust with the GIL released.

    Takes the keyword arguments of ``NavrlEnv`` (``config=``, ``map=``, ``goals=``, ...) and:

    Args:
        num_envs: how many environments.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (the default, as in Gymnasium) or
            ``SAME_STEP`` (the real final observation in ``info["final_obs"]``, the final
            step's info in ``info["final_info"]``, masks ``_final_obs``/``_final_info``).
        threads: worker threads for the batch (results are bit-identical for any count).
        copy: return copies of the result arrays (the default, like ``SyncVectorEnv``);
            ``False`` returns the preallocated arrays themselves, overwritten by the next
            call.

    In ``NEXT_STEP`` mode the step that ends an episode returns its real final observation
    (also for truncation), and the next step resets that environment (reward 0, flags false,
    its action ignored). ``info`` holds arrays: ``labels`` (uint64 bit sets over
    ``self.propositions``), ``success`` with mask ``_success`` (where known), and
    ``collision`` where the environment has that proposition.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    _kind = ""

    def __init__(
        self,
        num_envs: int = 1,
        config: Any = None,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        threads: int = 1,
        copy: bool = True,
        evaluation: bool = False,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError("navrl vector environments do not render; render single environments")
        mode = AutoresetMode(autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode {mode}: navrl supports NEXT_STEP and SAME_STEP")
        path, cfg = _config.config_arg(config)
        self._venv = _VectorEnv(
            self._kind,
            path,
            cfg,
            _config.overrides(self._kind, kwargs),
            int(num_envs),
            "next_step" if mode == AutoresetMode.NEXT_STEP else "same_step",
            int(threads),
            bool(evaluation),
        )
        self.num_envs = int(num_envs)
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.copy = copy
        desc = self._venv.spaces()
        self.single_observation_space = _spaces.observation_space(desc)
        self.single_action_space = _spaces.action_space(desc)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._discrete = desc["action"]["kind"] == "discrete"
        self._goals = bool(desc["automata"])
        #: Proposition names: bit ``i`` of ``info["labels"]`` is ``propositions[i]``.
        self.propositions = self._venv.propositions
        self._collision = self.propositions.index("collision") if "collision" in self.propositions else None
        self._b = self._venv.buffers()

    def _obs(self, features, automata):
        if self.copy:
            features = features.copy()
            automata = automata.copy()
        if self._goals:
            return {"features": features, "automata": automata}
        return features

    def _infos(self, labels, success) -> dict:
        infos: dict = {"labels": labels.copy(), "_labels": np.ones(self.num_envs, dtype=bool)}
        known = success >= 0
        if known.any():
            infos["success"] = success == 1
            infos["_success"] = known
        if self._collision is not None:
            infos["collision"] = (labels >> np.uint64(self._collision)) & np.uint64(1) == 1
            infos["_collision"] = np.ones(self.num_envs, dtype=bool)
        return infos

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        super().reset(seed=int(seed) if isinstance(seed, (int, np.integer)) else None)
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [None if s is None else int(s) for s in seed]
        mask = None
        if options:
            unknown = set(options) - {"reset_mask"}
            if unknown:
                raise ValueError(f"reset options {sorted(unknown)}: navrl vector environments take only 'reset_mask'")
            if options.get("reset_mask") is not None:
                mask = np.ascontiguousarray(options["reset_mask"], dtype=bool)
        self._venv.reset(seeds, mask)
        b = self._b
        return self._obs(b["features"], b["automata"]), self._infos(b["labels"], b["success"])

    def step(self, actions):
        if self._discrete:
            a = np.ascontiguousarray(actions, dtype=np.int64).reshape(self.num_envs)
        else:
            a = np.ascontiguousarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        self._venv.step(a)
        b = self._b
        obs = self._obs(b["features"], b["automata"])
        rewards, terminated, truncated = b["rewards"], b["terminated"], b["truncated"]
        if self.copy:
            rewards, terminated, truncated = rewards.copy(), terminated.copy(), truncated.copy()
        infos = self._infos(b["labels"], b["success"])
        has_final = b["has_final"]
        if has_final.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(has_final):
                f = b["final_features"][i].copy()
                final[i] = {"features": f, "automata": b["final_automata"][i].copy()} if self._goals else f
            infos["final_obs"] = final
            infos["_final_obs"] = has_final.copy()
            final_info = self._infos(b["final_labels"], b["final_success"])
            for key in list(final_info):
                if key.startswith("_"):
                    final_info[key] = final_info[key] & has_final
            infos["final_info"] = final_info
            infos["_final_info"] = has_final.copy()
        return obs, rewards, terminated, truncated, infos


class SapientinoVectorEnv(NavrlVectorEnv):
    """``gymnasium.make_vec("navrl/Sapientino-v0", num_envs=N)``."""

    _kind = "sapientino"


class TurtleBot3VectorEnv(NavrlVectorEnv):
    """``gymnasium.make_vec("navrl/TurtleBot3-v0", num_envs=N)``."""

    _kind = "diffdrive"
