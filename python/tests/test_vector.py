"""Vector environments stepped in Rust: Gymnasium 1.x autoreset, final observations,
bootstrapping on truncation, threads, seeds; checked against Gymnasium's own SyncVectorEnv
over navrl's single environment."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import navrl  # noqa: F401 - registers the environments

N = 4
CASES = [
    ("navrl/Sapientino-v0", {"map": "report-map1", "goals": ["<!red*; red>end"], "max_steps": 12}),
    ("navrl/Sapientino-v0", {"max_steps": 15}),
    ("navrl/TurtleBot3-v0", {"max_steps": 15}),
]


def as_tuple(obs):
    if isinstance(obs, dict):
        return np.concatenate([obs["features"].ravel(), obs["automata"].ravel().astype(np.float64)])
    return np.asarray(obs, dtype=np.float64).ravel()


def final_obs_rows(infos, n):
    """The final observations of a SAME_STEP info, as flat rows (None where absent)."""
    rows = [None] * n
    if "final_obs" in infos:
        for i in np.flatnonzero(infos["_final_obs"]):
            rows[i] = as_tuple(infos["final_obs"][i])
    return rows


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_matches_sync_vector_env(env_id, kwargs, mode):
    ours = gymnasium.make_vec(env_id, num_envs=N, autoreset_mode=mode, **kwargs)
    assert isinstance(ours, gymnasium.vector.VectorEnv)
    assert ours.metadata["autoreset_mode"] == mode
    ref = SyncVectorEnv([lambda: gymnasium.make(env_id, **kwargs) for _ in range(N)], autoreset_mode=mode)
    assert ours.single_observation_space == ref.single_observation_space
    assert ours.single_action_space == ref.single_action_space
    o1, _ = ours.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    np.testing.assert_array_equal(as_tuple(o1), as_tuple(o2))
    ref.action_space.seed(5)
    dones = 0
    for _ in range(40):
        a = ref.action_space.sample()
        r1 = ours.step(a)
        r2 = ref.step(a)
        np.testing.assert_array_equal(as_tuple(r1[0]), as_tuple(r2[0]))
        for k in (1, 2, 3):
            np.testing.assert_array_equal(r1[k], r2[k])
        for x, y in zip(final_obs_rows(r1[4], N), final_obs_rows(r2[4], N)):
            assert (x is None and y is None) or np.array_equal(x, y)
        if mode == AutoresetMode.SAME_STEP:
            np.testing.assert_array_equal(r1[4].get("_final_obs", np.zeros(N, bool)), r2[4].get("_final_obs", np.zeros(N, bool)))
        dones += int(np.sum(r1[2] | r1[3]))
    assert dones > 0, "some episodes ended, so autoreset was exercised"
    ours.close()
    ref.close()


def test_next_step_truncation_keeps_the_final_observation_for_bootstrapping():
    env = gymnasium.make_vec("navrl/TurtleBot3-v0", num_envs=2, max_steps=5)
    single = gymnasium.make("navrl/TurtleBot3-v0", max_steps=5)
    obs, _ = env.reset(seed=3)
    sobs, _ = single.reset(seed=3)
    action = np.zeros((2, 2), dtype=np.float32)
    for t in range(5):
        obs, rew, term, trunc, _ = env.step(action)
        sobs, srew, sterm, strunc, _ = single.step(action[0])
    assert strunc and trunc[0] and not term[0]
    # The truncating step returns the real final observation (bootstrap from it) ...
    np.testing.assert_array_equal(obs[0], sobs)
    # ... and the next call resets (its generator going on, as Gymnasium's autoreset does):
    # reward 0, flags false, a fresh first observation.
    obs, rew, term, trunc, _ = env.step(action)
    first, _ = single.reset()
    np.testing.assert_array_equal(obs[0], first)
    assert rew[0] == 0 and not term[0] and not trunc[0]


def test_same_step_truncation_puts_the_final_observation_in_info():
    env = gymnasium.make_vec("navrl/TurtleBot3-v0", num_envs=2, max_steps=5, autoreset_mode="SameStep")
    single = gymnasium.make("navrl/TurtleBot3-v0", max_steps=5)
    env.reset(seed=3)
    single.reset(seed=3)
    action = np.zeros((2, 2), dtype=np.float32)
    for _ in range(5):
        obs, _, term, trunc, infos = env.step(action)
        sobs, *_ = single.step(action[0])
    assert trunc.all() and not term.any()
    assert infos["_final_obs"].all()
    np.testing.assert_array_equal(infos["final_obs"][0], sobs)
    assert infos["_final_info"].all() and "labels" in infos["final_info"]
    first, _ = single.reset()
    # The returned observation is already the next episode's first one.
    assert not np.array_equal(obs[0], sobs)
    assert obs.shape == (2, first.shape[0])


@pytest.mark.parametrize("env_id", ["navrl/Sapientino-v0", "navrl/TurtleBot3-v0"])
def test_threads_are_bit_identical(env_id):
    runs = []
    for threads in (1, 3):
        env = gymnasium.make_vec(env_id, num_envs=7, threads=threads, max_steps=10)
        env.action_space.seed(0)
        obs, _ = env.reset(seed=2)
        trace = [as_tuple(obs)]
        for _ in range(30):
            obs, r, te, tr, _ = env.step(env.action_space.sample())
            trace.append(np.concatenate([as_tuple(obs), r, te, tr]))
        runs.append(np.concatenate(trace))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_reset_mask_and_seed_lists():
    env = gymnasium.make_vec("navrl/TurtleBot3-v0", num_envs=3)
    a, _ = env.reset(seed=[1, 2, 3])
    b, _ = env.reset(seed=[1, None, 3])
    np.testing.assert_array_equal(a[0], b[0])
    before = b.copy()
    env.step(np.zeros((3, 2), dtype=np.float32))
    c, _ = env.reset(seed=[1, 2, 3], options={"reset_mask": np.array([True, False, False])})
    np.testing.assert_array_equal(c[0], a[0])
    assert not np.array_equal(c[1], before[1]), "unmasked rows keep their stepped observation"


def test_copy_false_returns_the_live_buffers_and_infos_are_arrays():
    env = gymnasium.make_vec("navrl/Sapientino-v0", num_envs=3, copy=False)
    obs, infos = env.reset(seed=0)
    feats = obs["features"]
    env.step(np.zeros(3, dtype=np.int64))
    obs2, _, _, _, infos = env.step(np.ones(3, dtype=np.int64))
    assert obs2["features"] is feats
    assert infos["labels"].dtype == np.uint64 and infos["labels"].shape == (3,)
    assert infos["_labels"].all()


def test_bad_actions_and_options_raise_value_errors():
    env = gymnasium.make_vec("navrl/Sapientino-v0", num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside the action space"):
        env.step(np.array([0, 99]))
    with pytest.raises(ValueError):
        env.step(np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="autoreset_mode"):
        gymnasium.make_vec("navrl/Sapientino-v0", num_envs=2, autoreset_mode=AutoresetMode.DISABLED)
