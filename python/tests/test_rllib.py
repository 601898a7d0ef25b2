"""One RLlib PPO training iteration on navrl/Sapientino-v0 (python/examples/rllib_ppo.py).

Skipped, with the reason, when ray[rllib] or torch is not installed (they are not in the
package's own requirements: ``pip install "ray[rllib]==2.61.0" torch``).
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib", reason="RLlib is not installed: pip install 'ray[rllib]==2.61.0'")
pytest.importorskip("torch", reason="RLlib's PPO needs torch: pip install torch")
pytest.importorskip("navrl", reason="the navrl package is not installed")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import rllib_ppo  # noqa: E402


def test_the_env_is_what_rllib_sees():
    env = rllib_ppo.make_env({})
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert math.isfinite(reward) and isinstance(terminated, bool) and isinstance(truncated, bool)


def test_one_ppo_iteration_trains_on_sapientino():
    import ray

    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=temp)
    try:
        algo = rllib_ppo.ppo_config(batch=400, minibatch=100, epochs=1).build_algo()
        try:
            r = algo.train()
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    assert r["num_env_steps_sampled_lifetime"] >= 400
    learner = r["learners"]["default_policy"]
    assert math.isfinite(learner["total_loss"]), learner
