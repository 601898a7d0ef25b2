"""The Gymnasium environments: check_env, configs, seeds, termination, info, rendering."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import navrl
from navrl.wrappers import FlattenAutomata

TWO_GOALS = [
    {"formula": "<!red*; red>end", "reward": 1.0},
    {"formula": "<!blue*; blue>end", "reward": 2.0},
]

CONFIGS = [
    ("navrl/Sapientino-v0", {}),
    ("navrl/Sapientino-v0", {"map": "report-map1", "goals": ["<!red*; red>end"], "max_steps": 30}),
    ("navrl/Sapientino-v0", {"map": "report-map3", "commands": "continuous", "goals": TWO_GOALS}),
    ("navrl/TurtleBot3-v0", {}),
    ("navrl/TurtleBot3-v0", {"map": "clutter", "beams": 36, "reward": "db", "max_steps": 50}),
    ("navrl/TurtleBot3-v0", {"goals": [{"formula": "F(kitchen)", "logic": "ltlf", "reward": 1.0}], "max_steps": 40}),
]


def unwrapped(env):
    return env.unwrapped


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_check_env(env_id, kwargs):
    env = gymnasium.make(env_id, **kwargs)
    check_env(unwrapped(env), skip_render_check=True)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS[:2] + CONFIGS[3:4])
def test_check_env_with_rendering_and_flattening(env_id, kwargs):
    env = gymnasium.make(env_id, render_mode="rgb_array", **kwargs)
    check_env(env.unwrapped)
    env.reset(seed=1)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.shape[1] > 100
    assert frame.std() > 0, "a picture, not a blank"
    check_env(FlattenAutomata(env.unwrapped), skip_render_check=True)


def test_spaces():
    sap = gymnasium.make("navrl/Sapientino-v0")
    assert isinstance(sap.observation_space, gymnasium.spaces.Dict)
    assert isinstance(sap.observation_space["automata"], gymnasium.spaces.MultiDiscrete)
    assert isinstance(sap.action_space, gymnasium.spaces.Discrete)
    tb = gymnasium.make("navrl/TurtleBot3-v0", beams=24)
    assert isinstance(tb.observation_space, gymnasium.spaces.Box), "no goals: a plain Box"
    assert tb.observation_space.shape[0] >= 24
    assert isinstance(tb.action_space, gymnasium.spaces.Box)
    flat = FlattenAutomata(sap)
    obs, _ = flat.reset(seed=0)
    n_feat = sap.observation_space["features"].shape[0]
    assert obs.shape == (n_feat + int(sap.observation_space["automata"].nvec.sum()),)
    assert obs[n_feat:].sum() == 1.0, "one one-hot per automaton"


def test_seeded_resets_and_trajectories_are_reproducible():
    def rollout(seed):
        env = gymnasium.make("navrl/TurtleBot3-v0", max_steps=30)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(30):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, [r, term, trunc]))
            if term or trunc:
                break
        return np.concatenate(out)

    np.testing.assert_array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_terminated_and_truncated_follow_gymnasium():
    # Grid commands on report-map1: red is reached by a short fixed path; beep there.
    env = gymnasium.make("navrl/Sapientino-v0", map="report-map1", goals=["<!red*; red>end"], max_steps=5)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(0)
        steps += 1
        if term or trunc:
            break
    assert steps == 5 and trunc and not term, "the step limit truncates"
    with pytest.raises(navrl.RunError, match="reset"):
        env.unwrapped.step(0)
    env.reset(seed=0)
    _, _, term, trunc, _ = env.step(0)
    assert not term and not trunc


def test_info_has_labels_success_collision_and_counterfactuals():
    env = gymnasium.make("navrl/Sapientino-v0", counterfactuals=True)
    _, info = env.reset(seed=0)
    assert isinstance(info["labels"], frozenset)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert set(info["labels"]) <= set(env.unwrapped.propositions)
    assert "success" in info
    cfs = info["counterfactuals"]
    # One per joint automaton state the wrapper can be in mid-episode (not accepting, not sink).
    assert 1 <= len(cfs) <= int(np.prod(env.observation_space["automata"].nvec))
    assert {"automata", "next_automata", "reward", "terminated"} <= set(cfs[0])
    tb = gymnasium.make("navrl/TurtleBot3-v0", max_steps=10)
    tb.reset(seed=0)
    _, _, _, _, info = tb.step(tb.action_space.sample())
    assert info["collision"] in (True, False)
    assert "collision" in tb.unwrapped.propositions
    assert "counterfactuals" not in info


def test_bad_keys_and_values_name_the_key(tmp_path):
    with pytest.raises(navrl.InputError, match="colour_count"):
        gymnasium.make("navrl/Sapientino-v0", colour_count=3)
    with pytest.raises(navrl.InputError, match="beams"):
        gymnasium.make("navrl/TurtleBot3-v0", beams=0)
    with pytest.raises(navrl.InputError, match="map"):
        gymnasium.make("navrl/TurtleBot3-v0", map="no-such-map")
    with pytest.raises(navrl.InputError, match="formula"):
        gymnasium.make("navrl/Sapientino-v0", goals=["F(red &"])
    with pytest.raises(navrl.InputError, match="kind"):
        gymnasium.make("navrl/TurtleBot3-v0", config={"environment": {"kind": "sapientino"}})
    with pytest.raises(navrl.InputError, match="cannot read"):
        gymnasium.make("navrl/Sapientino-v0", config=tmp_path / "missing.toml")
    env = gymnasium.make("navrl/Sapientino-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside the action space"):
        env.unwrapped.step(99)


MISSION = [{"formula": "F(kitchen & F charger)", "logic": "ltlf", "reward": 10.0, "discount": 1.0}]


def test_mission_progress_reward_takes_its_metric_and_discount():
    def returns(reward):
        env = gymnasium.make("navrl/TurtleBot3-v0", goals=MISSION, max_steps=60, reward=reward)
        out = []
        for seed in range(3):
            env.reset(seed=seed)
            env.action_space.seed(seed)
            total = 0.0
            for _ in range(60):
                _, r, term, trunc, _ = env.step(env.action_space.sample())
                total += r
                if term or trunc:
                    break
            out.append(total)
        env.close()
        return np.array(out)

    base = {"kind": "db", "progress_discount": 1.0}
    straight = returns(base)
    geodesic = returns({**base, "progress_metric": "geodesic"})
    assert np.isfinite(geodesic).all()
    assert not np.allclose(straight, geodesic), "the metric reaches the progress term"
    with pytest.raises(navrl.InputError, match="progress_metric"):
        gymnasium.make("navrl/TurtleBot3-v0", goals=MISSION, reward={"progress_metric": "manhattan"})
    with pytest.raises(navrl.InputError, match="progress_discount"):
        gymnasium.make("navrl/TurtleBot3-v0", goals=MISSION, reward={"progress_discount": 1.5})


def test_config_file_and_dict_agree(repo):
    path = repo / "configs" / "one-colour-grid-qlearning.toml"
    a = gymnasium.make("navrl/Sapientino-v0", config=path)
    b = gymnasium.make(
        "navrl/Sapientino-v0",
        config={"environment": {"map": "report-map1", "commands": "grid"}, "goals": [{"formula": "<!red*; red>end"}]},
        max_steps=200,
    )
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    np.testing.assert_array_equal(oa["features"], ob["features"])
    assert a.unwrapped.max_steps == b.unwrapped.max_steps == 200
    # Keywords override the file.
    c = gymnasium.make("navrl/Sapientino-v0", config=path, max_steps=7)
    assert c.unwrapped.max_steps == 7


def test_movers_exposure_example_counts_hits_on_a_motionless_robot():
    """python/examples/movers_exposure.py: a robot with zero wheel speeds is hit by fast movers
    within a long enough time on some starts, and by no mover when there are none."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    import movers_exposure

    def env(count):
        return gymnasium.make("navrl/TurtleBot3-v0", evaluation=True, config={
            "environment": {"map": "rooms", "movers": {
                "from_map": True, "random": count, "radius": 0.2, "speed": 0.8,
                "speed_max": 1.0}},
            "training": {"max_steps": 2001},
        })

    hits = movers_exposure.first_hits(env(4), 10, 2000)
    assert len(hits) == 10 and any(h is not None for h in hits), hits
    assert all(h is None or 1 <= h <= 2000 for h in hits)
    assert movers_exposure.first_hits(env(0), 3, 300) == [None, None, None]
