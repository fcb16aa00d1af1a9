"""One rank of tests/test_multi_gpu.py, started by torchrun: `consjump train low` exactly as the CLI runs it, then
this rank's final training state in <out>/rank<RANK>.pt (the CLI itself saves on rank 0 only, and leaves the replay
buffer and the discriminator's Adam state out of its checkpoints).

Usage: torchrun --nproc_per_node K tests/multi_rank_worker.py OUT_DIR train low ARGS..."""

from __future__ import annotations

import os
import sys

import torch
from consjump.training import low_level

from consjump import cli


def main(out_dir: str, argv: list[str]) -> int:
    def learn_and_dump(runner, run_dir, iterations, resume_from, *resume_options):
        learn(runner, run_dir, iterations, resume_from, *resume_options)
        state = runner.alg.save()
        state["amp_optimizer_state_dict"] = runner.alg.discriminator_optimizer.state_dict()
        state["replay_buffer"] = runner.alg.replay_buffer.state_dict()
        torch.save(state, os.path.join(out_dir, f"rank{os.environ['RANK']}.pt"))

    learn = low_level.learn
    low_level.learn = learn_and_dump
    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
