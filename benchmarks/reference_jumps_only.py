"""The built-in library with each jump clip cut to its jump: the longest flight and `--margin` seconds either side
(push-off and landing), as the dog's jump clips are (0.87 .. 1.14 s, 30 .. 70% airborne), instead of a 0.7 s pace
approach and a 1.1 s bound around a 0.44 s flight. At the jumps' weight of 6 those approach and bound frames are
most of what the discriminator is shown as a jump, and a policy moving as the built-in jumps do would earn 0.48 ..
0.64 of the flight term per step, against the dog jumps' 0.60 .. 3.43 and the shipped policy's 2.5 at 2.2 .. 2.4 m/s
(benchmarks/reference_flight_pay.py; TRAINING.md, session 24). With `--leaps FLIGHT` each bound clip (0.05 s
flights) becomes a running jump repeated at its speed (synth.leap_plan, FLIGHT s in the air), the paper's fast gait,
which the flight term pays about as much as the policy's own bound (session 25). For a low-level A/B arm's
`--motions` folder.

usage: python benchmarks/reference_jumps_only.py OUTDIR [--margin S] [--leaps FLIGHT] [--seed N]"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
from pathlib import Path

from consjump.motions.clip import MotionClip
from consjump.motions.synth import leap_plan, load_default_clips, synthesize
from consjump.motions.validate import airborne_frames, true_runs


def jump_window(clip: MotionClip, margin: float) -> slice:
    """Frames from `margin` s before the clip's longest all-feet-airborne run to `margin` s after it."""
    runs = true_runs(airborne_frames(clip))
    if len(runs) == 0:
        raise ValueError(f"{clip.name}: no frame with every foot off the ground, so no jump to cut to")
    start, stop = (int(i) for i in max(runs, key=lambda r: r[1] - r[0]))
    pad = int(round(margin / clip.frame_duration))
    return slice(max(start - pad, 0), min(stop + pad, clip.num_frames))


def cut(clip: MotionClip, frames: slice) -> MotionClip:
    """The clip's frames in `frames`, the window kept in its meta; velocities are re-derived from what is left."""
    return dataclasses.replace(clip, root_pos=clip.root_pos[frames], root_quat=clip.root_quat[frames],
                               joint_q=clip.joint_q[frames],
                               meta={**clip.meta, "cut_frames": [frames.start, frames.stop]})


def leap(bound: MotionClip, flight: float) -> MotionClip:
    """A running-jump clip (4 cycles) at the bound clip's speed, named leap_<speed>."""
    speed = bound.meta["speed"]
    plan = leap_plan(f"leap_{speed:.1f}", speed, flight, cycles=4, height=0.44, lift=0.08, tuck=0.16,
                     pitch_off=-0.3, pitch_land=0.3)
    return synthesize([plan])[0]


def main(out: str, margin: float, seed: int, leaps: float | None = None) -> None:
    final = Path(out)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    for clip in load_default_clips(seed):
        if "jump" in clip.tags:
            frames = jump_window(clip, margin)
            print(f"{clip.name}: frames {frames.start} .. {frames.stop} of {clip.num_frames}")
            clip = cut(clip, frames)
        elif leaps is not None and clip.name.startswith("bound_"):
            print(f"{clip.name}: replaced by a running jump")
            clip = leap(clip, leaps)
        clip.save(partial / f"{clip.name}.npz")
    shutil.rmtree(final, ignore_errors=True)
    partial.rename(final)  # the folder appears whole or not at all
    print(f"{len(list(final.iterdir()))} clips in {final}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--margin", type=float, default=0.3, help="seconds kept before take-off and after landing")
    parser.add_argument("--leaps", type=float, metavar="FLIGHT",
                        help="replace each bound by a running jump with flights of FLIGHT s")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    main(args.out, args.margin, args.seed, args.leaps)
