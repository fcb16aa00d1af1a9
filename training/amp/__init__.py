"""Adversarial motion priors on rsl_rl 5.5.1: AMPPPO, its discriminator and replay buffer, and the runner config.

Build a run::

    from consjump.training.amp import amp_runner_cfg
    from consjump.training.checkpoints import AtomicOnPolicyRunner

    runner = AtomicOnPolicyRunner(env, amp_runner_cfg(), log_dir=..., device=...)
    runner.alg.set_reference_sampler(motion_library_sampler)  # (n) -> (s, s_next), each (n, 43)
    runner.learn(num_iterations)

The env contract (observation groups "policy", "critic", "amp" and extras["amp_terminal"]) is in ``amp_ppo``.
"""

from __future__ import annotations

import copy
import dataclasses

from consjump.training.ppo_cfg import ppo_runner_cfg

from .amp_ppo import AMP_OBS_GROUP, AMP_TERMINAL_KEY, AMPPPO, AMPConfig, compose_reward
from .discriminator import Discriminator, gradient_penalty, lsgan_loss, style_reward_from_scores
from .replay_buffer import ReplayBuffer

__all__ = [
    "AMP_OBS_GROUP",
    "AMP_TERMINAL_KEY",
    "AMPConfig",
    "AMPPPO",
    "Discriminator",
    "ReplayBuffer",
    "amp_runner_cfg",
    "compose_reward",
    "gradient_penalty",
    "lsgan_loss",
    "style_reward_from_scores",
]


def _base_cfg() -> dict:
    """Low-level runner config: the shared PPO config with AMPPPO and AMP defaults (AMPConfig)."""
    cfg = ppo_runner_cfg(init_std=1.0)
    cfg["algorithm"]["class_name"] = "consjump.training.amp:AMPPPO"
    cfg["algorithm"]["amp_cfg"] = {**dataclasses.asdict(AMPConfig()), "hidden_dims": list(AMPConfig.hidden_dims)}
    return cfg


def _merge(base: dict, overrides: dict) -> dict:
    """Recursive update: a dict merges into a dict key by key, anything else replaces the value."""
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = copy.deepcopy(value)
    return base


def amp_runner_cfg(**overrides) -> dict:
    """rsl_rl 5.5.1 OnPolicyRunner config for the low-level AMP policy; nested dict overrides merge key by key.

    Example: ``amp_runner_cfg(num_steps_per_env=32, algorithm={"amp_cfg": {"style_reward_coef": 0.3}})``.
    """
    return _merge(_base_cfg(), overrides)
