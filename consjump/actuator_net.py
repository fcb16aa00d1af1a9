"""Load a TorchScript actuator network (an MLP of Linear layers) into flat Warp arrays for `net_torques`, so the
network runs inside the captured physics step without torch.

Input per joint, 6 values in this order: position error (q_target + offset - q, rad) at substeps t, t-1, t-2, then
joint velocity (rad/s) at t, t-1, t-2, where a step is one 5 ms physics substep. Output: one torque (Nm) before
motor strength and the torque limit. The activation between layers comes from the file's modules (e.g. a
torch.nn.Softsign in a Sequential), its extra file "activation" (torch.jit.save(..., _extra_files=...)) or
actuator.net_activation; the sources given must agree."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import numpy as np
import torch
import warp as wp

from consjump.kernels.actuator import NET_ACTIVATIONS, NET_MAX_WIDTH

NET_INPUTS = 6


@dataclass
class ActuatorNet:
    """The network's layers on the device, as `net_torques` takes them."""

    weights: wp.array
    biases: wp.array
    layer_sizes: wp.array
    weight_offsets: wp.array
    bias_offsets: wp.array
    num_layers: int
    activation: int


def _activation(module: torch.jit.ScriptModule, meta: str, configured: str | None, path: Path) -> int:
    found = {m.original_name.lower() for m in module.modules()} & set(NET_ACTIVATIONS)
    if meta:
        found.add(meta.lower())
    if configured:
        found.add(configured.lower())
    if len(found) != 1:
        what = f"conflicting activations {sorted(found)}" if found else "no activation"
        raise ValueError(f"actuator network {path}: {what} (modules, extra file 'activation', "
                         f"actuator.net_activation); need exactly one of {list(NET_ACTIVATIONS)}")
    (name,) = found
    if name not in NET_ACTIVATIONS:
        raise ValueError(f"actuator network {path}: activation {name!r} is not one of {list(NET_ACTIVATIONS)}")
    return NET_ACTIVATIONS.index(name)


def _layers(module: torch.jit.ScriptModule, path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(weight, bias) pairs in definition order, checked to chain 6 -> hidden (<= NET_MAX_WIDTH) -> 1."""
    params = [(name, p.detach().cpu().numpy().astype(np.float32)) for name, p in module.named_parameters()]
    if not params or len(params) % 2:
        raise ValueError(f"actuator network {path}: expected Linear layers (weight, bias pairs), got "
                         f"{[n for n, _ in params]}")
    layers = []
    for (wn, w), (bn, b) in zip(params[::2], params[1::2]):
        if not (wn.endswith("weight") and bn.endswith("bias") and w.ndim == 2 and b.shape == (w.shape[0],)):
            raise ValueError(f"actuator network {path}: {wn} {w.shape}, {bn} {b.shape} is not a Linear layer")
        layers.append((w, b))
    if layers[0][0].shape[1] != NET_INPUTS:
        raise ValueError(f"actuator network {path}: input size {layers[0][0].shape[1]}, expected {NET_INPUTS} "
                         "(position error t, t-1, t-2, velocity t, t-1, t-2)")
    if layers[-1][0].shape[0] != 1:
        raise ValueError(f"actuator network {path}: output size {layers[-1][0].shape[0]}, expected 1 (torque)")
    for k, ((w, _), (nxt, _)) in enumerate(pairwise(layers)):
        if w.shape[0] > NET_MAX_WIDTH:
            raise ValueError(f"actuator network {path}: hidden layer {k} has {w.shape[0]} units, at most "
                             f"{NET_MAX_WIDTH} supported")
        if nxt.shape[1] != w.shape[0]:
            raise ValueError(f"actuator network {path}: layer {k + 1} takes {nxt.shape[1]} inputs, layer {k} "
                             f"gives {w.shape[0]}")
    return layers


def load_actuator_net(path: str | Path, activation: str | None = None, device=None) -> ActuatorNet:
    """Read and validate the TorchScript file at `path`; ValueError naming the file on any mismatch."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"actuator network file {path} not found (actuator.net_file)")
    extra = {"activation": ""}
    try:
        module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
    except RuntimeError as e:
        raise ValueError(f"actuator network {path} is not a TorchScript file: {e}") from e
    meta = extra["activation"]
    code = _activation(module, meta.decode() if isinstance(meta, bytes) else meta, activation, path)
    layers = _layers(module, path)
    sizes = [NET_INPUTS] + [w.shape[0] for w, _ in layers]
    w_off = np.cumsum([0] + [w.size for w, _ in layers[:-1]])
    b_off = np.cumsum([0] + [b.size for _, b in layers[:-1]])
    return ActuatorNet(
        weights=wp.array(np.concatenate([w.ravel() for w, _ in layers]), dtype=float, device=device),
        biases=wp.array(np.concatenate([b for _, b in layers]), dtype=float, device=device),
        layer_sizes=wp.array(np.array(sizes, np.int32), dtype=int, device=device),
        weight_offsets=wp.array(w_off.astype(np.int32), dtype=int, device=device),
        bias_offsets=wp.array(b_off.astype(np.int32), dtype=int, device=device),
        num_layers=len(layers),
        activation=code,
    )
