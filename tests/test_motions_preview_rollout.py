"""`consjump motions preview --out X.rollout.npz`: the clip as a rollout the viewer can show."""

import numpy as np

from consjump.cli import main
from consjump.motions import MotionLibrary
from consjump.rollout import load_rollout
from consjump.scenes import aliengo


def test_preview_rollout_matches_the_clip(tmp_path):
    out = tmp_path / "jump.rollout.npz"
    assert main(["motions", "preview", "--clip", "jump_2.2", "--out", str(out)]) == 0
    rollout = load_rollout(out)
    (clip,) = [c for c in MotionLibrary.load(None).clips if c.name == "jump_2.2"]
    assert rollout.num_steps == clip.num_frames and rollout.num_worlds == 1
    assert abs(rollout.control_dt - clip.frame_duration) < 1e-12
    names = rollout.meta["model"]["body_names"]
    feet = [names.index(f) for f in aliengo.FOOT_NAMES]
    # Newton's FK of the recorded frames puts the feet where the clip's own (numpy) FK does
    np.testing.assert_allclose(rollout["body_q"][:, 0, feet, :3], clip.foot_pos_world, atol=1e-4)
    np.testing.assert_allclose(rollout["joint_q"][:, 0, 7:], clip.joint_q, atol=1e-6)
    assert rollout["foot_contact"].any() and not rollout["foot_contact"].all()
