"""Stable-Baselines3 runs on navrl's environments through the Gymnasium API (a smoke test:
2,000 PPO steps each, no learning claimed; python/examples/sb3_sapientino.py learns)."""

from __future__ import annotations

import gymnasium
import pytest

import navrl

sb3 = pytest.importorskip("stable_baselines3")


@pytest.mark.parametrize(
    ("env_id", "kwargs", "policy"),
    [
        ("navrl/Sapientino-v0", {"map": "report-map1", "goals": ["<!red*; red>end"], "max_steps": 100}, "MultiInputPolicy"),
        ("navrl/Sapientino-v0", {"max_steps": 100}, "flat"),
        ("navrl/TurtleBot3-v0", {"max_steps": 200}, "MlpPolicy"),
    ],
)
def test_ppo_runs_2000_steps(env_id, kwargs, policy):
    env = gymnasium.make(env_id, **kwargs)
    if policy == "flat":
        env, policy = navrl.wrappers.FlattenAutomata(env), "MlpPolicy"
    model = sb3.PPO(policy, env, n_steps=500, batch_size=100, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=2000)
    assert model.num_timesteps >= 2000
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action if env.action_space.shape else int(action))
