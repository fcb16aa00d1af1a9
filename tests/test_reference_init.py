"""Reference-state initialisation: motion frames become Newton coordinates at the world origin, turned by yaw."""

import numpy as np
import torch

from consjump.envs.reference_init import frames_to_states
from consjump.motions import MotionLibrary
from tests.reference import quat_to_matrix


def _rot_z(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_frames_become_states_rotated_by_yaw():
    lib = MotionLibrary.load(None)
    frames = lib.sample_frames(16, torch.Generator().manual_seed(0))
    yaw = torch.linspace(-3.0, 3.0, 16)
    q, qd = frames_to_states(frames, yaw)
    assert q.shape == (16, 19) and qd.shape == (16, 18)
    np.testing.assert_allclose(q[:, :2], 0.0)
    np.testing.assert_allclose(q[:, 2], frames["root_pos"][:, 2])
    np.testing.assert_allclose(q[:, 7:], frames["joint_q"])
    np.testing.assert_allclose(qd[:, 6:], frames["joint_qd"])
    for i in range(16):
        rz = _rot_z(float(yaw[i]))
        # orientation: R(q) = Rz(yaw) R(q_clip); velocities turn with the same rotation
        np.testing.assert_allclose(quat_to_matrix(q[i, 3:7].numpy()),
                                   rz @ quat_to_matrix(frames["root_quat"][i].numpy()), atol=1e-5)
        np.testing.assert_allclose(qd[i, :3].numpy(), rz @ frames["root_lin_vel_world"][i].numpy(), atol=1e-5)
        np.testing.assert_allclose(qd[i, 3:6].numpy(), rz @ frames["root_ang_vel_world"][i].numpy(), atol=1e-5)
    np.testing.assert_allclose(torch.linalg.norm(q[:, 3:7], dim=1), 1.0, atol=1e-6)


def test_env_starts_episodes_from_reference_frames():
    from consjump.envs.low_level import LowLevelEnv
    from tests.test_env import quiet_cfg

    lib = MotionLibrary.load(None)
    frames = lib.sample_frames(3, torch.Generator().manual_seed(1))
    env = LowLevelEnv(quiet_cfg(3))  # yaw_range 0: the frames keep their heading
    env.set_reference_init(lambda n, gen: {k: v[:n] for k, v in frames.items()}, fraction=1.0)
    env.reset_worlds(torch.ones(3, dtype=torch.bool))
    q, qd = frames_to_states(frames, torch.zeros(3))
    np.testing.assert_allclose(env.sim.state_0.joint_q.numpy().reshape(3, 19), q.numpy(), atol=1e-6)
    np.testing.assert_allclose(env.sim.state_0.joint_qd.numpy().reshape(3, 18), qd.numpy(), atol=1e-6)
