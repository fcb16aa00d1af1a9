"""Actuators: PD to q_nominal + scale * action (analytic), or an MLP actuator network on the recent position
errors and velocities; both with per-joint motor strength, calibration offset, a latency of whole substeps, and
the motor's torque-speed limits. Run once per physics substep, writing joint_f."""

import warp as wp

from consjump.kernels.frames import DOFS_PER_WORLD, joint_pos, joint_vel


@wp.kernel
def latch_targets(
    actions: wp.array2d(dtype=float),
    nominal_q: wp.array(dtype=float),
    action_scale: float,
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
):
    """Shift the newest joint target into target_prev and latch the policy's action as the new target."""
    w, j = wp.tid()
    target_prev[w, j] = target_new[w, j]
    target_new[w, j] = nominal_q[j] + action_scale * actions[w, j]


@wp.func
def position_error(
    joint_q: wp.array(dtype=float),
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    delay_substeps: wp.array(dtype=int),
    substep: int,
    motor_offset: wp.array2d(dtype=float),
    w: int,
    j: int,
) -> float:
    """Target + calibration offset - q, where a world with latency d substeps still sees the previous target
    during the first d substeps of a step."""
    target = target_new[w, j]
    if substep < delay_substeps[w]:
        target = target_prev[w, j]
    return target + motor_offset[w, j] - joint_pos(joint_q, w, j)


@wp.func
def apply_torque(
    tau: float,
    qd: float,
    motor_limits: wp.array(dtype=wp.vec2),
    torques: wp.array2d(dtype=float),
    joint_f: wp.array(dtype=float),
    w: int,
    j: int,
):
    """Clip to what the motor can give at this speed, then record it and write it as the joint's generalised
    force. motor_limits[j] = (peak torque, no-load speed): a DC motor's torque-speed line (as Isaac Lab's DC
    motor), so the peak torque is available at rest and driving torque falls to zero at the no-load speed, while
    braking keeps the peak. Without it a policy finds metre-high jumps that no real motor can power."""
    peak = motor_limits[j][0]
    speed = qd / motor_limits[j][1]
    hi = wp.clamp(peak * (1.0 - speed), 0.0, peak)
    lo = wp.clamp(peak * (-1.0 - speed), -peak, 0.0)
    clipped = wp.clamp(tau, lo, hi)
    torques[w, j] = clipped
    joint_f[w * DOFS_PER_WORLD + 6 + j] = clipped


@wp.kernel
def pd_torques(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    delay_substeps: wp.array(dtype=int),
    substep: int,
    kp: float,
    kd: float,
    motor_strength: wp.array2d(dtype=float),
    motor_offset: wp.array2d(dtype=float),
    motor_limits: wp.array(dtype=wp.vec2),
    torques: wp.array2d(dtype=float),
    joint_f: wp.array(dtype=float),
):
    w, j = wp.tid()
    err = position_error(joint_q, target_prev, target_new, delay_substeps, substep, motor_offset, w, j)
    qd = joint_vel(joint_qd, w, j)
    tau = motor_strength[w, j] * (kp * err - kd * qd)
    apply_torque(tau, qd, motor_limits, torques, joint_f, w, j)


NET_MAX_WIDTH = 64  # widest layer net_torques can hold in its local vectors
NET_ACTIVATIONS = ("softsign", "tanh", "elu", "relu")  # index = the activation code net_torques takes
vec64 = wp.types.vector(length=NET_MAX_WIDTH, dtype=float)


@wp.func
def _activate(x: float, code: int) -> float:
    if code == 0:
        return x / (1.0 + wp.abs(x))
    if code == 1:
        return wp.tanh(x)
    if code == 2:
        if x > 0.0:
            return x
        return wp.exp(x) - 1.0
    return wp.max(x, 0.0)


@wp.kernel
def net_torques(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    delay_substeps: wp.array(dtype=int),
    substep: int,
    weights: wp.array(dtype=float),
    biases: wp.array(dtype=float),
    layer_sizes: wp.array(dtype=int),
    weight_offsets: wp.array(dtype=int),
    bias_offsets: wp.array(dtype=int),
    num_layers: int,
    activation: int,
    err_hist: wp.array2d(dtype=wp.vec3),
    vel_hist: wp.array2d(dtype=wp.vec3),
    motor_strength: wp.array2d(dtype=float),
    motor_offset: wp.array2d(dtype=float),
    motor_limits: wp.array(dtype=wp.vec2),
    torques: wp.array2d(dtype=float),
    joint_f: wp.array(dtype=float),
):
    """Shift this substep's position error and velocity into the (t, t-1, t-2) histories, then evaluate the MLP
    on [err t, t-1, t-2, vel t, t-1, t-2]: layer l has weights (out, in) row-major at weight_offsets[l], the
    activation between layers, none after the last. Latency as in pd_torques."""
    w, j = wp.tid()
    err = position_error(joint_q, target_prev, target_new, delay_substeps, substep, motor_offset, w, j)
    e = err_hist[w, j]
    v = vel_hist[w, j]
    e = wp.vec3(err, e[0], e[1])
    v = wp.vec3(joint_vel(joint_qd, w, j), v[0], v[1])
    err_hist[w, j] = e
    vel_hist[w, j] = v
    h = vec64()
    for k in range(3):
        h[k] = e[k]
        h[3 + k] = v[k]
    for layer in range(num_layers):
        n_in = layer_sizes[layer]
        n_out = layer_sizes[layer + 1]
        wo = weight_offsets[layer]
        out = vec64()
        for o in range(n_out):
            acc = biases[bias_offsets[layer] + o]
            for i in range(n_in):
                acc += weights[wo + o * n_in + i] * h[i]
            if layer < num_layers - 1:
                acc = _activate(acc, activation)
            out[o] = acc
        h = out
    apply_torque(motor_strength[w, j] * h[0], joint_vel(joint_qd, w, j), motor_limits, torques, joint_f, w, j)


@wp.kernel
def clear_net_history(mask: wp.array(dtype=wp.bool), err_hist: wp.array2d(dtype=wp.vec3),
                      vel_hist: wp.array2d(dtype=wp.vec3)):
    """A reset world starts with no motion history, as it would after power-on."""
    w, j = wp.tid()
    if mask[w]:
        err_hist[w, j] = wp.vec3()
        vel_hist[w, j] = wp.vec3()
