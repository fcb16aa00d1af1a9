"""What the style reward asks for at each speed: a low-level checkpoint's own discriminator scores every reference
clip and the policy's gait at each commanded speed (TRAINING.md, session 9: the policy does not pace below 1.2 m/s).

usage: python benchmarks/amp_style_by_gait.py [CHECKPOINT] [--trials N] [--episode-s S] [--motions PATH]
       [--gap CLIP --gap-speed V [--top K]]
(defaults: the shipped checkpoints/low/policy.pt, 4 trials per speed, 6 s episodes, the built-in library).
Prints, per reference clip and per commanded v_x (w_z = 0, randomisation on), the mean discriminator score D and the
style reward max(0, 1 - 0.25 (D - 1)^2) of consecutive AMP-state pairs (control_dt apart), with the policy's lateral
and diagonal pair agreement beside it: if the reference paces score no higher than the policy's gait, the style
reward does not ask for a pace.
With --gap, it also ranks the AMP-state features by how far the policy's mean at --gap-speed lies from the clip's,
in the discriminator's own normalised units: where the policy's gait differs from the clip it is told from."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from consjump import amp_state
from consjump.envs.low_level import LowLevelEnv
from consjump.envs.sim import quiet_warp
from consjump.evaluation.low_level import LowEvalSuite, gait_statistics, rollout, steady_mask, suite_env_config
from consjump.motions.library import MotionLibrary
from consjump.policy import load_low_level_policy
from consjump.scenes.aliengo import FOOT_NAMES, JOINT_NAMES
from consjump.training.amp.amp_ppo import AMPConfig
from consjump.training.amp.discriminator import Discriminator, style_reward_from_scores
from consjump.training.checkpoints import load_checkpoint

SPEEDS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6, 2.0, 2.4)


def feature_names() -> list[str]:
    """One name per AMP-state column, in amp_state's layout."""
    names = [""] * amp_state.DIM
    joints = [j.removesuffix("_joint") for j in JOINT_NAMES]
    groups = [(amp_state.JOINT_POS, [f"q {j}" for j in joints]),
              (amp_state.FOOT_POS_BASE, [f"{f} {a}" for f in FOOT_NAMES for a in "xyz"]),
              (amp_state.BASE_LIN_VEL, [f"v_base {a}" for a in "xyz"]),
              (amp_state.BASE_ANG_VEL, [f"w_base {a}" for a in "xyz"]),
              (amp_state.JOINT_VEL, [f"qd {j}" for j in joints]),
              (amp_state.BASE_HEIGHT, ["base height"])]
    for cols, labels in groups:
        names[cols] = labels
    return names


def load_discriminator(path: str) -> Discriminator:
    """The checkpoint's discriminator (its normaliser inside), with the default AMP network shape."""
    ckpt = load_checkpoint(path, {"amp": amp_state.DIM}, map_location="cpu")  # names a missing discriminator
    cfg = AMPConfig()
    d = Discriminator(amp_state.DIM, cfg.hidden_dims, cfg.activation)
    d.load_state_dict(ckpt["amp_discriminator_state_dict"])
    return d.eval()


def clip_states(library: MotionLibrary, i: int, t: torch.Tensor) -> torch.Tensor:
    """Clip i's AMP states at times t (s, float64): (len(t), 43)."""
    return library.amp_states_at(torch.full_like(t, i, dtype=torch.long), t)


@torch.no_grad()
def reference_scores(d: Discriminator, library: MotionLibrary, dt: float) -> list[tuple[str, str, float, float]]:
    """(clip, tags, mean D, mean style reward) over every dt-spaced pair of each clip."""
    rows = []
    for i, clip in enumerate(library.clips):
        t = torch.arange(0.0, max(clip.duration - dt, 0.0), dt, dtype=torch.float64)
        score = d.score(clip_states(library, i, t), clip_states(library, i, t + dt))
        reward = style_reward_from_scores(score)
        rows.append((clip.name, ",".join(clip.tags), score.mean().item(), reward.mean().item()))
    return rows


@torch.no_grad()
def policy_scores(d: Discriminator, checkpoint: str, trials: int, episode_s: float):
    """Per commanded v_x: mean D and style reward of the policy's steady pairs, lateral and diagonal agreement."""
    suite = LowEvalSuite(v_x=SPEEDS, w_z=(0.0,), trials=trials, episode_s=episode_s, skip_s=1.0)
    env = LowLevelEnv(suite_env_config(suite))
    states = []
    trace = rollout(env, load_low_level_policy(checkpoint, device=torch.device("cpu")), suite,
                    on_step=lambda t, obs: states.append(obs["amp"].clone()))
    s = torch.stack(states)  # (T, N, 43)
    mask = steady_mask(trace.alive, suite.skip_steps(env.control_dt))
    pair_ok = mask[1:] & mask[:-1]
    score = d.score(s[:-1].reshape(-1, amp_state.DIM), s[1:].reshape(-1, amp_state.DIM)).reshape(pair_ok.shape)
    reward = style_reward_from_scores(score)
    gait = gait_statistics(trace.contact, mask, trace.dt)
    rows, steady_states = [], {}
    for k, v in enumerate(SPEEDS):
        w = slice(k * trials, (k + 1) * trials)
        ok = pair_ok[:, w]
        rows.append((v, score[:, w][ok].mean().item(), reward[:, w][ok].mean().item(),
                     gait["lateral_agreement"][w].mean().item(), gait["diagonal_agreement"][w].mean().item()))
        steady_states[v] = s[:, w][mask[:, w]]
    return env.control_dt, rows, steady_states


@torch.no_grad()
def feature_gap(d: Discriminator, policy_states: torch.Tensor, clip_states: torch.Tensor):
    """Per AMP-state column: (policy mean - clip mean) in the discriminator's normalised units, and both raw means."""
    gap = d.normalizer(policy_states).mean(0) - d.normalizer(clip_states).mean(0)
    return gap, policy_states.mean(0), clip_states.mean(0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", nargs="?",
                        default=str(Path(__file__).resolve().parents[1] / "checkpoints/low/policy.pt"))
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--episode-s", type=float, default=6.0)
    parser.add_argument("--motions", default=None, help="motion library folder or file (default: built-in)")
    parser.add_argument("--gap", metavar="CLIP", help="rank the features telling the policy from this clip")
    parser.add_argument("--gap-speed", type=float, default=2.4, help=f"the policy's commanded v_x, one of {SPEEDS}")
    parser.add_argument("--top", type=int, default=12, help="features to list with --gap")
    args = parser.parse_args()
    if args.gap_speed not in SPEEDS:
        parser.error(f"--gap-speed {args.gap_speed}: must be one of {SPEEDS}")
    library = MotionLibrary.load(args.motions)
    clip_ids = {clip.name: i for i, clip in enumerate(library.clips)}
    if args.gap is not None and args.gap not in clip_ids:
        parser.error(f"--gap {args.gap}: no such clip; the library has {', '.join(clip_ids)}")
    quiet_warp()
    d = load_discriminator(args.checkpoint)
    dt, rows, steady_states = policy_scores(d, args.checkpoint, args.trials, args.episode_s)
    print(f"policy {args.checkpoint}, w_z = 0, {args.trials} trials per speed")
    print(" v_x     D   style  lateral diagonal")
    for v, score, reward, lat, diag in rows:
        print(f"{v:4.1f} {score:+6.2f} {reward:6.3f}   {lat:5.2f}   {diag:5.2f}")
    print("reference clips (pairs control_dt apart)")
    for name, tags, score, reward in reference_scores(d, library, dt):
        print(f"{name:18s} {tags:12s} {score:+6.2f} {reward:6.3f}")
    if args.gap is not None:
        t = torch.arange(0.0, library.clips[clip_ids[args.gap]].duration, dt, dtype=torch.float64)
        gap, policy_mean, clip_mean = feature_gap(d, steady_states[args.gap_speed],
                                                  clip_states(library, clip_ids[args.gap], t))
        print(f"features telling the policy at v_x {args.gap_speed} from {args.gap} "
              "(gap in normalised units; raw means)")
        names = feature_names()
        for i in gap.abs().argsort(descending=True)[:args.top].tolist():
            print(f"{names[i]:18s} {gap[i].item():+6.2f}   policy {policy_mean[i].item():+7.3f}   "
                  f"clip {clip_mean[i].item():+7.3f}")


if __name__ == "__main__":
    main()
