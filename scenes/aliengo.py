"""Unitree Aliengo constants: the one place that names joints, limits, gains and the nominal pose.

Figures come from Unitree's aliengo.urdf (masses, offsets, limits); torque limits are the motor figures the
issue fixes (35.278 Nm hip/thigh, 44.4 Nm calf). Everything else in ConsJump reads them from here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MODEL_FILE = Path(__file__).parent / "assets" / "aliengo.xml"

LEG_NAMES = ("FL", "FR", "RL", "RR")
JOINT_KINDS = ("hip", "thigh", "calf")
JOINT_NAMES = tuple(f"{leg}_{kind}_joint" for leg in LEG_NAMES for kind in JOINT_KINDS)
FOOT_NAMES = tuple(f"{leg}_foot" for leg in LEG_NAMES)
NUM_JOINTS = 12
NUM_LEGS = 4

# Kinematics (base frame: x forward, y left, z up).
HIP_OFFSETS = np.array([[0.2399, 0.051], [0.2399, -0.051], [-0.2399, 0.051], [-0.2399, -0.051]])
THIGH_OFFSET_Y = np.array([0.083, -0.083, 0.083, -0.083])  # hip joint -> thigh joint, along y
THIGH_LENGTH = 0.25
CALF_LENGTH = 0.25
FOOT_RADIUS = 0.0265
TRUNK_HALF_LENGTH = 0.3235  # the trunk's collision box, half its length along x (assets/aliengo.xml)

# Mass of the whole robot in the URDF (trunk 9.041 + imu 0.001 + 4 x (hip, thigh, calf, foot)).
TOTAL_MASS = 20.638

JOINT_LOWER = np.tile([-1.2217304764, -1.0471975512, -2.77507351067], NUM_LEGS)
JOINT_UPPER = np.tile([1.2217304764, 4.18879020479, -0.645771823238], NUM_LEGS)
TORQUE_LIMITS = np.tile([35.278, 35.278, 44.4], NUM_LEGS)
VELOCITY_LIMITS = np.tile([20.0, 20.0, 16.0], NUM_LEGS)  # rad/s (URDF); the actuator's no-load speeds


def no_load_speeds(no_load_speed_scale: float = 1.0) -> np.ndarray:
    """The actuator's no-load speeds (rad/s, per joint): the URDF's velocity limits times
    ActuatorConfig.no_load_speed_scale. The sim, the export contract and motor_torque_bounds all read them here."""
    return VELOCITY_LIMITS * no_load_speed_scale


def motor_torque_bounds(joint_qd: np.ndarray, no_load_speed_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) torque the DC-motor line allows at joint velocities (..., 12), in numpy: the line that
    consjump.kernels.actuator.apply_torque clips to, for tests and for analyses of recorded rollouts."""
    speed = joint_qd / no_load_speeds(no_load_speed_scale)
    return (np.clip(TORQUE_LIMITS * (-1 - speed), -TORQUE_LIMITS, 0),
            np.clip(TORQUE_LIMITS * (1 - speed), 0, TORQUE_LIMITS))


def on_torque_line(torques: np.ndarray, joint_qd: np.ndarray, no_load_speed_scale: float = 1.0,
                   share: float = 0.98) -> np.ndarray:
    """(..., 12) bool: the motor gives at least `share` of the torque its line allows at that joint speed, in the
    direction it allows any (the take-off analyses of benchmarks/leap_limits.py and jump_limit.py)."""
    lo, hi = motor_torque_bounds(joint_qd, no_load_speed_scale)
    return ((torques >= share * hi) & (hi > 0)) | ((torques <= share * lo) & (lo < 0))

# Nominal standing pose: the action is an offset from it (hip 0, thigh 0.8 front / 1.0 rear, calf -1.5).
NOMINAL_Q = np.array([0.0, 0.8, -1.5, 0.0, 0.8, -1.5, 0.0, 1.0, -1.5, 0.0, 1.0, -1.5])
DEFAULT_KP = 40.0
DEFAULT_KD = 1.0

# Bodies whose contact with the ground ends an episode.
FALL_BODY_KINDS = ("trunk", "hip", "thigh")
