"""Circular buffer of policy AMP pairs (s, s') on the training device.

The discriminator trains on pairs drawn from many past rollouts, not only the last one, so it does not chase the
current policy (AMP's replay buffer). Preallocated once: written inside the runner's inference-mode rollout, read
outside it by the discriminator update, which is allowed only for tensors created outside inference mode.
"""

from __future__ import annotations

import torch


class ReplayBuffer:
    """Fixed-capacity ring of (s, s') pairs; the oldest pairs are overwritten first."""

    def __init__(self, state_dim: int, capacity: int = 1_000_000, device: str | torch.device = "cpu") -> None:
        if capacity <= 0:
            raise ValueError(f"ReplayBuffer capacity must be positive, got {capacity}.")
        self.state_dim = state_dim
        self.capacity = int(capacity)
        self.device = torch.device(device)
        self.states = torch.zeros(self.capacity, state_dim, device=self.device)
        self.next_states = torch.zeros(self.capacity, state_dim, device=self.device)
        self.insert_pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def insert(self, s: torch.Tensor, s_next: torch.Tensor) -> None:
        """Append a batch of pairs (N, state_dim) x 2; keeps only the newest `capacity` if N exceeds it."""
        if s.shape != s_next.shape or s.ndim != 2 or s.shape[1] != self.state_dim:
            raise ValueError(
                f"ReplayBuffer.insert expects two (N, {self.state_dim}) tensors, got {tuple(s.shape)} and "
                f"{tuple(s_next.shape)}."
            )
        n = min(s.shape[0], self.capacity)
        idx = (self.insert_pos + torch.arange(n, device=self.device)) % self.capacity
        self.states[idx] = s[-n:].to(self.device)
        self.next_states[idx] = s_next[-n:].to(self.device)
        self.insert_pos = (self.insert_pos + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Draw n pairs uniformly with replacement."""
        if self.size == 0:
            raise RuntimeError("ReplayBuffer.sample called on an empty buffer: no policy pairs were inserted yet.")
        idx = torch.randint(0, self.size, (n,), device=self.device)
        return self.states[idx], self.next_states[idx]

    def state_dict(self) -> dict:
        """Filled part only (cloned, so the saved storage is not the whole preallocated ring)."""
        return {
            "states": self.states[: self.size].clone(),
            "next_states": self.next_states[: self.size].clone(),
            "insert_pos": self.insert_pos,
            "size": self.size,
            "capacity": self.capacity,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore contents and cursor; capacity and state size must match (the ring order depends on them)."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"Replay buffer state was saved with capacity {int(state['capacity'])}, this buffer has "
                f"{self.capacity}."
            )
        size = int(state["size"])
        states, next_states = state["states"], state["next_states"]
        if states.shape != (size, self.state_dim) or next_states.shape != states.shape:
            raise ValueError(
                f"Replay buffer state has shapes {tuple(states.shape)} / {tuple(next_states.shape)}, expected "
                f"({size}, {self.state_dim})."
            )
        self.states[:size] = states.to(self.device)
        self.next_states[:size] = next_states.to(self.device)
        self.insert_pos = int(state["insert_pos"])
        self.size = size
