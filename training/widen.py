"""Give a gate-policy checkpoint trained on SPEC's o_H the gate-distance input (GateEnvConfig.gate_distance_obs).

One input column is inserted at ge.GATE_DISTANCE in the actor and the critic: zero first-layer weights (and zero
Adam moments), normaliser mean 0 and std 1, so the widened policy and value act exactly as before until training
starts using the new input. Resume it with `consjump train high --checkpoint OUT`.

The training config recorded beside IN goes beside OUT as config.json, with gate_distance_obs on and its
low_checkpoint made absolute: `eval gate` and `train high` then take the input size and the command mapping from it,
and `train high` checks the critic's rewards.scale. Where IN has no config beside it, none is written, and the
resume needs `--set gate_distance_obs=true`. OUT needs a folder with no config of its own (a checkpoint reads the one
config beside it).

usage: python -m consjump.training.widen IN OUT
"""

from __future__ import annotations

import argparse
import copy
import os

import torch

from consjump.atomic import write_json
from consjump.kernels import gate_events as ge
from consjump.training.checkpoints import load_checkpoint, save_checkpoint_atomic
from consjump.training.runs import config_beside, recorded_low_checkpoint

NORMALISER_FILL = {"obs_normalizer._mean": 0.0, "obs_normalizer._var": 1.0, "obs_normalizer._std": 1.0}


def insert_column(t: torch.Tensor, at: int, value: float) -> torch.Tensor:
    """t (rows, cols) with a column of `value` inserted before column `at`."""
    col = torch.full((t.shape[0], 1), value, dtype=t.dtype, device=t.device)
    return torch.cat([t[:, :at], col, t[:, at:]], dim=1)


def widen_gate_checkpoint(ckpt: dict) -> dict:
    """A copy of an rsl_rl gate-policy checkpoint (actor input 38, critic 41) with the gate-distance column."""
    out = copy.deepcopy(ckpt)
    first_layers = []
    for key in ("actor_state_dict", "critic_state_dict"):
        sd = out[key]
        first_layers.append(tuple(sd["mlp.0.weight"].shape))
        sd["mlp.0.weight"] = insert_column(sd["mlp.0.weight"], ge.GATE_DISTANCE, 0.0)
        for name, fill in NORMALISER_FILL.items():
            sd[name] = insert_column(sd[name], ge.GATE_DISTANCE, fill)
    widened = 0
    for state in out.get("optimizer_state_dict", {}).get("state", {}).values():
        moments = [m for m in ("exp_avg", "exp_avg_sq") if m in state]
        if moments and tuple(state[moments[0]].shape) in first_layers:
            for m in moments:
                state[m] = insert_column(state[m], ge.GATE_DISTANCE, 0.0)
            widened += 1
    if "optimizer_state_dict" in out and widened != 2:
        raise ValueError(f"expected the Adam moments of 2 first-layer weights {first_layers}, found {widened}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", help="gate-policy model_<it>.pt trained without the gate distance")
    p.add_argument("out", help="where to write the widened checkpoint")
    args = p.parse_args(argv)
    ckpt = load_checkpoint(args.checkpoint, {"actor": ge.POLICY_DIM, "critic": ge.CRITIC_DIM}, map_location="cpu")
    source, training = config_beside(args.checkpoint)
    occupied, _ = config_beside(args.out)
    if occupied is not None:
        raise ValueError(f"{args.out}: its folder already holds {occupied}, which would describe the widened "
                         f"checkpoint; write it to a folder of its own")
    save_checkpoint_atomic(widen_gate_checkpoint(ckpt), args.out)
    print(f"widened: {args.out} (actor {ge.policy_dim(True)}, critic {ge.critic_dim(True)} inputs)")
    if source is None:
        print(f"no training config beside {args.checkpoint}: none written, so `train high` cannot check its critic")
        return 0
    write_json(os.path.join(os.path.dirname(os.path.abspath(args.out)), "config.json"),
               widened_config(training, source, args.checkpoint))
    return 0


def widened_config(training: dict, source: str, checkpoint: str) -> dict:
    """The training config of `checkpoint` (read from `source`) as the widened copy's: gate distance on, and the
    low level's path absolute, since a recorded relative one is relative to the folder of `source`."""
    out = copy.deepcopy(training)
    out.setdefault("env", {})["gate_distance_obs"] = True
    if (low := recorded_low_checkpoint(source, training)) is not None:
        out["low_checkpoint"] = os.path.abspath(low)
    out["widened_from"] = os.path.abspath(checkpoint)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
