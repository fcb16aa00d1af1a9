"""Frozen actors for inference: rsl_rl checkpoints (or TorchScript exports) as plain torch modules
obs (N, D) -> actions (N, A), observation normaliser inside, deterministic (the Gaussian mean).

Rebuilt from ``actor_state_dict`` alone, so evaluation, export and the gate task need neither the env nor the runner.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Callable

import torch

from consjump.kernels.observations import POLICY_DIM as LOW_POLICY_DIM
from consjump.scenes import aliengo
from consjump.training.checkpoints import load_checkpoint

LowLevelPolicy = Callable[[torch.Tensor], torch.Tensor]
"""Frozen low-level actor: policy observation (N, 45) -> joint actions (N, 12)."""

NORMALIZER_EPS = 1.0e-2
"""rsl_rl's EmpiricalNormalization eps: normalised = (obs - mean) / (std + eps)."""


class MLPActor(torch.nn.Module):
    """rsl_rl MLPModel's deterministic path: (obs - mean) / (std + eps), then the MLP (ELU unless told otherwise,
    by rsl_rl's activation name: the state dict does not record it).

    Without a normaliser mean is 0 and the denominator 1, so one branch-free graph scripts and exports to ONNX.
    """

    def __init__(self, layer_shapes: list[tuple[int, int]], activation: str = "elu"):
        super().__init__()
        from rsl_rl.utils import resolve_nn_activation

        layers: list[torch.nn.Module] = []
        for i, (out_dim, in_dim) in enumerate(layer_shapes):
            layers.append(torch.nn.Linear(in_dim, out_dim))
            if i < len(layer_shapes) - 1:
                layers.append(resolve_nn_activation(activation))
        self.mlp = torch.nn.Sequential(*layers)
        in_dim = layer_shapes[0][1]
        self.register_buffer("obs_mean", torch.zeros(1, in_dim))
        self.register_buffer("obs_denominator", torch.ones(1, in_dim))

    @property
    def obs_dim(self) -> int:
        return self.obs_mean.shape[1]

    @property
    def num_actions(self) -> int:
        return self.mlp[-1].out_features

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mlp((obs - self.obs_mean) / self.obs_denominator)


def untrained_low_level_policy(seed: int = 0, device: str | torch.device = "cpu",
                               hidden_dims: tuple[int, ...] = (512, 256, 128)) -> MLPActor:
    """A randomly initialised actor of the shipped architecture, for tests and CPU smoke runs."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        dims = [LOW_POLICY_DIM, *hidden_dims, aliengo.NUM_JOINTS]
        actor = MLPActor([(dims[i + 1], dims[i]) for i in range(len(dims) - 1)])
    return actor.to(device).eval()


def actor_from_state_dict(state: dict, source: str, num_actions: int | None, activation: str = "elu") -> MLPActor:
    """MLPActor from an rsl_rl MLPModel state dict (``mlp.<i>.weight/bias``, optional ``obs_normalizer._mean/_std``).

    Only heads whose MLP output is the action mean (GaussianDistribution, state-independent std) are supported.
    num_actions None skips the output check, for callers that word their own.
    """
    indices = sorted(int(k.split(".")[1]) for k in state if k.startswith("mlp.") and k.endswith(".weight"))
    if not indices:
        raise ValueError(f"{source}: actor_state_dict has no 'mlp.<i>.weight' entries: not an rsl_rl MLP actor")
    shapes = [tuple(state[f"mlp.{i}.weight"].shape) for i in indices]
    if num_actions is not None and shapes[-1][0] != num_actions:
        raise ValueError(f"{source}: the actor outputs {shapes[-1][0]} values, expected {num_actions} actions "
                         f"(a non-Gaussian output head is not supported)")
    actor = MLPActor(shapes, activation)
    with torch.no_grad():
        linear = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)]
        for layer, i in zip(linear, indices):
            layer.weight.copy_(state[f"mlp.{i}.weight"])
            layer.bias.copy_(state[f"mlp.{i}.bias"])
        if "obs_normalizer._mean" in state:
            actor.obs_mean.copy_(state["obs_normalizer._mean"].reshape(1, -1))
            actor.obs_denominator.copy_(state["obs_normalizer._std"].reshape(1, -1) + NORMALIZER_EPS)
    return actor.eval()


def torch_device(name: str) -> torch.device:
    """The torch device of a Warp device name ("cpu", "cuda:0"), so policies load where the env runs."""
    import warp as wp

    from consjump.envs.sim import resolve_device

    return wp.device_to_torch(resolve_device(name))


def is_torchscript(path: str | os.PathLike) -> bool:
    """TorchScript archives hold compiled code (<name>/code/...); rsl_rl checkpoints are pickled dicts."""
    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as z:
        return any("/code/" in name for name in z.namelist())


def load_actor(path: str | os.PathLike, obs_dim: int, num_actions: int, role: str,
               device: str | torch.device = "cpu") -> MLPActor:
    """The actor of an rsl_rl checkpoint (model_<it>.pt) as an MLPActor; fails naming the file when it is
    missing, or when it was trained on another observation size or for another number of actions."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{role} checkpoint not found: {path}")
    ckpt = load_checkpoint(path, {"actor": obs_dim}, map_location="cpu")
    return actor_from_state_dict(ckpt["actor_state_dict"], path, num_actions).to(device)


def load_policy(path: str | os.PathLike, obs_dim: int, num_actions: int, role: str,
                device: str | torch.device = "cpu") -> Callable[[torch.Tensor], torch.Tensor]:
    """A frozen deterministic actor from an rsl_rl checkpoint or a TorchScript file (``consjump export`` or
    rsl_rl's export_policy_to_jit), checked against the expected observation and action sizes."""
    path = os.fspath(path)
    if not is_torchscript(path):
        return load_actor(path, obs_dim, num_actions, role, device)
    policy = torch.jit.load(path, map_location=device).eval()
    try:
        with torch.no_grad():
            out = policy(torch.zeros(1, obs_dim, device=device))
    except RuntimeError as e:
        raise ValueError(f"{path}: the TorchScript {role} policy does not accept a ({obs_dim},) observation: "
                         f"{str(e).splitlines()[0]}") from e
    if tuple(out.shape) != (1, num_actions):
        raise ValueError(f"{path}: the TorchScript {role} policy returns shape {tuple(out.shape)} for one "
                         f"observation, expected (1, {num_actions})")
    return policy


def load_low_level_policy(path: str | os.PathLike, device: str | torch.device = "cpu") -> LowLevelPolicy:
    """The frozen low level: observation (N, 45) -> joint actions (N, 12), from a checkpoint or TorchScript."""
    return load_policy(path, LOW_POLICY_DIM, aliengo.NUM_JOINTS, "low-level", device)
