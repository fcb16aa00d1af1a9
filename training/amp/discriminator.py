"""Least-squares AMP discriminator on pairs of consecutive AMP states (s, s').

The discriminator scores reference pairs towards +1 and policy pairs towards -1 (LSGAN, Mao et al. 2017, as used by
AMP, Peng et al. 2021). Its inputs are normalised by one running normaliser per AMP state, shared by s and s', so the
style reward does not depend on the units of the features (joint angles next to base heights).
"""

from __future__ import annotations

import torch
from torch import nn

from rsl_rl.modules import MLP, EmpiricalNormalization


def lsgan_loss(d_reference: torch.Tensor, d_policy: torch.Tensor) -> torch.Tensor:
    """Least-squares GAN loss: 0.5 * (mean((D_ref - 1)^2) + mean((D_pol + 1)^2))."""
    return 0.5 * ((d_reference - 1.0).square().mean() + (d_policy + 1.0).square().mean())


def gradient_penalty(d: torch.Tensor, x: torch.Tensor, weight: float) -> torch.Tensor:
    """weight * mean ||dD/dx||^2 for scores d = D(x); x must require grad (the normalised reference pairs).

    It keeps D flat on the reference data, the usual guard against the discriminator saturating and the style reward
    collapsing.
    """
    (grad,) = torch.autograd.grad(d.sum(), x, create_graph=True)
    return weight * grad.square().sum(dim=-1).mean()


def style_reward_from_scores(d: torch.Tensor, scale: float = 1.0) -> torch.Tensor:
    """AMP style reward scale * max(0, 1 - 0.25 (D - 1)^2): 1 at D = +1 (reference-like), 0 at D <= -1."""
    return scale * torch.clamp(1.0 - 0.25 * (d - 1.0).square(), min=0.0)


class Discriminator(nn.Module):
    """MLP D(norm(s), norm(s')) -> scalar score, with the running normaliser of the AMP state inside.

    Keeping the normaliser in the module puts its statistics in the same state dict as the weights, so a checkpoint
    can never pair weights with the wrong statistics.
    """

    def __init__(
        self,
        state_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (1024, 512),
        activation: str = "lrelu",
        reward_scale: float = 1.0,
    ) -> None:
        super().__init__()
        self.state_dim = state_dim
        self.reward_scale = reward_scale
        # No sample cap: at 5480 envs a 1e8 cap (rsl_rl's RND choice) would freeze the statistics after ~40
        # iterations, while the policy's motion still changes; the count-weighted mean settles on its own.
        self.normalizer = EmpiricalNormalization(shape=[state_dim])
        self.mlp = MLP(2 * state_dim, 1, hidden_dims, activation)

    @property
    def head(self) -> nn.Linear:
        """The output layer (it gets its own, stronger weight decay)."""
        return self.mlp[-1]

    def trunk_parameters(self) -> list[nn.Parameter]:
        """All MLP parameters except the output layer's."""
        head = {id(p) for p in self.head.parameters()}
        return [p for p in self.mlp.parameters() if id(p) not in head]

    def normalize_pair(self, s: torch.Tensor, s_next: torch.Tensor) -> torch.Tensor:
        """Concatenate the normalised states: the input D is trained and penalised on."""
        return torch.cat((self.normalizer(s), self.normalizer(s_next)), dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Score already normalised pairs x (N, 2 * state_dim) -> (N,)."""
        return self.mlp(x).squeeze(-1)

    def score(self, s: torch.Tensor, s_next: torch.Tensor) -> torch.Tensor:
        """Score raw pairs (N, state_dim) x 2 -> (N,)."""
        return self(self.normalize_pair(s, s_next))

    @torch.no_grad()
    def style_reward(self, s: torch.Tensor, s_next: torch.Tensor) -> torch.Tensor:
        """Style reward of raw pairs (N,), without gradient (it is a reward, not a loss)."""
        return style_reward_from_scores(self.score(s, s_next), self.reward_scale)

    @torch.no_grad()
    def update_normalization(self, *states: torch.Tensor) -> None:
        """Fold batches of raw AMP states into the running statistics (no-op in eval mode)."""
        self.normalizer.update(torch.cat(states, dim=0))
