"""What the low level's flight term would pay per control step to a policy that moved exactly as each reference clip:
whether the task reward and the style reward ask for the same flight (TRAINING.md, session 24).

The term is the reward kernel's feet_air_height: weight x m_air x (sum of the four foot heights above the ground) x
ramp(commanded v_x) x tracking kernel. Here the command is the clip's own mean forward speed and the tracking is
perfect (kernel 1), m_air is "no foot within validate.CONTACT_HEIGHT of the ground" (the sim's is "every contact
force below 1 N"), and the mean is over the clip's frames, as the AMP sampler draws times uniformly. A policy's own
per-step value of the term is what `benchmarks/low_reward_by_action_noise.py CKPT --noise-std 0 --set
"commands.v_x=(2.2,2.4)"` prints.

usage: python benchmarks/reference_flight_pay.py [MOTIONS_DIR] [--set SECTION.FIELD=VALUE ...]
(default: the built-in library; --set changes the reward config, e.g. rewards.weights.feet_air_height=1.2)"""

from __future__ import annotations

import argparse

import numpy as np

from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.kernels.rewards import air_command_ramp
from consjump.motions.clip import MotionClip
from consjump.motions.library import load_clips
from consjump.motions.validate import airborne_frames, foot_heights


def flight_pay(clip: MotionClip, weight: float, ramp: tuple[float, float]) -> tuple[float, float, float]:
    """(mean forward speed in m/s, share of frames with every foot off the ground, mean flight term per frame)."""
    speed = float(clip.base_lin_vel[:, 0].mean())
    airborne = airborne_frames(clip)
    heights = foot_heights(clip).sum(1)
    term = weight * air_command_ramp(speed, *ramp) * float((airborne * heights).mean())
    return speed, float(airborne.mean()), term


def main(motions: str | None, overrides: list[str]) -> None:
    cfg = LowLevelEnvConfig()
    apply_overrides(cfg, overrides)
    weight, ramp = cfg.rewards.weights["feet_air_height"], cfg.rewards.air_command_ramp
    print(f"feet_air_height weight {weight}, ramp {ramp[0]} .. {ramp[1]} m/s; {motions or 'built-in library'}")
    print(f"{'clip':18s} {'tags':10s} {'weight':>6s} {'v_x':>6s} {'airborne':>9s} {'pay/step':>9s}")
    rows = []
    for clip in load_clips(motions, seed=cfg.sim.seed):
        speed, air, pay = flight_pay(clip, weight, ramp)
        rows.append((clip.weight, speed, pay))
        print(f"{clip.name:18s} {','.join(clip.tags):10s} {clip.weight:6.3g} {speed:6.2f} {air:9.1%} {pay:9.3f}")
    fast = [(w, p) for w, s, p in rows if s >= ramp[0]]
    if fast:
        w, p = np.array(fast).T
        print(f"clips at v_x >= {ramp[0]} m/s, weighted as drawn: {float((w * p).sum() / w.sum()):.3f} per step")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motions", nargs="?", default=None, help="a motion folder (default: the built-in library)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    args = parser.parse_args()
    main(args.motions, args.set)
