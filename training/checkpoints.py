"""Checkpoint writing and checked loading for rsl_rl runs.

rsl_rl 5.5.1's ``OnPolicyRunner.save`` calls ``torch.save`` straight onto the target path (a crash or Ctrl-C mid-write
leaves a truncated ``model_<it>.pt``), and its ``load`` unpickles with ``weights_only=False`` and fails deep inside
``load_state_dict`` when the observation layout changed. ``AtomicOnPolicyRunner`` fixes both without forking rsl_rl.
It also lets CPU ranks train together (gloo): rsl_rl's multi-GPU setup only knows NCCL on cuda:<LOCAL_RANK>.
"""

from __future__ import annotations

import os
import pickle

import torch

from rsl_rl.runners import OnPolicyRunner
from consjump.atomic import atomic_write

OBS_DIM_FIELDS: dict[str, tuple[str, str, int]] = {
    "actor": ("actor_state_dict", "mlp.0.weight", 1),
    "critic": ("critic_state_dict", "mlp.0.weight", 1),
    "amp": ("amp_discriminator_state_dict", "normalizer._mean", -1),
}
"""Observation field -> (checkpoint entry, tensor key, axis): where a checkpoint records that input size."""


def save_checkpoint_atomic(obj: dict, path: str | os.PathLike) -> None:
    """torch.save, atomically: readers see the old or the new file, never half of one."""
    atomic_write(path, lambda f: torch.save(obj, f))


def load_checkpoint(
    path: str | os.PathLike, expected_obs_dims: dict[str, int], map_location: str | torch.device | None = None
) -> dict:
    """torch.load(weights_only=True) and check observation sizes before any state dict is applied.

    expected_obs_dims maps fields of ``OBS_DIM_FIELDS`` ("actor", "critic", "amp") to the sizes the current env
    produces. Raises ValueError naming the file and the field when the checkpoint was trained on other sizes.
    """
    path = os.fspath(path)
    unknown = sorted(set(expected_obs_dims) - set(OBS_DIM_FIELDS))
    if unknown:
        raise ValueError(f"Unknown observation fields {unknown}; known: {sorted(OBS_DIM_FIELDS)}.")
    try:
        ckpt = torch.load(path, weights_only=True, map_location=map_location)
    except pickle.UnpicklingError as e:
        raise ValueError(f"{path}: not loadable with weights_only=True ({e}).") from e
    if not isinstance(ckpt, dict):
        raise ValueError(f"{path}: expected a checkpoint dict, got {type(ckpt).__name__}.")
    for field, expected in expected_obs_dims.items():
        entry, key, axis = OBS_DIM_FIELDS[field]
        tensor = ckpt.get(entry, {}).get(key)
        if tensor is None:
            raise ValueError(f"{path}: no '{field}' observation size in the checkpoint (missing {entry}['{key}']).")
        found = tensor.shape[axis]
        if found != expected:
            raise ValueError(
                f"{path}: '{field}' observation size mismatch: checkpoint has {found}, the env gives {expected} "
                f"(from {entry}['{key}'])."
            )
    return ckpt


def load_actor_optimizer_state(alg, loaded_dict: dict, path: str) -> None:
    """The actor's share of a checkpoint's Adam state, and its learning rate, into alg's optimiser; the critic's share
    stays fresh. rsl_rl's PPO steps chain(actor, critic) parameters as one group, so the checkpoint's first entries
    are the actor's. Why: a fresh optimiser takes ~learning-rate steps on every actor weight at once (Adam's first
    steps are sign-like), at the configured rate (1e-3) instead of the adapted one (2.6e-4 for the shipped low
    level): enough to wreck a converged actor in one iteration (TRAINING.md, session 44)."""
    if "optimizer_state_dict" not in loaded_dict:
        raise ValueError(f"{path}: no optimizer_state_dict, so the actor's Adam state cannot be kept")
    saved = loaded_dict["optimizer_state_dict"]
    merged = alg.optimizer.state_dict()  # this run's groups; no state yet for the fresh critic
    for index, param in enumerate(alg.actor.parameters()):
        state = saved["state"].get(index)
        if state is None:
            continue
        if state["exp_avg"].shape != param.shape:
            raise ValueError(f"{path}: optimiser entry {index} has shape {tuple(state['exp_avg'].shape)}, the actor's "
                             f"parameter {tuple(param.shape)}: not an rsl_rl PPO optimiser of this actor")
        merged["state"][index] = state
    alg.learning_rate = saved["param_groups"][0]["lr"]
    for group in merged["param_groups"]:
        group["lr"] = alg.learning_rate
    alg.optimizer.load_state_dict(merged)  # torch's own placement of the moments and step counters


class AtomicOnPolicyRunner(OnPolicyRunner):
    """OnPolicyRunner with atomic saves, weights-only, size-checked loads and CPU ranks; training is rsl_rl's own."""

    def _configure_multi_gpu(self) -> None:
        """rsl_rl's setup for CUDA devices (NCCL); on CPU, the same rank settings over a gloo group.

        rsl_rl hard-codes NCCL and cuda:<LOCAL_RANK>, which leaves multi-process runs untestable without GPUs. Its
        PPO, normalisers and logger then behave as on GPUs: they only use torch.distributed and these fields.
        """
        world_size = int(os.getenv("WORLD_SIZE", "1"))
        if torch.device(self.device).type != "cpu" or world_size == 1:
            super()._configure_multi_gpu()
            return
        self.gpu_world_size = world_size
        self.is_distributed = True
        self.gpu_local_rank = int(os.environ["LOCAL_RANK"])
        self.gpu_global_rank = int(os.environ["RANK"])
        self.cfg["multi_gpu"] = {
            "global_rank": self.gpu_global_rank,
            "local_rank": self.gpu_local_rank,
            "world_size": self.gpu_world_size,
        }
        torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world_size)

    def save(self, path: str, infos: dict | None = None) -> None:
        """Same contents as OnPolicyRunner.save, written atomically."""
        saved_dict = self.alg.save()
        saved_dict["iter"] = self.current_learning_iteration
        saved_dict["infos"] = infos
        save_checkpoint_atomic(saved_dict, path)
        self.logger.save_model(path, self.current_learning_iteration)

    def load(
        self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None
    ) -> dict | None:
        """OnPolicyRunner.load through load_checkpoint, checking the sizes of the parts load_cfg selects."""
        loaded_dict = load_checkpoint(path, self.expected_obs_dims(load_cfg), map_location)
        if self.alg.load(loaded_dict, load_cfg, strict):
            self.current_learning_iteration = loaded_dict["iter"]
        if load_cfg is not None and load_cfg.get("actor_optimizer"):
            load_actor_optimizer_state(self.alg, loaded_dict, path)
        return loaded_dict["infos"]

    def expected_obs_dims(self, load_cfg: dict | None = None) -> dict[str, int]:
        """Input sizes of this runner's models, restricted to those load_cfg loads (all when None)."""
        dims = {"actor": self.alg.get_policy().obs_dim, "critic": self.alg._raw_critic.obs_dim}
        if hasattr(self.alg, "discriminator"):
            dims["amp"] = self.alg.discriminator.state_dim
        if load_cfg is None:
            return dims
        return {field: dim for field, dim in dims.items() if load_cfg.get(field)}
