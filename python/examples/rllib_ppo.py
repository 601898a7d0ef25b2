"""RLlib's PPO on navrl's Sapientino through ``register_env``.

For users who want RLlib's algorithms and its distributed env runners on navrl's
environments: the environment is navrl's Gymnasium env ``navrl/Sapientino-v0`` (Rust
underneath, registered when ``navrl`` is imported; the embedded three-colour grid task by
default, any run config through ``env_config={"config": PATH}``), its automaton state one-hot
beside the features (``navrl.wrappers.FlattenAutomata``); everything else is stock RLlib (new
API stack, torch).

    pip install -r python/requirements-ray.txt "ray[rllib]==2.61.0" torch
    python python/examples/rllib_ppo.py --iterations 40 --env-runners 1

Prints one line per training iteration (mean episode return and length of the env runners'
episodes) and saves the trained algorithm under ``--out``. Versions that work together:
ray[rllib] 2.61.0 pins gymnasium 1.2.2 (``pip install "ray[rllib]"`` installs it); torch
2.x (CPU is enough).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

ENV_ID = "navrl/Sapientino-v0"
RLLIB_ENV = "navrl-sapientino"


def make_env(env_config: dict[str, Any]):
    """One navrl Sapientino environment, as RLlib's env runners build it."""
    import gymnasium as gym

    import navrl  # registers navrl/Sapientino-v0

    # The automaton state travels beside the features (a Dict observation): one flat vector,
    # features then one-hot automaton states, for RLlib's MLP.
    return navrl.wrappers.FlattenAutomata(gym.make(ENV_ID, **dict(env_config)))


def ppo_config(
    env_config: dict[str, Any] | None = None,
    *,
    env_runners: int = 0,
    batch: int = 4000,
    minibatch: int = 128,
    epochs: int = 10,
    hidden: tuple[int, ...] = (64, 64),
    seed: int = 1,
):
    """RLlib's PPO on navrl's Sapientino (``env_config`` goes to ``gymnasium.make``)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.tune.registry import register_env

    register_env(RLLIB_ENV, make_env)
    return (
        PPOConfig()
        .environment(RLLIB_ENV, env_config=env_config or {})
        .framework("torch")
        .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=1)
        .training(
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            train_batch_size_per_learner=batch,
            minibatch_size=minibatch,
            num_epochs=epochs,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=list(hidden)))
        .debugging(seed=seed)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--env-runners", type=int, default=1)
    ap.add_argument("--address", default=None, help="a Ray cluster (default: a local one)")
    ap.add_argument("--config", default=None, help="a navrl run config for the environment")
    ap.add_argument("--out", type=Path, default=Path("runs/rllib-ppo"))
    args = ap.parse_args()

    import ray

    ray.init(address=args.address, include_dashboard=False)
    env_config = {} if args.config is None else {"config": str(Path(args.config).resolve())}
    algo = ppo_config(env_config, env_runners=args.env_runners).build_algo()
    for i in range(1, args.iterations + 1):
        r = algo.train()
        runners = r.get("env_runners", {})
        print(
            f"iteration {i}: return {runners.get('episode_return_mean', float('nan')):.3f}, "
            f"length {runners.get('episode_len_mean', float('nan')):.1f}, "
            f"env steps {r.get('num_env_steps_sampled_lifetime', '?')}",
            flush=True,
        )
    path = algo.save(str(args.out.resolve()))
    print(f"saved: {getattr(path, 'checkpoint', path)}")
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
