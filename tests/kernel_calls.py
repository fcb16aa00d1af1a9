"""What several kernel test modules share: numpy -> CPU Warp arrays, and staged launches of the task kernels."""

import numpy as np
import warp as wp

from consjump.kernels import gate_events as ge
from consjump.scenes import aliengo


def arr(x, dtype=float) -> wp.array:
    """A CPU Warp array of x, the form the kernels take."""
    return wp.array(np.ascontiguousarray(x), dtype=dtype, device="cpu")


def high_level_observations(q, qd, gate, last_actions, gate_distance_obs=False):
    """o_H (policy) and the critic's observation of n worlds, as numpy arrays, from the kernel the gate env runs."""
    n = len(q)
    policy = wp.zeros((n, ge.policy_dim(gate_distance_obs)), dtype=float, device="cpu")
    critic = wp.zeros((n, ge.critic_dim(gate_distance_obs)), dtype=float, device="cpu")
    wp.launch(ge.high_level_observations, n, [arr(np.ravel(q)), arr(np.ravel(qd)), arr(aliengo.NOMINAL_Q), arr(gate),
                                              arr(last_actions), int(gate_distance_obs), policy, critic], device="cpu")
    return policy.numpy(), critic.numpy()
