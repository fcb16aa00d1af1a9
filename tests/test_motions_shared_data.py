"""Importers and retargeting on the reference data in ../shared/data (skipped when it is absent)."""

import os
from pathlib import Path

import numpy as np
import pytest

from consjump.kinematics import foot_positions_base
from consjump.motions import rotations as rot
from consjump.motions.clip import load_clip
from consjump.motions.importers import import_amp_for_hardware
from consjump.motions.retarget import LIMB_ROOTS, retarget_file
from consjump.motions.validate import validate_clip
from consjump.scenes import aliengo

DATA = Path(os.environ.get("CONSJUMP_SHARED_DATA") or Path(__file__).resolve().parents[1].parent / "shared" / "data")
MOTIONS = sorted((DATA / "motions").glob("*/*.txt"))
PACE_KEYPOINTS = DATA / "keypoints" / "dog_pace_joint_pos.txt"


def need(path_or_list):
    if not path_or_list or (isinstance(path_or_list, Path) and not path_or_list.exists()):
        pytest.skip(f"reference data not found under {DATA} (set CONSJUMP_SHARED_DATA)")


def test_amp61_files_match_our_fk_and_differences(tmp_path):
    need(MOTIONS)
    for f in MOTIONS:
        clip, cols = import_amp_for_hardware(f, with_columns=True)
        # Joint order and signs: our FK reproduces the file's own foot columns.
        err = np.linalg.norm(foot_positions_base(clip.joint_q) - cols["foot_pos_base"].reshape(-1, 4, 3), axis=-1)
        assert err.max() < 0.01, (f.name, err.max())
        # The file's velocities are forward differences in the base frame; ours are central differences of the
        # same frames, so their average of two neighbouring forward differences must match.
        fwd_lin = cols["base_lin_vel"]
        world = rot.quat_rotate(clip.root_quat[:-1], fwd_lin[:-1])
        np.testing.assert_allclose(clip.root_lin_vel_world[1:-1], 0.5 * (world[1:] + world[:-1]), atol=2e-3)
        np.testing.assert_allclose(clip.joint_qd[1:-1], 0.5 * (cols["joint_qd"][1:-1] + cols["joint_qd"][:-2]),
                                   atol=2e-3)
        back = load_clip(clip.save(tmp_path / f"{f.parent.name}_{f.stem}.npz"))
        np.testing.assert_array_equal(back.joint_q, cols["joint_q"])
        np.testing.assert_allclose(np.abs(back.root_quat), np.abs(cols["root_quat"]), atol=1e-4)


def test_retarget_dog_pace():
    need(PACE_KEYPOINTS)
    clip = retarget_file(PACE_KEYPOINTS)
    report = validate_clip(clip)
    assert report["slip"] < 0.02
    assert report["limit_frames"] == 0 and report["penetration"] < 1e-3
    assert ((clip.joint_q >= aliengo.JOINT_LOWER) & (clip.joint_q <= aliengo.JOINT_UPPER)).all()
    # Keypoints' own root speed, straight from the raw y-up file: horizontal is (x, z).
    raw = np.loadtxt(PACE_KEYPOINTS, delimiter=",").reshape(-1, 27, 3)
    centre = raw[:, list(LIMB_ROOTS)].mean(1)[:, [0, 2]]
    raw_speed = np.linalg.norm(centre[-1] - centre[0]) / ((len(raw) - 1) * clip.frame_duration)
    speed = np.linalg.norm(clip.root_pos[-1, :2] - clip.root_pos[0, :2]) / clip.duration
    assert speed == pytest.approx(clip.meta["scale"] * raw_speed, rel=0.10)
    assert clip.root_pos[-1, 0] > 0.5 and abs(clip.root_pos[-1, 1]) < 0.1  # faces +x after retargeting
