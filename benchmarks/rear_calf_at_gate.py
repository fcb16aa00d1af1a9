"""How far a gate policy's robot folds its calves as its feet pass over the gate's lower bar, against the dog jump
clips (TRAINING.md, session 49). The paper's robot deflects its rear calves by more than 140 degrees to dodge the
lower edge, and the shipped pair's successes drag the rear calves across it (session 47's contact study).

usage: python benchmarks/rear_calf_at_gate.py [CHECKPOINT] [--low LOW] [--episodes N] [--seed S] [--clips DIR ...]
(defaults: the shipped checkpoints/high/policy.pt over the low level its training_config.json names, 200 gates of
the `random` suite, seed 0, as `consjump eval gate --suite random`). Sampled once per low-level step, in each world's
first episode. A foot is "over the bar" while its centre is within the bar's thickness plus the foot radius of the
gate plane. Per outcome and lower-bar height, it prints the calves' most folded angle while their foot is over the
bar, and the feet's least height above the bar's top there (negative: the foot is in the bar or against its face),
and the rear calves' most folded angle in any flight (all four feet off the ground).
Each --clips folder's clips (.txt in the AMP_for_hardware format, or .npz) get their most folded calf angles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import warp as wp

from consjump.envs.gate_env import GateEnv
from consjump.motions.clip import load_clip
from consjump.motions.importers import import_file
from consjump.scenes import aliengo

from gate_contacts_by_part import FirstEpisodeProbe, probe_arguments, probe_random_gates  # beside this file

FRONT_CALVES, REAR_CALVES = [2, 5], [8, 11]  # joint indices in aliengo.JOINT_NAMES (FL, FR, RL, RR)
HIGH_BAR = 0.25  # m, the lower bar's top from which session 48 found the misses
GATE_X, GATE_Z, GATE_L_IN, GATE_THICKNESS = 0, 2, 4, 5  # columns of a gate row


class CalfOverBar(FirstEpisodeProbe):
    """Per world of the first episode: the most folded front / rear calf angle and the least front / rear foot
    height above the lower bar's top, over the low-level steps with that foot over the bar."""

    def __init__(self, env: GateEnv):
        super().__init__(env)
        n = env.num_envs
        self.fold = np.full((n, 2), np.nan)  # rad, front, rear
        self.height = np.full((n, 2), np.nan)  # m
        self.flight_fold = np.full(n, np.nan)  # rad, most folded rear calf with all four feet off the ground

    def inner_step(self, env: GateEnv, k: int) -> None:
        q = wp.to_torch(env.sim.state_0.joint_q).view(env.num_envs, -1)[:, 7:].numpy()
        feet = env.sim.foot_pos_world.numpy()  # (N, 4, 3)
        gate = env.gate_t.numpy()
        bar_top = gate[:, GATE_Z] - 0.5 * gate[:, GATE_L_IN]
        air = (env.sim.all_feet_air.numpy() != 0.0) & ~self.ended
        self.flight_fold[air] = np.fmin(self.flight_fold[air], q[air][:, REAR_CALVES].min(1))
        near = 0.5 * gate[:, GATE_THICKNESS] + aliengo.FOOT_RADIUS
        for end, (calves, legs) in enumerate(((FRONT_CALVES, [0, 1]), (REAR_CALVES, [2, 3]))):
            for calf, leg in zip(calves, legs):
                over = (np.abs(feet[:, leg, 0] - gate[:, GATE_X]) < near) & ~self.ended
                if not over.any():
                    continue
                height = feet[:, leg, 2] - aliengo.FOOT_RADIUS - bar_top
                self.fold[over, end] = np.fmin(self.fold[over, end], q[over, calf])
                self.height[over, end] = np.fmin(self.height[over, end], height[over])


def clip_folds(folder: Path) -> list[tuple[str, float, float]]:
    """(name, most folded front calf, most folded rear calf) in degrees for every clip in folder."""
    rows = []
    for path in sorted(folder.glob("*")):
        if path.suffix == ".npz":
            clip = load_clip(path)
        elif path.suffix == ".txt":
            clip = import_file(path)
        else:
            continue
        q = np.degrees(clip.joint_q)
        rows.append((path.name, float(q[:, FRONT_CALVES].min()), float(q[:, REAR_CALVES].min())))
    return rows


def summary(values: np.ndarray) -> str:
    v = values[np.isfinite(values)]
    if len(v) == 0:
        return "   (none over the bar)"
    return f"median {np.median(v):7.1f}  p10 {np.percentile(v, 10):7.1f}  p90 {np.percentile(v, 90):7.1f}  ({len(v)})"


def main() -> None:
    p = probe_arguments(__doc__)
    p.add_argument("--clips", type=Path, nargs="*", default=[], help="folders of reference clips to compare")
    args = p.parse_args()
    for folder in args.clips:
        if not folder.is_dir():
            raise SystemExit(f"--clips {folder}: not a folder")

    probe, spec, col, low_path = probe_random_gates(args.checkpoint, args.low, args.episodes, args.seed, CalfOverBar)
    success = col["success"]
    fell_after = (col["fell"] == 1.0) & (col["passed"] == 1.0)
    bar_top = spec.gates[:, GATE_Z] - 0.5 * spec.gates[:, GATE_L_IN]

    print(f"high {args.checkpoint}\nlow {low_path}\n{args.episodes} random gates, seed {args.seed}")
    print("calf angles in degrees (more negative: more folded; the paper's rear calves pass -140), heights in cm")
    high = bar_top >= HIGH_BAR
    bar_groups = ((f"lower bar < {HIGH_BAR} m", ~high), (f"lower bar >= {HIGH_BAR} m", high))
    for label, group in (("success", success), ("fell after passing", fell_after)):
        for bars, mask in bar_groups:
            sel = group & mask
            print(f"\n{label}, {bars}: {sel.sum()} episodes")
            for end, name in enumerate(("front", "rear")):
                print(f"  {name} calf fold    {summary(np.degrees(probe.fold[sel, end]))}")
                print(f"  {name} foot height  {summary(100.0 * probe.height[sel, end])}")
            print(f"  rear calf fold in any flight  {summary(np.degrees(probe.flight_fold[sel]))}")
            rear = np.degrees(probe.fold[sel, 1])
            rear = rear[np.isfinite(rear)]
            if len(rear):
                print(f"  rear calves past -140 over the bar: {np.mean(rear < -140.0):.0%}")
    for folder in args.clips:
        print(f"\nclips in {folder}: most folded front / rear calf (degrees)")
        for name, front, rear in clip_folds(folder):
            print(f"  {name:24s} {front:7.1f} {rear:7.1f}")


if __name__ == "__main__":
    main()
