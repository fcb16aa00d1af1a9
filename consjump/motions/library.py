"""A weighted set of clips and the samplers the env (reference-state init) and the AMP trainer call.

All per-frame quantities of all clips are concatenated into tensors on the training device once; sampling is
then a few gathers. A clip is drawn with probability weight / sum(weights), independent of its length; t is
uniform in seconds within the clip (no n/(n-1) time stretch); values between frames are interpolated linearly,
orientation by slerp.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from consjump.motions.clip import AMP_STATE_KEYS, MotionClip, MotionFormatError
from consjump.motions.importers import import_file

CLIP_SUFFIXES = (".npz", ".txt", ".json")


def _slerp(q0: torch.Tensor, q1: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
    dot = (q0 * q1).sum(-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    dot = dot.abs().clamp(max=1.0)
    theta = torch.acos(dot)
    sin_t = torch.sin(theta)
    small = sin_t < 1e-6
    safe = torch.where(small, torch.ones_like(sin_t), sin_t)
    a = alpha[:, None]
    w0 = torch.where(small, 1.0 - a, torch.sin((1.0 - a) * theta) / safe)
    w1 = torch.where(small, a, torch.sin(a * theta) / safe)
    q = w0 * q0 + w1 * q1
    return q / q.norm(dim=-1, keepdim=True)


class MotionLibrary:
    """Clips plus device tensors for sampling. Build with MotionLibrary(clips, device) or MotionLibrary.load."""

    LINEAR_KEYS = ("root_pos", "joint_q", "root_lin_vel_world", "root_ang_vel_world", "joint_qd", "foot_pos_base",
                   "base_lin_vel", "base_ang_vel", "base_height")

    def __init__(self, clips: list[MotionClip], device: str | torch.device = "cpu"):
        if not clips:
            raise ValueError("a motion library needs at least one clip")
        self.clips = list(clips)
        self.device = torch.device(device)
        f32 = dict(dtype=torch.float32, device=self.device)
        counts = np.array([c.num_frames for c in clips])
        self.num_frames = torch.tensor(counts, dtype=torch.long, device=self.device)
        self.frame_start = torch.tensor(np.concatenate([[0], np.cumsum(counts)[:-1]]), dtype=torch.long,
                                        device=self.device)
        self.frame_duration = torch.tensor([c.frame_duration for c in clips], dtype=torch.float64, device=self.device)
        self.duration = torch.tensor([c.duration for c in clips], dtype=torch.float64, device=self.device)
        self.weights = torch.tensor([c.weight for c in clips], dtype=torch.float64, device=self.device)
        self.probabilities = self.weights / self.weights.sum()
        self._frames = {
            "root_quat": torch.tensor(np.concatenate([c.root_quat for c in clips]), **f32),
            **{k: torch.tensor(np.concatenate([np.asarray(getattr(c, k)).reshape(c.num_frames, -1) for c in clips]),
                               **f32) for k in self.LINEAR_KEYS},
        }

    @classmethod
    def load(cls, path: str | os.PathLike | None = None, device: str | torch.device = "cpu",
             seed: int = 0) -> "MotionLibrary":
        """None: the built-in synthesised library (cached); a folder: every clip file in it; a file: one clip."""
        return cls(load_clips(path, seed), device)

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.clips]

    def frames_at(self, clip: torch.Tensor, t: torch.Tensor) -> dict[str, torch.Tensor]:
        """Interpolated frame quantities of clips `clip` (n,) at times `t` (n,) in seconds (clamped to the clip)."""
        clip = clip.to(self.device, torch.long)
        t = t.to(self.device, torch.float64)
        t = torch.minimum(torch.clamp(t, min=0.0), self.duration[clip])
        pos = t / self.frame_duration[clip]
        i0 = torch.clamp(torch.floor(pos).long(), max=self.num_frames[clip] - 2)
        alpha = (pos - i0).clamp(0.0, 1.0).to(torch.float32)
        g0 = self.frame_start[clip] + i0
        a = alpha[:, None]
        out = {k: (1 - a) * v[g0] + a * v[g0 + 1] for k, v in self._frames.items() if k != "root_quat"}
        out["root_quat"] = _slerp(self._frames["root_quat"][g0], self._frames["root_quat"][g0 + 1], alpha)
        out["base_height"] = out["base_height"][:, 0]
        out["clip"], out["time"] = clip, t.to(torch.float32)
        return out

    def amp_states_at(self, clip: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """(n, 43) AMP states in consjump.amp_state's layout."""
        f = self.frames_at(clip, t)
        return torch.cat([f[k].reshape(len(f["clip"]), -1) for k in AMP_STATE_KEYS], -1)

    def sample_clips(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        return torch.multinomial(self.probabilities, n, replacement=True, generator=generator)

    def _uniform(self, n: int, generator: torch.Generator | None) -> torch.Tensor:
        return torch.rand(n, generator=generator, device=self.device, dtype=torch.float64)

    def sample_amp_pairs(self, n: int, dt: float, generator: torch.Generator | None = None):
        """(s, s_next), each (n, 43): s at t and s_next at t + dt, t uniform in [0, duration - dt] seconds."""
        clip = self.sample_clips(n, generator)
        span = torch.clamp(self.duration[clip] - dt, min=0.0)
        t = self._uniform(n, generator) * span
        return self.amp_states_at(clip, t), self.amp_states_at(clip, t + dt)

    def sample_frames(self, n: int, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        """Full states for reference-state initialisation: root_pos, root_quat (xyzw), joint_q, world-frame root
        velocities, joint_qd, plus clip index and time; t uniform over the whole clip."""
        clip = self.sample_clips(n, generator)
        f = self.frames_at(clip, self._uniform(n, generator) * self.duration[clip])
        keys = ("root_pos", "root_quat", "joint_q", "root_lin_vel_world", "root_ang_vel_world", "joint_qd", "clip",
                "time")
        return {k: f[k] for k in keys}


def load_clips(path: str | os.PathLike | None, seed: int = 0) -> list[MotionClip]:
    """Clips from our .npz files or importable text files (a folder is searched recursively, sorted by path)."""
    if path is None:
        from consjump.motions.synth import load_default_clips

        return load_default_clips(seed)
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.suffix in CLIP_SUFFIXES and p.is_file())
        if not files:
            raise MotionFormatError(str(path), f"no clip files ({', '.join(CLIP_SUFFIXES)}) in this folder")
        return [import_file(p) for p in files]
    if not path.exists():
        raise FileNotFoundError(f"no motion clip or folder at {path}")
    return [import_file(path)]
