"""`consjump train low`: the AMP skill policy (AMPPPO on rsl_rl's runner) on LowLevelEnv with the motion library
as reference data and as a source of initial states. Run folder: logs/low/<YYYY-mm-dd_HH-MM-SS>_<name>/."""

from __future__ import annotations

import copy
import dataclasses
import functools
import os

import torch

from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.low_level import LowLevelEnv
from consjump.motions import MotionLibrary
from consjump.motions.synth import SYNTH_VERSION
from consjump.training.amp import amp_runner_cfg
from consjump.training.checkpoints import AtomicOnPolicyRunner
from consjump.training.runs import (add_common_train_args, launch_ranks, learn, resume_checkpoint,
                                    runner_cfg_from_args, start_run_dir)

LOG_ROOT = os.path.join("logs", "low")


def low_runner_cfg(num_envs: int) -> dict:
    """AMP runner config; the replay buffer holds ~5 iterations of policy pairs (at most 1e6). Checkpoints leave
    out the replay buffer (it refills within those 5 iterations after a resume; a full one would add ~344 MB)
    and the discriminator's Adam moments, so that a resumable checkpoint (~7 MB) can be committed."""
    cfg = amp_runner_cfg()
    amp = cfg["algorithm"]["amp_cfg"]
    amp["replay_buffer_capacity"] = int(min(1_000_000, max(10_000, 5 * num_envs * cfg["num_steps_per_env"])))
    amp["save_replay_buffer"] = False
    amp["save_discriminator_optimizer"] = False
    return cfg


def train_low(env_cfg: LowLevelEnvConfig, runner_cfg: dict, iterations: int, *, motions: str | None = None,
              reference_init: float = 0.5, log_root: str = LOG_ROOT, run_name: str = "",
              resume_from: str | None = None, action_std: list[float] | None = None) -> str | None:
    """Train (or resume from a checkpoint into a new run folder); returns the run folder (None on ranks > 0 of a
    multi-GPU run, which write nothing). env_cfg.sim holds this process's device and seed."""
    if iterations <= 0:
        raise ValueError(f"--max-iterations must be positive, got {iterations}")
    if resume_from is not None and not os.path.isfile(resume_from):
        raise FileNotFoundError(f"checkpoint to resume not found: {resume_from}")
    env_cfg.validate()
    torch.manual_seed(env_cfg.sim.seed)
    env = LowLevelEnv(env_cfg)
    library = MotionLibrary.load(motions, device=env.device, seed=env_cfg.sim.seed)
    source = motions or f"built-in, synthesis version {SYNTH_VERSION}, seed {env_cfg.sim.seed}"
    env.set_reference_init(library.sample_frames, reference_init, seed=env_cfg.sim.seed)
    runner_cfg = copy.deepcopy(runner_cfg)
    # a_S lives in the env config with a_T and a_R; the env returns a_T task + a_R regularisation, AMPPPO adds it
    runner_cfg["algorithm"]["amp_cfg"]["style_reward_coef"] = env_cfg.rewards.style_ratio
    run_dir = start_run_dir(log_root, run_name,
                            {"env": dataclasses.asdict(env_cfg), "runner": runner_cfg, "motions": source,
                             "motion_clips": library.names, "reference_init": reference_init,
                             "resumed_from": resume_from, "reset_action_std": action_std,
                             "max_iterations": iterations})
    runner = AtomicOnPolicyRunner(env, runner_cfg, log_dir=run_dir, device=str(env.device))
    gen = torch.Generator(device=env.device).manual_seed(env_cfg.sim.seed + 1)
    runner.alg.set_reference_sampler(functools.partial(library.sample_amp_pairs, dt=env.control_dt, generator=gen))
    learn(runner, run_dir, iterations, resume_from, action_std)
    return run_dir


def add_train_low_args(p) -> None:
    p.add_argument("--motions", default=None, help="motion folder/file (default: the built-in library)")
    p.add_argument("--reference-init", type=float, default=0.5, help="share of episodes started from motion frames")
    add_common_train_args(p, LOG_ROOT, "env config override, e.g. rewards.task_ratio=0.8")


def run_train_low(args) -> int:
    if (code := launch_ranks(args)) is not None:
        return code
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs, cfg.sim.device, cfg.sim.seed = args.num_envs, args.device, args.seed
    apply_overrides(cfg, args.set)
    resume_from = resume_checkpoint(args)
    runner_cfg = runner_cfg_from_args(low_runner_cfg(cfg.sim.num_envs), args)
    run_dir = train_low(cfg, runner_cfg, args.max_iterations, motions=args.motions,
                        reference_init=args.reference_init, log_root=args.log_root, run_name=args.run_name,
                        resume_from=resume_from, action_std=args.reset_action_std)
    if run_dir is not None:
        print(f"run folder: {run_dir}")
    return 0
