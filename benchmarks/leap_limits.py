"""What bounds the low level's leap: its flights and how close its motors run to the torque-speed line.

Reads rollouts written by `consjump record` (one policy, a fixed command) and prints, over the steps after --skip-s:
forward speed, the share of steps with all feet airborne, the flights (runs of all-airborne steps that end in the
recording: count, mean and longest, 20 ms resolution), the base's rise from the last stance step to its highest point
in each flight, and the share of stance steps on which the motor gives the torque its line allows (|tau| >= 98% of the
bound at that joint speed: consjump.scenes.aliengo.on_torque_line), per joint kind, over all stance steps and over the
last 0.1 s before each take-off. The gate needs a longer flight (TRAINING.md, session 11); if the take-off already runs
on the line, a reward cannot buy one without a different take-off (TRAINING.md, session 12).

usage: consjump record checkpoints/low/policy.pt --num-worlds 16 --seconds 6 --set "commands.v_x=(2.4,2.4)"
         --set "commands.v_y=(0,0)" --set "commands.w_z=(0,0)" --out /tmp/bound.npz
       python benchmarks/leap_limits.py /tmp/bound.npz [--skip-s 2]
The motor line is the recording's own: actuator.no_load_speed_scale from the config `consjump record` stores in the
rollout's meta.info."""

from __future__ import annotations

import argparse

import numpy as np

from consjump.motions.rotations import pitch_of
from consjump.rollout import load_rollout
from consjump.scenes import aliengo

PRE_TAKE_OFF_S = 0.1


def no_load_speed_scale(rollout, path: str) -> float:
    """The actuator.no_load_speed_scale the rollout was recorded with (its meta.info.config)."""
    actuator = rollout.meta.get("info", {}).get("config", {}).get("actuator")
    if not actuator or "no_load_speed_scale" not in actuator:
        raise SystemExit(f"{path}: meta.info.config.actuator.no_load_speed_scale missing; record it with "
                         "`consjump record` (a low-level rollout)")
    return float(actuator["no_load_speed_scale"])


def flight_runs(airborne: np.ndarray) -> list[tuple[int, int, int]]:
    """(world, first step, step after the last) of the all-airborne runs (T, W) that start after step 0 and end in
    the recording."""
    runs = []
    for w in range(airborne.shape[1]):
        a = np.concatenate([[False], airborne[:, w], [False]]).astype(np.int8)
        starts, ends = np.flatnonzero(np.diff(a) == 1), np.flatnonzero(np.diff(a) == -1)
        runs += [(w, s, e) for s, e in zip(starts, ends) if s > 0 and e < airborne.shape[0]]
    return runs


def flights(runs: list[tuple[int, int, int]], base_z: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Durations (s) and base rises (m) of the flight_runs; the rise is measured from the stance step before
    take-off."""
    return (np.array([(e - s) * dt for _, s, e in runs]),
            np.array([base_z[s:e, w].max() - base_z[s - 1, w] for w, s, e in runs]))


def flight_posture(runs: list[tuple[int, int, int]], joint_q: np.ndarray) -> np.ndarray:
    """Per flight_run: the trunk's most nose-up and most nose-down pitch (rad, positive nose down) and the front and
    rear calves' deepest fold (rad, the most negative calf angle) while airborne: (F, 4). The paper's leap pitches
    the trunk over the bar and folds the rear calves past 140 deg (-2.44 rad)."""
    pitch = pitch_of(joint_q[..., 3:7])
    calf = joint_q[..., 7:][..., 2::3]  # FL, FR, RL, RR
    return np.array([(pitch[s:e, w].min(), pitch[s:e, w].max(), calf[s:e, w, :2].min(), calf[s:e, w, 2:].min())
                     for w, s, e in runs]).reshape(-1, 4)


def report(path: str, skip_s: float) -> None:
    rollout = load_rollout(path)
    scale = no_load_speed_scale(rollout, path)
    a, dt = rollout.arrays, float(rollout.meta["control_dt"])
    k = int(round(skip_s / dt))
    contact = a["foot_contact"][k:] > 0.5
    tau, qd = a["torques"][k:], a["joint_qd"][k:, :, 6:]
    stance, airborne = contact.any(-1), ~contact.any(-1)
    on_line = aliengo.on_torque_line(tau, qd, scale)
    take_off = np.zeros_like(stance)
    take_off[:-1] = stance[:-1] & airborne[1:]
    before = np.zeros_like(stance)
    for d in range(int(round(PRE_TAKE_OFF_S / dt))):
        before[: len(before) - d] |= take_off[d:]
    runs = flight_runs(airborne)
    durations, rises = flights(runs, a["joint_q"][k:, :, 2], dt)
    print(f"{path}: {a['base_lin_vel'][k:, :, 0].mean():.2f} m/s forward, all feet airborne {airborne.mean():.0%}")
    if len(durations):
        print(f"  {len(durations)} flights: mean {durations.mean():.3f} s, longest {durations.max():.2f} s; "
              f"base rise {rises.mean():.3f} m (max {rises.max():.3f})")
        posture = flight_posture(runs, a["joint_q"][k:])
        print(f"  in flight, mean over flights: trunk pitch {posture[:, 0].mean():+.2f} .. {posture[:, 1].mean():+.2f}"
              f" rad; deepest calf fold front {posture[:, 2].mean():.2f}, rear {posture[:, 3].mean():.2f} rad "
              f"(rear's deepest of all {posture[:, 3].min():.2f})")
    print(f"  stance steps with some joint on the torque-speed line: {on_line.any(-1)[stance].mean():.1%}; in the "
          f"last {PRE_TAKE_OFF_S} s before {int(take_off.sum())} take-offs: {on_line.any(-1)[before].mean():.1%}")
    for j, name in enumerate(aliengo.JOINT_KINDS):
        joints = slice(j, aliengo.NUM_JOINTS, len(aliengo.JOINT_KINDS))
        print(f"  {name:5s} on the line: {on_line[..., joints][stance].mean():.1%} of stance, "
              f"{on_line[..., joints][before].mean():.1%} before take-off; mean |qd| before take-off "
              f"{np.abs(qd[..., joints][before]).mean():.1f} rad/s (no-load "
              f"{aliengo.no_load_speeds(scale)[j]:.0f})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rollouts", nargs="+")
    p.add_argument("--skip-s", type=float, default=2.0, help="start transient left out")
    args = p.parse_args()
    for path in args.rollouts:
        report(path, args.skip_s)


if __name__ == "__main__":
    main()
