"""The gate task's left-right symmetry, for rsl_rl's Symmetry extension (Mittal et al., ICRA 2024).

Every episode starts facing +x, the gate ranges are symmetric in y and the robot is symmetric about its sagittal
plane, so the world mirrored through the x-z plane is as likely as the world itself: a gate at y and a turn at w_z
are one at -y and a turn at -w_z. `mirror_gate_batch` is rsl_rl's `data_augmentation_func`: it appends each
sample's mirror image, so the policy learns from both sides of every episode (data augmentation) or is held to
act alike on both (mirror loss). Why: the shipped gate policy is lopsided (TRAINING.md, session 20).

Mirror of each o_H term (kernels/gate_events.py, SPEC eq. 8): base angular velocity (base frame) (-x, y, -z);
projected gravity (x, -y, z); joint positions and velocities with FL <-> FR and RL <-> RR swapped and the hip
(abduction) joints negated (the nominal pose's hips are 0, so q - q_nominal mirrors the same way); dphi_z, an
unsigned angle, unchanged; d_BG (world frame) (x, -y, z); a_H_{t-1} and the action (v_x, w_z) -> (v_x, -w_z) as
commands, i.e. raw outputs w -> -w - 2 * offset_w; l_out, l_in and the gate distance unchanged; the critic's base
linear velocity (world frame) (x, -y, z)."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from consjump.kernels import gate_events as ge
from consjump.kernels.observations import BASE_ANG_VEL, GRAVITY, JOINT_POS, JOINT_VEL
from consjump.scenes import aliengo

LEG_MIRROR = (1, 0, 3, 2)  # FL <-> FR, RL <-> RR, in aliengo.LEG_NAMES order
SYMMETRY_FUNC = "consjump.training.symmetry:mirror_gate_batch"
ACTION_W_Z = 1  # the action's w_z, after v_x
LAST_ACTION_W_Z = ge.LAST_ACTION + ACTION_W_Z  # o_H's a_H_{t-1}


def joint_mirror() -> tuple[list[int], list[float]]:
    """Source index and sign of each of the 12 joints of the mirrored robot."""
    kinds = len(aliengo.JOINT_KINDS)
    index = [LEG_MIRROR[j // kinds] * kinds + j % kinds for j in range(aliengo.NUM_JOINTS)]
    sign = [-1.0 if aliengo.JOINT_KINDS[j % kinds] == "hip" else 1.0 for j in range(aliengo.NUM_JOINTS)]
    return index, sign


def observation_mirror(gate_distance_obs: bool, critic: bool) -> tuple[list[int], list[float]]:
    """Source index and sign of each value of the mirrored o_H (critic: with the base velocity after it)."""
    j_index, j_sign = joint_mirror()
    index = [BASE_ANG_VEL + i for i in range(3)] + [GRAVITY + i for i in range(3)]
    index += [JOINT_POS + i for i in j_index] + [JOINT_VEL + i for i in j_index]
    sign = [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0] + j_sign + j_sign  # axial (-x, y, -z), then polar (x, -y, z)
    index += list(range(ge.YAW_ALIGNMENT, ge.POLICY_DIM))  # dphi_z, d_BG, a_H_{t-1}, l_out, l_in
    sign += [1.0, 1.0, -1.0, 1.0, 1.0, -1.0, 1.0, 1.0]
    if gate_distance_obs:
        index.append(ge.GATE_DISTANCE)
        sign.append(1.0)
    if critic:
        start = ge.policy_dim(gate_distance_obs)
        index += [start, start + 1, start + 2]
        sign += [1.0, -1.0, 1.0]
    return index, sign


def _mirror(x: torch.Tensor, index: list[int], sign: list[float], shift: list[float] | None = None) -> torch.Tensor:
    out = x[..., index] * torch.tensor(sign, dtype=x.dtype, device=x.device)
    return out if shift is None else out + torch.tensor(shift, dtype=x.dtype, device=x.device)


def _check_symmetric(env) -> None:
    low, high = env.cfg.actions.w_z
    if abs(low + high) > 1e-6:
        raise ValueError(f"symmetry needs a w_z command range symmetric about 0 (actions.w_z), got {(low, high)}")


def mirror_gate_batch(env, obs: TensorDict | None = None, actions: torch.Tensor | None = None):
    """rsl_rl's data_augmentation_func: (obs, actions) with each batch followed by its mirror image (None stays
    None). `env` is the GateEnv (its o_H layout and command offset)."""
    _check_symmetric(env)
    offset_w = float(env.cfg.actions.offset[ACTION_W_Z])
    a_index, a_sign, a_shift = [0, 1], [1.0, -1.0], [0.0, -2.0 * offset_w]
    obs_out = actions_out = None
    if obs is not None:
        mirrored = {}
        for key in obs.keys():
            if key not in ("policy", "critic"):
                raise ValueError(f"no mirror for the observation group {key!r} (gate env groups: policy, critic)")
            index, sign = observation_mirror(env.cfg.gate_distance_obs, critic=key == "critic")
            shift = [0.0] * len(index)
            shift[LAST_ACTION_W_Z] = a_shift[ACTION_W_Z]  # a_H_{t-1} is a raw output, as the action
            mirrored[key] = _mirror(obs[key], index, sign, shift)
        obs_out = torch.cat([obs, TensorDict(mirrored, batch_size=obs.batch_size, device=obs.device)], 0)
    if actions is not None:
        actions_out = torch.cat([actions, _mirror(actions, a_index, a_sign, a_shift)], 0)
    return obs_out, actions_out


def symmetry_cfg(mode: str, mirror_loss_coeff: float | None = None) -> dict | None:
    """rsl_rl's algorithm.symmetry_cfg for `train high --symmetry MODE`: off, augment (mirrored samples in every
    mini-batch) or mirror-loss (an auxiliary loss holding the actor to act alike on both sides, weight
    mirror_loss_coeff, default 1)."""
    if mode not in ("off", "augment", "mirror-loss"):
        raise ValueError(f"--symmetry must be off, augment or mirror-loss, got {mode!r}")
    if mirror_loss_coeff is not None and mode != "mirror-loss":
        raise ValueError(f"--mirror-loss-coeff weighs --symmetry mirror-loss, not --symmetry {mode}")
    if mirror_loss_coeff is not None and mirror_loss_coeff < 0:
        raise ValueError(f"--mirror-loss-coeff must be >= 0, got {mirror_loss_coeff}")
    if mode == "off":
        return None
    mirror_loss = mode == "mirror-loss"
    coeff = 1.0 if mirror_loss_coeff is None else mirror_loss_coeff
    return {"data_augmentation_func": SYMMETRY_FUNC, "use_data_augmentation": not mirror_loss,
            "use_mirror_loss": mirror_loss, "mirror_loss_coeff": coeff if mirror_loss else 0.0}
