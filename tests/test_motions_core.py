"""Clip format, importers on fixtures, IK, samplers (CPU, no external data)."""

import json

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from consjump import amp_state
from consjump.kinematics import foot_positions_base
from consjump.motions import ik
from consjump.motions import rotations as rot
from consjump.motions.clip import MotionClip, MotionFormatError, load_clip
from consjump.motions.importers import import_file
from consjump.motions.library import MotionLibrary
from consjump.scenes import aliengo


def smooth_clip(n=40, dt=0.02, name="fixture", weight=1.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    rotvec = np.stack([0.1 * np.sin(3 * t), 0.2 * np.sin(2 * t + 1), 0.8 * t], -1)
    quat = Rotation.from_rotvec(rotvec).as_quat()
    pos = np.stack([1.2 * t, 0.3 * np.sin(t), 0.35 + 0.02 * np.cos(5 * t)], -1)
    joint_q = aliengo.NOMINAL_Q + 0.2 * np.sin(4 * t[:, None] + rng.uniform(0, 6, 12))
    return MotionClip(name, dt, pos, quat, joint_q, weight=weight, tags=("pace",))


def write_text(path, frames, fd=0.02, weight=1.0):
    path.write_text(json.dumps({"LoopMode": "Wrap", "FrameDuration": fd, "MotionWeight": weight,
                                "Frames": np.asarray(frames).tolist()}))
    return path


def test_npz_round_trip_and_derived_velocities(tmp_path):
    clip = smooth_clip()
    back = load_clip(clip.save(tmp_path / "c.npz"))
    for k in ("root_pos", "root_quat", "joint_q"):
        np.testing.assert_array_equal(getattr(back, k), getattr(clip, k))
    assert back.name == clip.name and back.tags == clip.tags
    dt = clip.frame_duration
    # Independent references: central differences, scipy's rotation algebra for angular velocity.
    np.testing.assert_allclose(back.root_lin_vel_world[1:-1], (clip.root_pos[2:] - clip.root_pos[:-2]) / (2 * dt))
    r = Rotation.from_quat(clip.root_quat)
    w = (r[2:] * r[:-2].inv()).as_rotvec() / (2 * dt)
    np.testing.assert_allclose(back.root_ang_vel_world[1:-1], w, atol=1e-9)
    np.testing.assert_allclose(back.base_ang_vel[1:-1], r[1:-1].inv().apply(w), atol=1e-9)
    np.testing.assert_allclose(back.base_lin_vel, r.inv().apply(back.root_lin_vel_world), atol=1e-12)
    np.testing.assert_allclose(back.joint_qd[1:-1], (clip.joint_q[2:] - clip.joint_q[:-2]) / (2 * dt))
    s = back.amp_states()
    assert s.shape == (clip.num_frames, amp_state.DIM)
    np.testing.assert_allclose(s[:, amp_state.FOOT_POS_BASE], foot_positions_base(clip.joint_q).reshape(-1, 12))
    np.testing.assert_allclose(s[:, amp_state.BASE_HEIGHT][:, 0], clip.root_pos[:, 2])


def test_npz_reorders_named_joints_and_rejects_bad_meta(tmp_path):
    clip = smooth_clip()
    perm = np.random.default_rng(1).permutation(12)
    names = [aliengo.JOINT_NAMES[i] for i in perm]
    meta = json.loads(str(np.load(clip.save(tmp_path / "a.npz"))["meta"]))
    meta["joint_names"] = names
    np.savez(tmp_path / "b.npz", meta=json.dumps(meta), root_pos=clip.root_pos, root_quat=clip.root_quat,
             joint_q=clip.joint_q[:, perm])
    np.testing.assert_array_equal(load_clip(tmp_path / "b.npz").joint_q, clip.joint_q)
    meta["joint_names"] = names[:-1] + ["FL_knee_joint"]
    np.savez(tmp_path / "c.npz", meta=json.dumps(meta), root_pos=clip.root_pos, root_quat=clip.root_quat,
             joint_q=clip.joint_q)
    with pytest.raises(MotionFormatError, match=r"c\.npz.*unknown joint names.*FL_knee_joint"):
        load_clip(tmp_path / "c.npz")
    del meta["weight"]
    np.savez(tmp_path / "d.npz", meta=json.dumps(meta), root_pos=clip.root_pos, root_quat=clip.root_quat,
             joint_q=clip.joint_q)
    with pytest.raises(MotionFormatError, match=r"d\.npz: meta lacks \['weight'\]"):
        load_clip(tmp_path / "d.npz")
    np.savez(tmp_path / "e.npz", meta="{not json", root_pos=clip.root_pos, root_quat=clip.root_quat,
             joint_q=clip.joint_q)
    with pytest.raises(MotionFormatError, match=r"e\.npz: meta is not JSON"):
        load_clip(tmp_path / "e.npz")


def test_amp61_and_mi19_importers_round_trip(tmp_path):
    clip = smooth_clip()
    feet = foot_positions_base(clip.joint_q).reshape(-1, 12)
    rows = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_q, feet, np.zeros((clip.num_frames, 30))], 1)
    got = import_file(write_text(tmp_path / "left_turn9.txt", rows, weight=6.0))
    np.testing.assert_allclose(got.joint_q, clip.joint_q)
    np.testing.assert_allclose(got.root_quat, clip.root_quat, atol=1e-12)
    assert got.weight == 6.0 and got.tags == ("turn",) and got.name == "left_turn9"
    # 19 columns in PyBullet leg order FR, FL, RR, RL.
    order = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]
    rows19 = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_q[:, order]], 1)
    got19 = import_file(write_text(tmp_path / "mi.txt", rows19))
    np.testing.assert_allclose(got19.joint_q, clip.joint_q)


@pytest.mark.parametrize("break_it, match", [
    (lambda r: r[:, :-1], "has 60 columns"),
    (lambda r: np.where(np.arange(len(r))[:, None] == 7, np.nan, r), "frame 7: .*NaN"),
    (lambda r: np.concatenate([r[:, :3], 1.1 * r[:, 3:7], r[:, 7:]], 1), "frame 0: .*not unit"),
    (lambda r: r[:0], "empty clip"),
])
def test_bad_text_input_names_file_and_frame(tmp_path, break_it, match):
    clip = smooth_clip()
    rows = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_q, np.zeros((clip.num_frames, 42))], 1)
    path = tmp_path / "bad.txt"
    write_text(path, break_it(rows))
    with pytest.raises(MotionFormatError, match=rf"bad\.txt.*{match}"):
        import_file(path)


def test_wrong_row_length_and_sign_flip(tmp_path):
    clip = smooth_clip()
    rows = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_q, np.zeros((clip.num_frames, 42))], 1).tolist()
    rows[5] = rows[5][:50]
    path = tmp_path / "ragged.txt"
    path.write_text(json.dumps({"FrameDuration": 0.02, "Frames": rows}))
    with pytest.raises(MotionFormatError, match=r"ragged\.txt, frame 5: has 50 columns"):
        import_file(path)
    q = clip.root_quat.copy()
    q[10:] *= -1
    with pytest.raises(MotionFormatError, match="frame 10: .*flips sign"):
        MotionClip("x", 0.02, clip.root_pos, q, clip.joint_q, source="flip.npz")
    rows = np.concatenate([clip.root_pos, q, clip.joint_q, np.zeros((clip.num_frames, 42))], 1)
    flipped = write_text(tmp_path / "flip.txt", rows)
    with pytest.raises(MotionFormatError, match="flip.txt, frame 10"):
        import_file(flipped, strict=True)
    repaired = import_file(flipped)
    np.testing.assert_allclose(repaired.root_quat, clip.root_quat, atol=1e-12)
    assert repaired.meta["quat_sign_fixes"] == [10]


def test_failed_save_leaves_nothing(tmp_path, monkeypatch):
    clip = smooth_clip()
    path = clip.save(tmp_path / "ok.npz")
    before = path.read_bytes()

    def half_then_fail(f, **arrays):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", half_then_fail)  # MotionClip.save itself fails half way through
    with pytest.raises(OSError, match="disk full"):
        clip.save(path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["ok.npz"]


def test_pitch_of_recovers_the_euler_pitch_whatever_the_yaw_and_roll():
    rng = np.random.default_rng(0)
    yaw, pitch, roll = rng.uniform(-3.1, 3.1, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-1.0, 1.0, 50)
    np.testing.assert_allclose(rot.pitch_of(rot.quat_from_euler_zyx(yaw, pitch, roll)), pitch, atol=1e-9)
    nose_down = rot.quat_from_euler_zyx(0.0, 0.3, 0.0)  # positive pitch: the x axis points below the horizon
    assert rot.quat_rotate(nose_down, np.array([1.0, 0.0, 0.0]))[2] < 0 < rot.pitch_of(nose_down)


def test_ik_recovers_poses_within_limits():
    rng = np.random.default_rng(0)
    q = np.clip(aliengo.NOMINAL_Q + np.cumsum(rng.normal(0, 0.05, (60, 12)), 0), aliengo.JOINT_LOWER,
                aliengo.JOINT_UPPER)
    sol, err = ik.solve_sequence(foot_positions_base(q))
    assert err.max() < 1e-5
    np.testing.assert_allclose(foot_positions_base(sol), foot_positions_base(q), atol=1e-5)
    far = foot_positions_base(aliengo.NOMINAL_Q)[None] * np.array([1, 1, 3.0])  # out of reach: clamp, no NaN
    sol, err = ik.solve_sequence(far)
    assert np.isfinite(sol).all() and (sol >= aliengo.JOINT_LOWER).all() and (sol <= aliengo.JOINT_UPPER).all()


def test_sampler_weights_interpolation_and_pairs():
    clips = [smooth_clip(30, 0.02, "a", 1.0), smooth_clip(80, 0.0167, "b", 6.0, 1), smooth_clip(7, 0.05, "c", 3.0, 2)]
    lib = MotionLibrary(clips, "cpu")
    g = torch.Generator().manual_seed(0)
    counts = torch.bincount(lib.sample_clips(100_000, g), minlength=3).double() / 100_000
    np.testing.assert_allclose(counts.numpy(), np.array([1, 6, 3]) / 10, rtol=0.02)
    # Exact at frame times.
    for k, c in enumerate(clips):
        idx = torch.full((c.num_frames,), k)
        s = lib.amp_states_at(idx, torch.tensor(c.times))
        np.testing.assert_allclose(s.numpy(), c.amp_states(), rtol=1e-5, atol=1e-5)
        f = lib.frames_at(idx, torch.tensor(c.times))
        np.testing.assert_allclose(f["root_quat"].numpy(), c.root_quat, atol=1e-6)
    # Between frames: linear for vectors, slerp for orientation (scipy reference), continuous.
    c, t = clips[1], torch.tensor([0.5 * 0.0167 + 3 * 0.0167])
    f = lib.frames_at(torch.tensor([1]), t)
    np.testing.assert_allclose(f["joint_q"][0].numpy(), 0.5 * (c.joint_q[3] + c.joint_q[4]), atol=1e-6)
    from scipy.spatial.transform import Slerp
    ref = Slerp([0, 1], Rotation.from_quat(c.root_quat[3:5]))([0.5]).as_quat()[0]
    np.testing.assert_allclose(f["root_quat"][0].numpy(), ref * np.sign(ref[3] * f["root_quat"][0, 3].item()),
                               atol=1e-6)
    ts = torch.linspace(0, c.duration, 4001, dtype=torch.float64)
    s = lib.amp_states_at(torch.ones_like(ts, dtype=torch.long), ts)
    jump = (s[1:] - s[:-1]).abs().max()
    assert jump < 0.05 * (s.max(0).values - s.min(0).values).max()
    # Pairs: s_next is the state dt later in the same clip, t within [0, duration - dt].
    gen = torch.Generator().manual_seed(1)
    s0, s1 = lib.sample_amp_pairs(2000, 0.02, gen)
    gen = torch.Generator().manual_seed(1)
    clip = lib.sample_clips(2000, gen)
    t = torch.rand(2000, generator=gen, dtype=torch.float64) * (lib.duration[clip] - 0.02).clamp(min=0)
    torch.testing.assert_close(s0, lib.amp_states_at(clip, t))
    torch.testing.assert_close(s1, lib.amp_states_at(clip, t + 0.02))
    assert s0.shape == (2000, amp_state.DIM) and s0.dtype == torch.float32
    fr = lib.sample_frames(16, torch.Generator().manual_seed(2))
    assert fr["root_quat"].shape == (16, 4) and torch.allclose(fr["root_quat"].norm(dim=-1), torch.ones(16))
    assert set(fr) >= {"root_pos", "joint_q", "root_lin_vel_world", "root_ang_vel_world", "joint_qd", "clip", "time"}
