"""Episode ends: falls (trunk/hip/thigh on the ground, roll or pitch past a limit), a non-finite state (counted,
then reset so it cannot spread), and time-outs (truncations, which the critic bootstraps through)."""

import warp as wp

from consjump.kernels.frames import COORDS_PER_WORLD, DOFS_PER_WORLD, base_quat, projected_gravity

STATE_ABS_LIMIT = 1.0e3  # |q| or |qd| above this is treated like NaN: the world has blown up


@wp.kernel
def low_level_terminations(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    fall_contact: wp.array(dtype=int),
    max_tilt: float,
    max_episode_length: int,
    episode_length: wp.array(dtype=int),
    terminated: wp.array(dtype=float),
    truncated: wp.array(dtype=float),
    done: wp.array(dtype=float),
    non_finite: wp.array(dtype=int),
    non_finite_count: wp.array(dtype=int),
):
    w = wp.tid()
    bad = int(0)
    for i in range(COORDS_PER_WORLD):
        x = joint_q[w * COORDS_PER_WORLD + i]
        if not wp.isfinite(x) or wp.abs(x) > STATE_ABS_LIMIT:
            bad = 1
    for i in range(DOFS_PER_WORLD):
        x = joint_qd[w * DOFS_PER_WORLD + i]
        if not wp.isfinite(x) or wp.abs(x) > STATE_ABS_LIMIT:
            bad = 1
    fell = fall_contact[w] != 0
    if bad == 0:
        g = projected_gravity(base_quat(joint_q, w))
        roll = wp.atan2(-g[1], -g[2])
        pitch = wp.asin(wp.clamp(g[0], -1.0, 1.0))
        fell = fell or wp.abs(roll) > max_tilt or wp.abs(pitch) > max_tilt
    else:
        wp.atomic_add(non_finite_count, 0, 1)
    episode_length[w] = episode_length[w] + 1
    term = fell or bad != 0
    trunc = (not term) and episode_length[w] >= max_episode_length
    non_finite[w] = bad
    terminated[w] = wp.where(term, 1.0, 0.0)
    truncated[w] = wp.where(trunc, 1.0, 0.0)
    done[w] = wp.where(term or trunc, 1.0, 0.0)


@wp.kernel
def zero_non_finite_rewards(
    non_finite: wp.array(dtype=int),
    reward: wp.array(dtype=float),
    terms: wp.array2d(dtype=float),
    episode_sums: wp.array2d(dtype=float),
):
    """A blown-up world's transition carries no reward, so NaN never reaches the learner or the logs."""
    w = wp.tid()
    if non_finite[w] == 0:
        return
    reward[w] = 0.0
    for i in range(terms.shape[1]):
        terms[w, i] = 0.0
        episode_sums[w, i] = 0.0
