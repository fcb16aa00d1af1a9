"""What ends a gate policy's falls: which robot parts touch the ground in the low-level step that terminates the
episode, or a tilt past the limit with none of them down (TRAINING.md, session 50). Our fall is stricter than
legged_gym's base-only contact (trunk, hips and thighs; config.TerminationConfig), so this says whether the falls
after passing the gate are crashes or brushes that a base-only rule would have let the robot run on from.

usage: python benchmarks/fall_causes.py [CHECKPOINT] [--low LOW] [--episodes N] [--seed S]
(defaults: the shipped checkpoints/high/policy.pt over the low level its training_config.json names, 200 gates of
the `random` suite, seed 0, as `consjump eval gate --suite random`). Contacts are read once per low-level step
(the solver's contact list after the step's last substep), only in each world's first episode. Prints, for the
falls after and before passing, how many ended on each set of parts in ground contact above the fall force; a tilt-only
fall is named by its larger angle (roll, or pitch nose-down / nose-up) after the step before it, the last state the
episode's reset has not replaced."""

from __future__ import annotations

import collections

import numpy as np

from consjump.envs.gate_env import GateEnv
from consjump.kernels import contacts as ck
from consjump.kernels.frames import COORDS_PER_WORLD

from gate_contacts_by_part import (FirstEpisodeProbe, contacts_with, probe_arguments,  # beside this file
                                   probe_random_gates, robot_part_names)

TILT = "tilt only"  # the label of a fall with no trunk, hip or thigh on the ground: roll or pitch past the limit


def roll_pitch(joint_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each world's base roll and pitch (rad) from its coordinates, as kernels/terminations.py derives them from the
    gravity direction in the base frame (pitch > 0: nose down)."""
    x, y, z, w = joint_q.reshape(-1, COORDS_PER_WORLD)[:, 3:7].T  # the free joint's quaternion, xyzw
    g = -np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])  # R^T (0, 0, -1)
    return np.arctan2(-g[1], -g[2]), np.arcsin(np.clip(g[0], -1.0, 1.0))


def tilt_kind(roll: float, pitch: float) -> str:
    return "roll" if abs(roll) > abs(pitch) else ("pitch nose-down" if pitch > 0 else "pitch nose-up")


class FallCause(FirstEpisodeProbe):
    """Per world of the first episode: the parts (trunk, hips, thighs) on the ground in the step it fell."""

    def __init__(self, env: GateEnv):
        super().__init__(env)
        self.part = robot_part_names(env)
        self.falls_on = np.isin(env.sim.layout.shape_kind, (ck.SHAPE_TRUNK, ck.SHAPE_HIP, ck.SHAPE_THIGH))
        self.world = env.sim.model.shape_world.numpy()
        self.force = env.cfg.low.termination.fall_contact_force
        self.cause: dict[int, tuple[str, ...]] = {}
        self.tilt_before = np.zeros((2, env.num_envs))  # roll and pitch after the previous low-level step

    def _parts_down(self, env: GateEnv) -> dict[int, set[str]]:
        down: dict[int, set[str]] = collections.defaultdict(set)
        _, robot = contacts_with(env, ck.SHAPE_GROUND, self.force)
        for r in robot[self.falls_on[robot]]:
            down[int(self.world[r])].add(str(self.part[r]))
        return down

    def inner_step(self, env: GateEnv, k: int) -> None:
        fell = (env.low.terminated.numpy() > 0) & ~self.ended
        if fell.any():
            down = self._parts_down(env)
            for w in np.flatnonzero(fell):
                tilt = f"{TILT} ({tilt_kind(*self.tilt_before[:, w])})"
                self.cause.setdefault(int(w), tuple(sorted(down.get(int(w), ()))) or (tilt,))
        self.tilt_before = np.stack(roll_pitch(env.sim.state_0.joint_q.numpy()))


def main() -> None:
    p = probe_arguments(__doc__)
    args = p.parse_args()

    probe, _, col, low_path = probe_random_gates(args.checkpoint, args.low, args.episodes, args.seed, FallCause)
    print(f"high {args.checkpoint}\nlow {low_path}\n{args.episodes} random gates, seed {args.seed}: "
          f"{int(col['success'].sum())} successes")
    for label, passed in (("after passing", 1.0), ("before passing", 0.0)):
        worlds = np.flatnonzero((col["fell"] == 1.0) & (col["passed"] == passed))
        print(f"\nfalls {label}: {len(worlds)}")
        tally = collections.Counter(" + ".join(probe.cause.get(int(w), ("not seen",))) for w in worlds)
        for cause, count in tally.most_common():
            print(f"  {count:4d}  {cause}")


if __name__ == "__main__":
    main()
