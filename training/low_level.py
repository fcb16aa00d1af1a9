"""`consjump train low`: the AMP skill policy (AMPPPO on rsl_rl's runner) on LowLevelEnv with the motion library
as reference data and as a source of initial states; with --under-gate, on LowUnderGateEnv, under the commands of a
frozen gate policy in front of gates. Run folder: logs/low/<YYYY-mm-dd_HH-MM-SS>_<name>/."""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
import sys

import torch

from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.gate_env import GateEnvConfig, load_high_level_policy, restore_policy_interface
from consjump.envs.low_level import LowLevelEnv
from consjump.envs.low_under_gate import LowUnderGateEnv
from consjump.motions import MotionLibrary
from consjump.motions.synth import SYNTH_VERSION
from consjump.policy import torch_device
from consjump.training.amp import amp_runner_cfg
from consjump.training.checkpoints import AtomicOnPolicyRunner, load_checkpoint
from consjump.training.runs import (add_common_train_args, check_resume_options, launch_ranks, learn,
                                    resume_checkpoint, runner_cfg_from_args, settings_changed_since, start_run_dir)

LOG_ROOT = os.path.join("logs", "low")
# Per low-level step with robot-gate contact under --under-gate. Our choice: about what full tracking pays a step
# (0.8 x (1.0 + 0.5)), so a front-leg strike of ~9 steps (TRAINING.md, session 43) costs ~7 steps of running.
GATE_CONTACT_WEIGHT = -1.0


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
              resume_from: str | None = None, action_std: list[float] | None = None,
              under_gate: str | None = None, gate_contact_weight: float = GATE_CONTACT_WEIGHT,
              gate_success_weight: float = 0.0, plain_share: float = 0.0,
              fresh_critic: bool = False, critic_warmup: int = 0, frozen_normalizer: bool = False) -> str | None:
    """Train (or resume from a checkpoint into a new run folder); returns the run folder (None on ranks > 0 of a
    multi-GPU run, which write nothing). env_cfg.sim holds this process's device and seed. under_gate: a gate
    policy checkpoint; the low level then learns under its commands, with gate_contact_weight per contact step and
    gate_success_weight per gate episode that ends in success, while a plain_share of the worlds runs the plain task
    with their gates parked (LowUnderGateEnv).
    fresh_critic: keep the actor and discriminator of resume_from, start the critic anew (a plain low level's
    critic under the gate, whose critic also sees o_H); critic_warmup: iterations that train the critic alone first;
    frozen_normalizer: the actor's observation normaliser stays as resume_from left it (freeze_actor_normalizer)."""
    if iterations <= 0:
        raise ValueError(f"--max-iterations must be positive, got {iterations}")
    if resume_from is not None and not os.path.isfile(resume_from):
        raise FileNotFoundError(f"checkpoint to resume not found: {resume_from}")
    check_resume_options(resume_from, fresh_critic, critic_warmup, frozen_normalizer)
    if plain_share and under_gate is None:
        raise ValueError(f"--plain-share {plain_share} needs --under-gate: without it every world runs the plain task")
    env_cfg.validate()
    if resume_from is not None and (changed := settings_changed_since(resume_from, dataclasses.asdict(env_cfg))):
        print(f"train low: {resume_from} was trained under other settings; this run uses (--set keeps the "
              f"recorded ones):\n  " + "\n  ".join(changed), file=sys.stderr)
    torch.manual_seed(env_cfg.sim.seed)
    env = (LowLevelEnv(env_cfg) if under_gate is None
           else under_gate_env(env_cfg, under_gate, gate_contact_weight, gate_success_weight, plain_share))
    if resume_from is not None and not fresh_critic:
        _check_critic_size(resume_from, env.get_observations()["critic"].shape[-1], under_gate is not None)
    library = MotionLibrary.load(motions, device=env.device, seed=env_cfg.sim.seed)
    source = motions or f"built-in, synthesis version {SYNTH_VERSION}, seed {env_cfg.sim.seed}"
    env.set_reference_init(library.sample_frames, reference_init, seed=env_cfg.sim.seed)
    runner_cfg = copy.deepcopy(runner_cfg)
    # a_S lives in the env config with a_T and a_R; the env returns a_T task + a_R regularisation, AMPPPO adds it
    runner_cfg["algorithm"]["amp_cfg"]["style_reward_coef"] = env_cfg.rewards.style_ratio
    run_dir = start_run_dir(log_root, run_name,
                            {"env": dataclasses.asdict(env_cfg), "runner": runner_cfg, "motions": source,
                             "under_gate": None if under_gate is None else _under_gate_record(env, under_gate),
                             "motion_clips": library.names, "reference_init": reference_init,
                             "resumed_from": resume_from, "reset_action_std": action_std, "fresh_critic": fresh_critic,
                             "critic_warmup": critic_warmup, "frozen_actor_normalizer": frozen_normalizer,
                             "max_iterations": iterations})
    runner = AtomicOnPolicyRunner(env, runner_cfg, log_dir=run_dir, device=str(env.device))
    gen = torch.Generator(device=env.device).manual_seed(env_cfg.sim.seed + 1)
    runner.alg.set_reference_sampler(functools.partial(library.sample_amp_pairs, dt=env.control_dt, generator=gen))
    learn(runner, run_dir, iterations, resume_from, action_std, fresh_critic, critic_warmup, frozen_normalizer)
    return run_dir


def under_gate_env(env_cfg: LowLevelEnvConfig, high_checkpoint: str, gate_contact_weight: float,
                   gate_success_weight: float, plain_share: float):
    """LowUnderGateEnv with the gate policy's interface (offset, limits, o_H) from the config beside it."""
    if not os.path.isfile(high_checkpoint):
        raise FileNotFoundError(f"--under-gate: gate policy checkpoint not found: {high_checkpoint}")
    cfg = GateEnvConfig(low=copy.deepcopy(env_cfg))
    restore_policy_interface(cfg, high_checkpoint)
    high = load_high_level_policy(high_checkpoint, device=torch_device(env_cfg.sim.device),
                                  gate_distance_obs=cfg.gate_distance_obs)
    return LowUnderGateEnv(cfg, high, gate_contact_weight, gate_success_weight, plain_share)


def _check_critic_size(checkpoint: str, critic_dim: int, under_gate: bool) -> None:
    """Refuse, before a run folder is made, a checkpoint whose critic sees other inputs than this task's (a plain
    low level's lacks o_H under the gate; one fine-tuned under the gate, as the shipped one, has it in the plain
    task) unless --fresh-critic says so."""
    try:
        load_checkpoint(checkpoint, {"critic": critic_dim}, map_location="cpu")  # a GPU run's file on a CPU too
    except ValueError as e:
        task = ("Under --under-gate the critic also sees the gate task's o_H: take a plain low level"
                if under_gate else "Without --under-gate the critic sees no gate: take a low level fine-tuned under it")
        raise ValueError(f"{e} {task} with --fresh-critic.") from e


def _under_gate_record(env: LowUnderGateEnv, high_checkpoint: str) -> dict:
    """What the run config keeps of the gate task (its low-level part is the run's "env")."""
    gate_task = {k: v for k, v in dataclasses.asdict(env.cfg).items() if k != "low"}
    return {"gate_policy": os.path.abspath(high_checkpoint), "gate_contact_weight": env.gate_contact_weight,
            "gate_success_weight": env.gate_success_weight, "plain_share": env.plain_share, "gate_env": gate_task}


def add_train_low_args(p) -> None:
    p.add_argument("--motions", default=None, help="motion folder/file (default: the built-in library)")
    p.add_argument("--reference-init", type=float, default=None,
                   help="share of episodes started from motion frames (default 0.5; 0 with --under-gate, whose "
                        "gate policy learned from standing starts)")
    p.add_argument("--under-gate", default=None, metavar="GATE_CHECKPOINT",
                   help="fine-tune under this frozen gate policy's commands, in front of gates (give the low level "
                        "to fine-tune with --checkpoint)")
    p.add_argument("--gate-contact-weight", type=float, default=GATE_CONTACT_WEIGHT,
                   help=f"with --under-gate: reward per step in contact with the gate (default {GATE_CONTACT_WEIGHT})")
    p.add_argument("--gate-success-weight", type=float, default=0.0,
                   help="with --under-gate: reward in the step whose gate episode ends in success (passage, then the "
                        "run-out without a fall), which then ends the episode as a termination, not a time-out "
                        "(default 0)")
    p.add_argument("--plain-share", type=float, default=0.0,
                   help="with --under-gate: share of the worlds that run the plain task meanwhile, their gates parked "
                        "out of reach, so that the fine-tune keeps tracking the commands the gate policy never sends "
                        "(default 0)")
    add_common_train_args(p, LOG_ROOT, "env config override, e.g. rewards.task_ratio=0.8")


def run_train_low(args) -> int:
    if (code := launch_ranks(args)) is not None:
        return code
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs, cfg.sim.device, cfg.sim.seed = args.num_envs, args.device, args.seed
    apply_overrides(cfg, args.set)
    resume_from = resume_checkpoint(args)
    runner_cfg = runner_cfg_from_args(low_runner_cfg(cfg.sim.num_envs), args)
    reference_init = args.reference_init
    if reference_init is None:
        reference_init = 0.5 if args.under_gate is None else 0.0
    run_dir = train_low(cfg, runner_cfg, args.max_iterations, motions=args.motions, reference_init=reference_init,
                        log_root=args.log_root, run_name=args.run_name, resume_from=resume_from,
                        action_std=args.reset_action_std, under_gate=args.under_gate,
                        gate_contact_weight=args.gate_contact_weight,
                        gate_success_weight=args.gate_success_weight, plain_share=args.plain_share,
                        fresh_critic=args.fresh_critic,
                        critic_warmup=args.critic_warmup, frozen_normalizer=args.freeze_actor_normalizer)
    if run_dir is not None:
        print(f"run folder: {run_dir}")
    return 0
