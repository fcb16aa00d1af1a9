"""Resets of the worlds whose episode ended, gated by the done mask so they can live in a captured graph:
initial states, per-episode motor randomisation, command resampling, and bookkeeping.

Randomness comes from a persistent per-world RNG state (uint32), so a seed fixes a run and graph replays draw
fresh numbers.
"""

import warp as wp

from consjump.kernels.frames import COORDS_PER_WORLD, DOFS_PER_WORLD


@wp.kernel
def seed_rng(seed: int, rng: wp.array(dtype=wp.uint32)):
    w = wp.tid()
    rng[w] = wp.rand_init(seed, w)


@wp.kernel
def sample_nominal_init(
    rng: wp.array(dtype=wp.uint32),
    nominal_q: wp.array(dtype=float),
    base_height: float,
    joint_noise: float,
    yaw_range: float,
    init_q: wp.array2d(dtype=float),
    init_qd: wp.array2d(dtype=float),
):
    """Standing pose at the origin of each world with a random heading and small joint noise."""
    w = wp.tid()
    s = rng[w]
    yaw = yaw_range * (2.0 * wp.randf(s) - 1.0)
    q = wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), yaw)
    init_q[w, 0] = 0.0
    init_q[w, 1] = 0.0
    init_q[w, 2] = base_height
    for i in range(4):
        init_q[w, 3 + i] = q[i]
    for j in range(12):
        init_q[w, 7 + j] = nominal_q[j] + joint_noise * (2.0 * wp.randf(s) - 1.0)
    for i in range(DOFS_PER_WORLD):
        init_qd[w, i] = 0.0
    rng[w] = s


@wp.kernel
def reset_done_worlds(
    done: wp.array(dtype=float),
    init_q: wp.array2d(dtype=float),
    init_qd: wp.array2d(dtype=float),
    rng: wp.array(dtype=wp.uint32),
    strength_lo: float,
    strength_hi: float,
    offset_lo: float,
    offset_hi: float,
    delay_lo: int,
    delay_hi: int,
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    motor_strength: wp.array2d(dtype=float),
    motor_offset: wp.array2d(dtype=float),
    delay_substeps: wp.array(dtype=int),
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    last_actions: wp.array2d(dtype=float),
    joint_qd_prev: wp.array2d(dtype=float),
    flight_timer: wp.array(dtype=float),
    episode_length: wp.array(dtype=int),
    episode_sums: wp.array2d(dtype=float),
    episode_sums_final: wp.array2d(dtype=float),
    world_mask: wp.array(dtype=wp.bool),
):
    w = wp.tid()
    is_done = done[w] != 0.0
    world_mask[w] = is_done
    if not is_done:
        return
    for i in range(COORDS_PER_WORLD):
        joint_q[w * COORDS_PER_WORLD + i] = init_q[w, i]
    for i in range(DOFS_PER_WORLD):
        joint_qd[w * DOFS_PER_WORLD + i] = init_qd[w, i]
    s = rng[w]
    for j in range(12):
        motor_strength[w, j] = strength_lo + (strength_hi - strength_lo) * wp.randf(s)
        motor_offset[w, j] = offset_lo + (offset_hi - offset_lo) * wp.randf(s)
        target_prev[w, j] = init_q[w, 7 + j]
        target_new[w, j] = init_q[w, 7 + j]
        last_actions[w, j] = 0.0
        joint_qd_prev[w, j] = init_qd[w, 6 + j]
    delay_substeps[w] = wp.randi(s, delay_lo, delay_hi + 1)
    rng[w] = s
    flight_timer[w] = 0.0
    episode_length[w] = 0
    for i in range(episode_sums.shape[1]):
        episode_sums_final[w, i] = episode_sums[w, i]
        episode_sums[w, i] = 0.0


@wp.kernel
def resample_commands(
    done: wp.array(dtype=float),
    episode_length: wp.array(dtype=int),
    resample_steps: int,
    rng: wp.array(dtype=wp.uint32),
    lo: wp.vec3,
    hi: wp.vec3,
    in_place_share: float,
    commands: wp.array2d(dtype=float),
):
    """New (v_x, v_y, w_z) at reset and every resample_steps control steps (resample_steps <= 0: only at reset).

    A share `in_place_share` of the draws keeps its w_z but zeroes v_x and v_y (turning in place), which a uniform
    v_x range otherwise makes rare (v_x < 0.1 m/s in 4% of draws over [0, 2.4])."""
    w = wp.tid()
    periodic = resample_steps > 0 and episode_length[w] > 0 and episode_length[w] % resample_steps == 0
    if done[w] == 0.0 and not periodic:
        return
    s = rng[w]
    for i in range(3):
        commands[w, i] = lo[i] + (hi[i] - lo[i]) * wp.randf(s)
    if in_place_share > 0.0 and wp.randf(s) < in_place_share:
        commands[w, 0] = 0.0
        commands[w, 1] = 0.0
    rng[w] = s


@wp.kernel
def end_of_step_bookkeeping(
    joint_qd: wp.array(dtype=float),
    actions: wp.array2d(dtype=float),
    last_actions: wp.array2d(dtype=float),
    joint_qd_prev: wp.array2d(dtype=float),
):
    """Remember this step's action and joint velocities for the action-rate and acceleration terms."""
    w, j = wp.tid()
    last_actions[w, j] = actions[w, j]
    joint_qd_prev[w, j] = joint_qd[w * DOFS_PER_WORLD + 6 + j]
