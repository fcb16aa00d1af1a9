"""Training of the high-level gate policy: plain PPO (rsl_rl 5.5.1, through AtomicOnPolicyRunner for atomic,
size-checked checkpoints) on GateEnv over a frozen low level. One run folder per run:
logs/high/<YYYY-mm-dd_HH-MM-SS>_<name>/ with model_<it>.pt, config.json (resolved) and TensorBoard events."""

from __future__ import annotations

import copy
import dataclasses
import math
import os

import torch

from consjump.envs.gate_env import GateEnv, GateEnvConfig
from consjump.policy import load_low_level_policy, torch_device
from consjump.training.checkpoints import AtomicOnPolicyRunner
from consjump.training.ppo_cfg import ppo_runner_cfg
from consjump.training.runs import check_resume_options, config_beside, learn, start_run_dir

LOG_ROOT = os.path.join("logs", "high")


def high_runner_cfg() -> dict:
    """Plain PPO with the low level's network shape and settings; a smaller initial std than the low level's,
    since the actions are commands in m/s and rad/s, not joint offsets."""
    return ppo_runner_cfg(init_std=0.5)


def recorded_reward_scale(checkpoint: str | os.PathLike) -> tuple[str | None, float]:
    """The rewards.scale a gate checkpoint was trained under, read from the config beside it, and that config's path
    (None where there is none). 1 where none is recorded: before the field existed (session 14) PPO got the
    rewards unscaled."""
    path, recorded = config_beside(checkpoint)
    return path, float(recorded.get("env", {}).get("rewards", {}).get("scale", 1.0))


def check_critic_scale(resume_from: str, scale: float) -> None:
    """Refuse to resume a critic trained under another rewards.scale: its values are off by the ratio, and the
    advantages they give mislead the actor until the critic catches up (session 40: session 10's critic, trained at
    scale 1, let the actor's noise grow from 0.11 to 0.6 and its success fall to 0 in 434 GPU iterations). A
    checkpoint without a config beside it cannot be checked."""
    path, trained = recorded_reward_scale(resume_from)
    if path is None:
        return
    if not math.isclose(trained, scale):
        raise ValueError(f"{resume_from}: its critic was trained at rewards.scale={trained} ({path}), this run uses "
                         f"{scale}; pass --fresh-critic to start the critic anew, or --set rewards.scale={trained}")


def train_high(
    low_checkpoint: str,
    env_cfg: GateEnvConfig,
    runner_cfg: dict,
    max_iterations: int,
    log_root: str = LOG_ROOT,
    run_name: str = "",
    resume_from: str | None = None,
    action_std: list[float] | None = None,
    fresh_critic: bool = False,
    critic_warmup: int = 0,
    frozen_normalizer: bool = False,
) -> str | None:
    """Train (or resume from a checkpoint into a new run folder); returns the run folder (None on ranks > 0 of a
    multi-GPU run, which write nothing). Ctrl-C or SIGTERM saves model_<it>.pt of the iteration reached before it
    stops. frozen_normalizer: the actor's observation normaliser stays as resume_from left it."""
    if max_iterations <= 0:
        raise ValueError(f"--max-iterations must be positive, got {max_iterations}")
    check_resume_options(resume_from, fresh_critic, critic_warmup, frozen_normalizer)
    if resume_from is not None and not os.path.isfile(resume_from):
        raise FileNotFoundError(f"checkpoint to resume not found: {resume_from}")
    if resume_from is not None and not fresh_critic:
        check_critic_scale(resume_from, env_cfg.rewards.scale)
    device = env_cfg.low.sim.device
    low_policy = load_low_level_policy(low_checkpoint, device=torch_device(device))
    torch.manual_seed(env_cfg.low.sim.seed)
    env = GateEnv(env_cfg, low_policy)
    runner_cfg = copy.deepcopy(runner_cfg)
    run_dir = start_run_dir(log_root, run_name,
                            {"env": dataclasses.asdict(env.cfg), "runner": runner_cfg,
                             "low_checkpoint": os.path.abspath(low_checkpoint), "resumed_from": resume_from,
                             "reset_action_std": action_std, "fresh_critic": fresh_critic,
                             "critic_warmup": critic_warmup, "frozen_actor_normalizer": frozen_normalizer,
                             "max_iterations": max_iterations})
    runner = AtomicOnPolicyRunner(env, runner_cfg, log_dir=run_dir, device=str(env.device))
    learn(runner, run_dir, max_iterations, resume_from, action_std, fresh_critic, critic_warmup, frozen_normalizer)
    return run_dir
