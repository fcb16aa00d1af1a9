"""What the low level's flight terms would pay per control step to a policy that moved exactly as each reference clip:
whether the task reward and the style reward ask for the same flight (TRAINING.md, sessions 24 and 33).

The terms are the reward kernel's feet_air_height, weight x m_air x (sum of the four foot heights above the ground) x
ramp(commanded v_x) x tracking kernel, and flight_base_height, the same with the base's height above
rewards.flight_height_floor in place of the foot heights (printed per unit weight, as its default weight is 0). Here the
command is the clip's own mean forward speed and the tracking is perfect (kernel 1), m_air is "no foot within
validate.CONTACT_HEIGHT of the ground" (the sim's is "every contact force below 1 N"), and the mean is over the clip's
frames, as the AMP sampler draws times uniformly. A policy's own per-step value of the term is what
`benchmarks/low_reward_by_action_noise.py CKPT --noise-std 0 --set "commands.v_x=(2.2,2.4)"` prints.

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


def flight_pay(clip: MotionClip, weight: float, ramp: tuple[float, float], floor: float
               ) -> tuple[float, float, float, float]:
    """(mean forward speed in m/s, share of frames with every foot off the ground, mean feet_air_height term per
    frame, mean flight_base_height term per frame at unit weight)."""
    speed = float(clip.base_lin_vel[:, 0].mean())
    airborne = airborne_frames(clip)
    paid = air_command_ramp(speed, *ramp) * airborne  # the frames either term pays, scaled by the speed ramp
    feet = weight * float((paid * foot_heights(clip).sum(1)).mean())
    base = float((paid * np.maximum(clip.root_pos[:, 2] - floor, 0.0)).mean())
    return speed, float(airborne.mean()), feet, base


def main(motions: str | None, overrides: list[str]) -> None:
    cfg = LowLevelEnvConfig()
    apply_overrides(cfg, overrides)
    rc = cfg.rewards
    weight, ramp, floor = rc.weights["feet_air_height"], rc.air_command_ramp, rc.flight_height_floor
    print(f"feet_air_height weight {weight}, ramp {ramp[0]} .. {ramp[1]} m/s, flight_base_height per unit weight above "
          f"{floor} m; {motions or 'built-in library'}")
    print(f"{'clip':18s} {'tags':10s} {'weight':>6s} {'v_x':>6s} {'airborne':>9s} {'feet/step':>9s} {'base/step':>9s}")
    rows = []
    for clip in load_clips(motions, seed=cfg.sim.seed):
        speed, air, feet, base = flight_pay(clip, weight, ramp, floor)
        rows.append((clip.weight, speed, feet, base))
        print(f"{clip.name:18s} {','.join(clip.tags):10s} {clip.weight:6.3g} {speed:6.2f} {air:9.1%} {feet:9.3f} "
              f"{base:9.4f}")
    fast = np.array([(w, f, b) for w, s, f, b in rows if s >= ramp[0]])
    if len(fast):
        w = fast[:, 0]
        feet, base = (w[:, None] * fast[:, 1:]).sum(0) / w.sum()
        print(f"clips at v_x >= {ramp[0]} m/s, weighted as drawn: {feet:.3f} (feet) and {base:.4f} (base) per step")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motions", nargs="?", default=None, help="a motion folder (default: the built-in library)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    args = parser.parse_args()
    main(args.motions, args.set)
