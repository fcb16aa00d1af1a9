"""Tiny stand-ins for the low-level env and the motion library, for AMP tests that must not need the simulator.

FakeAMPEnv implements rsl_rl 5.5.1's VecEnv with the AMP contract of consjump.training.amp: observation groups
"policy", "critic", "amp", and extras["time_outs"] plus extras["amp_terminal"] (pre-reset AMP states).
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from rsl_rl.env import VecEnv

AMP_DIM = 43


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """Tensors here are tiny: one intra-op thread is faster, ~6x faster while others load the 2 cores."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


class FakeAMPEnv(VecEnv):
    """Linear toy dynamics on a 43-d state; an env ends on time-out or when |state[0]| > 2.5, then auto-resets."""

    def __init__(
        self,
        num_envs: int = 8,
        num_actions: int = 12,
        policy_dim: int = 45,
        critic_dim: int = 48,
        max_episode_length: int = 20,
        seed: int = 0,
    ) -> None:
        self.num_envs = num_envs
        self.num_actions = num_actions
        self.policy_dim = policy_dim
        self.critic_dim = critic_dim
        self.max_episode_length = max_episode_length
        self.device = "cpu"
        self.cfg = {"name": "fake_amp_env"}
        self.generator = torch.Generator().manual_seed(seed)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.state = self._initial_states(num_envs)

    def _initial_states(self, n: int) -> torch.Tensor:
        return 0.1 * torch.randn(n, AMP_DIM, generator=self.generator)

    def _features(self, dim: int) -> torch.Tensor:
        reps = -(-dim // AMP_DIM)
        return self.state.repeat(1, reps)[:, :dim].clone()

    def get_observations(self) -> TensorDict:
        return TensorDict(
            {
                "policy": self._features(self.policy_dim),
                "critic": self._features(self.critic_dim),
                "amp": self.state.clone(),
            },
            batch_size=[self.num_envs],
        )

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        drive = torch.zeros(self.num_envs, AMP_DIM)
        drive[:, : self.num_actions] = actions.clamp(-1.0, 1.0)
        self.state = 0.9 * self.state + 0.1 * drive + 0.01 * torch.randn(self.state.shape, generator=self.generator)
        self.episode_length_buf += 1
        rewards = -self.state.square().mean(dim=1)
        terminated = self.state[:, 0].abs() > 2.5
        time_outs = self.episode_length_buf >= self.max_episode_length
        dones = terminated | time_outs
        amp_terminal = self.state.clone()
        reset = dones.nonzero(as_tuple=True)[0]
        self.state[reset] = self._initial_states(len(reset))
        self.episode_length_buf[reset] = 0
        extras = {"time_outs": time_outs, "amp_terminal": amp_terminal, "log": {"/fake/state_norm": rewards.mean()}}
        return self.get_observations(), rewards, dones.long(), extras


def fake_reference_sampler(n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Reference pairs from a distribution the toy policy does not produce: s ~ N(1, 0.2), s' = s + small step."""
    s = 1.0 + 0.2 * torch.randn(n, AMP_DIM)
    return s, s + 0.01 * torch.randn(n, AMP_DIM)
