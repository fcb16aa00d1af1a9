"""AMPPPO: rsl_rl's PPO plus an adversarial motion prior, plugged in through OnPolicyRunner (no fork).

Hooks (the same ones rsl_rl's RND extension uses):
- ``process_env_step``: builds the policy pair (s, s') of the step, scores it with the discriminator, adds the style
  reward to the env reward and stores the pair in the replay buffer.
- ``update``: runs PPO's update, then as many discriminator steps as PPO ran mini-batches
  (num_learning_epochs x num_mini_batches). The discriminator has its own optimiser and shares no data or loss with
  PPO, so running its steps after the PPO loop gives the same updates as interleaving them.
- ``save`` / ``load``: discriminator (with its normaliser), its optimiser and the replay buffer go into the rsl_rl
  checkpoint dict next to PPO's entries; everything is tensors, numbers and plain dicts (torch.load weights_only=True).
- ``broadcast_parameters``: multi-GPU runs (rsl_rl's ``multi_gpu_cfg``, one process per GPU) keep one discriminator:
  rank 0's weights and normaliser are broadcast at the start of ``learn``, and every discriminator step averages its
  gradients over the ranks before the optimiser step, as PPO does for actor and critic. The normaliser stays the same
  on every rank because rsl_rl's EmpiricalNormalization all-reduces each batch's count, mean and variance whenever a
  process group exists, so each update folds in the union of the ranks' batches. Each rank keeps its own replay
  buffer (its own envs' pairs) and draws its own reference pairs; the logged AMP diagnostics are rank 0's.

Environment contract (rsl_rl 5.5.1 VecEnv):
- observations TensorDict group ``"amp"``: the AMP state s_t, shape (num_envs, D), float32, D = 43 for ConsJump
  (layout in consjump.amp_state). After an auto-reset it holds the new episode's first state.
- ``extras["amp_terminal"]``: shape (num_envs, D), present on every step; rows where ``dones`` is set hold the AMP
  state reached by the step *before* the reset (the true s_{t+1} of the ended episode); other rows are ignored.
- observation tensors returned by ``step`` must be fresh tensors, not buffers the next ``step`` overwrites in place
  (rsl_rl's rollout storage already relies on this; AMPPPO checks it for the "amp" group).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import torch
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import reduce_gradients_in_buckets

from .discriminator import Discriminator, gradient_penalty, lsgan_loss
from .replay_buffer import ReplayBuffer

AMP_OBS_GROUP = "amp"
"""Observation group that carries the AMP state."""

AMP_TERMINAL_KEY = "amp_terminal"
"""extras key with the pre-reset AMP state of envs that are done in this step."""

ReferenceSampler = Callable[[int], tuple[torch.Tensor, torch.Tensor]]
"""(n) -> (s, s_next), two (n, D) tensors of consecutive reference AMP states."""


@dataclasses.dataclass
class AMPConfig:
    """Settings of the adversarial motion prior (``cfg["algorithm"]["amp_cfg"]``)."""

    hidden_dims: tuple[int, ...] | list[int] = (1024, 512)
    """Discriminator MLP (SPEC)."""
    activation: str = "lrelu"
    """rsl_rl activation name; LeakyReLU per SPEC."""
    learning_rate: float = 1.0e-4
    """Adam learning rate of the discriminator, constant (PPO's KL schedule says nothing about D)."""
    weight_decay_trunk: float = 1.0e-3
    """L2 on the hidden layers, as in the authors' legged_gym AMP code."""
    weight_decay_head: float = 1.0e-1
    """Stronger L2 on the output layer (authors' code): keeps scores from drifting far past +-1."""
    grad_penalty_weight: float = 10.0
    """Weight of the gradient penalty on reference pairs (w.r.t. normalised inputs)."""
    style_reward_scale: float = 1.0
    """Style reward = scale * max(0, 1 - 0.25 (D - 1)^2); SPEC weight 1.0 (the authors' code used 2)."""
    env_reward_coef: float = 1.0
    """Multiplies the env reward; the env already returns 0.8 task + 0.5 regularisation, hence 1.0."""
    style_reward_coef: float = 0.2
    """Multiplies the style reward: a_S = 0.2 (SPEC)."""
    replay_buffer_capacity: int = 1_000_000
    """Policy pairs kept for discriminator training."""
    batch_size: int | None = None
    """Pairs per discriminator step, policy and reference each; None: PPO's mini-batch size."""
    save_replay_buffer: bool = True
    """Store the replay buffer in checkpoints (exact resume). Full at 1e6 x 43 pairs it adds ~344 MB a file."""
    save_discriminator_optimizer: bool = True
    """Store the discriminator's Adam state in checkpoints (exact resume). Its two moments per weight triple the
    discriminator's share of a file; without them a resume restarts Adam's moments, weights and normaliser kept."""


class AMPPPO(PPO):
    """PPO whose reward is env_reward_coef * env reward + style_reward_coef * AMP style reward.

    Build it through OnPolicyRunner with ``cfg["algorithm"]["class_name"]`` pointing here (see ``amp_runner_cfg``),
    then hand it the reference motions with ``runner.alg.set_reference_sampler(sampler)``: a callable in the config
    would be deep-copied by rsl_rl's ``resolve_class``, motion library and all.
    """

    def __init__(
        self,
        actor: MLPModel,
        critic: MLPModel,
        storage: RolloutStorage,
        amp_cfg: dict | None = None,
        reference_sampler: ReferenceSampler | None = None,
        **ppo_kwargs,
    ) -> None:
        super().__init__(actor, critic, storage, **ppo_kwargs)
        if AMP_OBS_GROUP not in storage.observations.keys():
            raise ValueError(
                f"AMPPPO needs the observation group '{AMP_OBS_GROUP}' (AMP state, shape (num_envs, D)); the env "
                f"provides {list(storage.observations.keys())}."
            )
        amp_obs = storage.observations[AMP_OBS_GROUP]
        if amp_obs.ndim != 3:
            raise ValueError(
                f"Observation group '{AMP_OBS_GROUP}' must be (num_envs, D), got {tuple(amp_obs.shape[1:])}."
            )
        self.amp_cfg = AMPConfig(**(amp_cfg or {}))
        self.amp_state_dim = amp_obs.shape[-1]
        self.discriminator = Discriminator(
            self.amp_state_dim,
            self.amp_cfg.hidden_dims,
            self.amp_cfg.activation,
            self.amp_cfg.style_reward_scale,
        ).to(self.device)
        self.discriminator_optimizer = torch.optim.Adam(
            [
                {"params": self.discriminator.trunk_parameters(), "weight_decay": self.amp_cfg.weight_decay_trunk},
                {"params": self.discriminator.head.parameters(), "weight_decay": self.amp_cfg.weight_decay_head},
            ],
            lr=self.amp_cfg.learning_rate,
        )
        self.replay_buffer = ReplayBuffer(self.amp_state_dim, self.amp_cfg.replay_buffer_capacity, self.device)
        self.reference_sampler = reference_sampler
        self._style_reward_sum = 0.0
        self._style_reward_steps = 0
        self.discriminator_held = False
        """True: update() skips the discriminator steps (a critic warm-up keeps the style reward the loaded one's)."""

    def set_reference_sampler(self, sampler: ReferenceSampler) -> None:
        """Set the source of reference pairs: sampler(n) -> (s, s_next), each (n, D)."""
        self.reference_sampler = sampler

    def process_env_step(
        self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict[str, torch.Tensor]
    ) -> None:
        """Add the style reward of the pair (s_t, s_{t+1}) and keep the pair; then PPO's bookkeeping."""
        s = self.transition.observations[AMP_OBS_GROUP]
        if s.data_ptr() == obs[AMP_OBS_GROUP].data_ptr():
            raise ValueError(
                f"Observation group '{AMP_OBS_GROUP}' returned by step() is the tensor of the previous step, updated "
                "in place. Return new tensors from step() (e.g. obs.clone()): rsl_rl stores the observation an action "
                "was taken on only after the step, so in-place updates also corrupt PPO's rollout."
            )
        s_next = self._next_amp_state(obs, dones, extras)
        style = self.discriminator.style_reward(s, s_next)
        self.replay_buffer.insert(s, s_next)
        self._style_reward_sum = self._style_reward_sum + style.mean()
        self._style_reward_steps += 1
        total = compose_reward(rewards, style, self.amp_cfg.env_reward_coef, self.amp_cfg.style_reward_coef)
        super().process_env_step(obs, total, dones, extras)

    def _next_amp_state(self, obs: TensorDict, dones: torch.Tensor, extras: dict) -> torch.Tensor:
        """s_{t+1}: the observed AMP state, or the pre-reset terminal state for envs done in this step."""
        s_obs = obs[AMP_OBS_GROUP]
        if AMP_TERMINAL_KEY not in extras:
            raise KeyError(
                f"AMPPPO needs extras['{AMP_TERMINAL_KEY}'] on every step: the ({s_obs.shape[0]}, "
                f"{self.amp_state_dim}) AMP states reached before auto-reset (rows used where dones is set)."
            )
        terminal = extras[AMP_TERMINAL_KEY]
        if tuple(terminal.shape) != tuple(s_obs.shape):
            raise ValueError(
                f"extras['{AMP_TERMINAL_KEY}'] has shape {tuple(terminal.shape)}, expected {tuple(s_obs.shape)} (like "
                f"the '{AMP_OBS_GROUP}' observation group)."
            )
        done = dones.to(self.device).bool().view(-1, 1)
        return torch.where(done, terminal.to(self.device), s_obs)

    def update(self) -> dict[str, float]:
        """PPO update, then the discriminator steps; the loss dict gains the AMP diagnostics."""
        num_steps = self.num_learning_epochs * self.num_mini_batches
        batch_size = self.amp_cfg.batch_size or (
            self.storage.num_envs * self.storage.num_transitions_per_env // self.num_mini_batches
        )
        loss_dict = super().update()
        if not self.discriminator_held:
            loss_dict.update(self.update_discriminator(num_steps, batch_size))
        loss_dict.update(self._style_reward_log())
        return loss_dict

    def update_discriminator(self, num_steps: int, batch_size: int) -> dict[str, float]:
        """num_steps LSGAN + gradient-penalty steps on replay-buffer policy pairs vs reference pairs."""
        if self.reference_sampler is None:
            raise RuntimeError(
                "AMPPPO has no reference sampler: call alg.set_reference_sampler(sampler) before learning."
            )
        sums = dict.fromkeys(("lsgan", "grad_penalty", "d_policy", "d_reference"), 0.0)
        for _ in range(num_steps):
            pol_s, pol_next = self.replay_buffer.sample(batch_size)
            ref_s, ref_next = self._sample_reference(batch_size)
            x_pol = self.discriminator.normalize_pair(pol_s, pol_next)
            x_ref = self.discriminator.normalize_pair(ref_s, ref_next).requires_grad_(True)
            d_pol = self.discriminator(x_pol)
            d_ref = self.discriminator(x_ref)
            loss_gan = lsgan_loss(d_ref, d_pol)
            loss_gp = gradient_penalty(d_ref, x_ref, self.amp_cfg.grad_penalty_weight)
            self.discriminator_optimizer.zero_grad()
            (loss_gan + loss_gp).backward()
            if self.is_multi_gpu:
                reduce_gradients_in_buckets(
                    self.discriminator.parameters(), self.gpu_world_size, self.grad_reduce_bucket_mb
                )
            self.discriminator_optimizer.step()
            self.discriminator.update_normalization(pol_s, pol_next, ref_s, ref_next)
            sums["lsgan"] += loss_gan.item()
            sums["grad_penalty"] += loss_gp.item()
            sums["d_policy"] += d_pol.mean().item()
            sums["d_reference"] += d_ref.mean().item()
        return {f"amp_{k}": v / num_steps for k, v in sums.items()}

    def _style_reward_log(self) -> dict[str, float]:
        """The mean style reward of the rollout just used, and a fresh sum for the next."""
        mean = float(self._style_reward_sum) / max(self._style_reward_steps, 1)
        self._style_reward_sum = 0.0
        self._style_reward_steps = 0
        return {"amp_style_reward": mean}

    def _sample_reference(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Draw n reference pairs and check they match the env's AMP state size."""
        s, s_next = self.reference_sampler(n)
        expected = (n, self.amp_state_dim)
        if tuple(s.shape) != expected or tuple(s_next.shape) != expected:
            raise ValueError(
                f"reference_sampler({n}) returned shapes {tuple(s.shape)} and {tuple(s_next.shape)}, expected "
                f"{expected} each (the '{AMP_OBS_GROUP}' observation size)."
            )
        return s.to(self.device, torch.float32), s_next.to(self.device, torch.float32)

    def broadcast_parameters(self) -> None:
        """PPO's broadcast of actor and critic, then the discriminator's weights and normaliser from rank 0."""
        super().broadcast_parameters()
        for tensor in self.discriminator.state_dict().values():
            torch.distributed.broadcast(tensor, src=0)

    def train_mode(self) -> None:
        super().train_mode()
        self.discriminator.train()

    def eval_mode(self) -> None:
        super().eval_mode()
        self.discriminator.eval()

    def save(self) -> dict:
        """PPO's entries plus amp_discriminator_state_dict, amp_optimizer_state_dict and amp_replay_buffer (the last
        two as the config's save_* switches say)."""
        saved = super().save()
        saved["amp_discriminator_state_dict"] = self.discriminator.state_dict()
        if self.amp_cfg.save_discriminator_optimizer:
            saved["amp_optimizer_state_dict"] = self.discriminator_optimizer.state_dict()
        if self.amp_cfg.save_replay_buffer:
            saved["amp_replay_buffer"] = self.replay_buffer.state_dict()
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """PPO's load; the AMP state too unless load_cfg is given without ``"amp": True``.

        A checkpoint saved without the replay buffer or the discriminator's optimiser state leaves those as they are
        (empty buffer, fresh Adam moments on a new run).
        """
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        if load_cfg is None or load_cfg.get("amp"):
            if "amp_discriminator_state_dict" not in loaded_dict:
                raise ValueError(
                    "Checkpoint has no AMP state (missing amp_discriminator_state_dict); to load only the PPO part "
                    "pass a load_cfg without 'amp'."
                )
            self.discriminator.load_state_dict(loaded_dict["amp_discriminator_state_dict"], strict=strict)
            if "amp_optimizer_state_dict" in loaded_dict:
                self.discriminator_optimizer.load_state_dict(loaded_dict["amp_optimizer_state_dict"])
            if "amp_replay_buffer" in loaded_dict:
                self.replay_buffer.load_state_dict(loaded_dict["amp_replay_buffer"])
        return load_iteration


def compose_reward(
    env_reward: torch.Tensor, style_reward: torch.Tensor, env_coef: float, style_coef: float
) -> torch.Tensor:
    """The reward PPO optimises: env_coef * env_reward + style_coef * style_reward."""
    return env_coef * env_reward + style_coef * style_reward
